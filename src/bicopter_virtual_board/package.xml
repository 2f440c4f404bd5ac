<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>bicopter_virtual_board</name>
  <version>0.1.0</version>
  <description>A virtual MultiWii 2.4 BI flight board: the firmware loop (estimator, angle-mode PID, BI mixer) on the simulated bicopter, answering MSP as MultiWii or Betaflight on a pty or TCP port; process virtual_board.</description>
  <maintainer email="bicopter@example.com">Bicopter developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>bicopter_bridge</exec_depend>
  <exec_depend>bicopter_common</exec_depend>
  <exec_depend>bicopter_control</exec_depend>
  <exec_depend>bicopter_estimation</exec_depend>
  <exec_depend>bicopter_msp</exec_depend>
  <exec_depend>bicopter_sim</exec_depend>

  <test_depend>bicopter_testing</test_depend>
  <test_depend>diagnostic_msgs</test_depend>
  <test_depend>geometry_msgs</test_depend>
  <test_depend>rcl_interfaces</test_depend>
  <test_depend>rclpy</test_depend>
  <test_depend>sensor_msgs</test_depend>
  <test_depend>std_msgs</test_depend>
  <test_depend>std_srvs</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
