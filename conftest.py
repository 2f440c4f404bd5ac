"""Keep every ROS participant the tests create on loopback, before anything imports rclpy."""

from bicopter_common.env import apply_ros_environment

apply_ros_environment()
