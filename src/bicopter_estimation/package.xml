<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>bicopter_estimation</name>
  <version>0.1.0</version>
  <description>Attitude estimation: the paper's complementary filter, MultiWii's gravity-vector filter, a bias-estimating quaternion filter and a VQF backend; node attitude_estimator.</description>
  <maintainer email="bicopter@example.com">Bicopter developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>bicopter_common</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-vqf-pip</exec_depend>
  <exec_depend>python3-scipy</exec_depend>

  <test_depend>bicopter_testing</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-h5py</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
