from bicopter_common.pytest_fixtures import ros_graph  # noqa: F401
