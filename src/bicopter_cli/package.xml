<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>bicopter_cli</name>
  <version>0.1.0</version>
  <description>The bicopter command: the ros2 CLI verbs a plain virtual environment lacks (run, node, topic, param, bag) and the project's own (launch, record, replay, analyze, experiment, tune, autotune, sweep, gui, msp).</description>
  <maintainer email="bicopter@example.com">Bicopter developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>bicopter_bags</exec_depend>
  <exec_depend>bicopter_bringup</exec_depend>
  <exec_depend>bicopter_common</exec_depend>
  <exec_depend>bicopter_control</exec_depend>
  <exec_depend>bicopter_ground_station</exec_depend>
  <exec_depend>bicopter_msp</exec_depend>
  <exec_depend>bicopter_sim</exec_depend>
  <exec_depend>bicopter_tools</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- progress bars of bicopter autotune / sweep -->
  <exec_depend>python3-tqdm-pip</exec_depend>

  <!-- tests that start a virtual board behind serial_bridge -->
  <test_depend>bicopter_testing</test_depend>
  <test_depend>bicopter_bridge</test_depend>
  <test_depend>diagnostic_msgs</test_depend>
  <test_depend>bicopter_virtual_board</test_depend>
  <test_depend>geometry_msgs</test_depend>
  <test_depend>nav_msgs</test_depend>
  <test_depend>sensor_msgs</test_depend>
  <test_depend>std_msgs</test_depend>
  <test_depend>std_srvs</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
