from bicopter_testing.pytest_fixtures import ros_graph  # noqa: F401
