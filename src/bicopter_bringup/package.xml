<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>bicopter_bringup</name>
  <version>0.1.0</version>
  <description>Launch profiles, shared configuration and the launcher: bicopter launch and the ros2 launch files.</description>
  <maintainer email="bicopter@example.com">Bicopter developers</maintainer>
  <license>Apache-2.0</license>

  <!-- the profiles start nodes of these packages (config/profiles/*.yaml) -->
  <exec_depend>bicopter_bags</exec_depend>
  <exec_depend>bicopter_bridge</exec_depend>
  <exec_depend>bicopter_common</exec_depend>
  <exec_depend>bicopter_control</exec_depend>
  <exec_depend>bicopter_estimation</exec_depend>
  <exec_depend>bicopter_sim</exec_depend>
  <exec_depend>bicopter_virtual_board</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <!-- `ros2 launch`, which runs launch/*.launch.py -->
  <exec_depend>ros2launch</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>bicopter_testing</test_depend>
  <test_depend>sensor_msgs</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
