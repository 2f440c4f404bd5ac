<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>bicopter_msp</name>
  <version>0.1.0</version>
  <description>MSP (MultiWii Serial Protocol) of MultiWii 2.4 and Betaflight boards: framing, streaming parser, typed payloads, units and axes, poll plans, the host side of a session; no ROS, no I/O.</description>
  <maintainer email="bicopter@example.com">Bicopter developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>bicopter_common</exec_depend>

  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
