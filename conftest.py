"""Keep every ROS participant the tests create on loopback, before anything imports rclpy; end the
run with every thread's stack should a test hang where pytest-timeout cannot reach it; give the run
a temporary directory of its own whose logs a last test reads."""

from bicopter_common.env import apply_ros_environment

apply_ros_environment()

pytest_plugins = ['bicopter_testing.pytest_watchdog', 'bicopter_testing.pytest_node_logs',
                  'bicopter_testing.pytest_lanes', 'pytester']
