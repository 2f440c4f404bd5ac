<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>bicopter_ground_station</name>
  <version>0.1.0</version>
  <description>Ground station: live web page of the graph and a Foxglove WebSocket endpoint; node ground_station.</description>
  <maintainer email="bicopter@example.com">Bicopter developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>bicopter_common</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>

  <!-- tests that start a virtual board behind serial_bridge -->
  <test_depend>bicopter_testing</test_depend>
  <test_depend>bicopter_bridge</test_depend>
  <test_depend>bicopter_virtual_board</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
