"""Shared ROS plumbing for the bicopter nodes: QoS profiles, parameter descriptors, diagnostics,
node entry point, loopback environment, process-test harness."""
