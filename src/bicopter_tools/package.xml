<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>bicopter_tools</name>
  <version>0.1.0</version>
  <description>Offline tools on the cores and on recorded runs: the in-process and compiled loops, tuning at scale (autotune, sweep), analysis of bags, the paper's experiments.</description>
  <maintainer email="bicopter@example.com">Bicopter developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>bicopter_bags</exec_depend>
  <exec_depend>bicopter_bringup</exec_depend>
  <exec_depend>bicopter_common</exec_depend>
  <exec_depend>bicopter_control</exec_depend>
  <exec_depend>bicopter_estimation</exec_depend>
  <exec_depend>bicopter_sim</exec_depend>
  <!-- identification writes bags of these types (message definitions by name) -->
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- bicopter autotune / sweep: optuna (+ cmaes for its CMA-ES sampler); ray optional -->
  <exec_depend>python3-optuna-pip</exec_depend>
  <exec_depend>python3-cmaes-pip</exec_depend>

  <test_depend>bicopter_testing</test_depend>
  <test_depend>nav_msgs</test_depend>
  <test_depend>rclpy</test_depend>
  <test_depend>std_srvs</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
