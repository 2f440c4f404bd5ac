<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>bicopter_testing</name>
  <version>0.1.0</version>
  <description>Test-only: the process-test harness (real node processes on a private domain, a probe that waits on conditions) and the suite's pytest plugins (lanes, hang watchdog, node logs, the ros_graph fixture). Only a test_depend of the other packages.</description>
  <maintainer email="bicopter@example.com">Bicopter developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>bicopter_common</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>python3-pytest</exec_depend>

  <test_depend>std_msgs</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
