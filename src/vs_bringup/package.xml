<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vs_bringup</name>
  <version>0.1.0</version>
  <description>The vs command, graph launcher, recorder node, parameter files.</description>
  <maintainer email="maintainers@visual-servoing.invalid">Visual-servoing toolkit maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>vs_model</exec_depend>
  <exec_depend>vs_control</exec_depend>
  <exec_depend>vs_camera</exec_depend>
  <exec_depend>vs_tracker</exec_depend>
  <exec_depend>vs_actuator</exec_depend>
  <exec_depend>vs_sim</exec_depend>
  <exec_depend>vs_analysis</exec_depend>
  <exec_depend>vs_bags</exec_depend>
  <exec_depend>vs_recorder</exec_depend>
  <exec_depend>vs_monitor</exec_depend>
  <exec_depend>vs_experiments</exec_depend>
  <exec_depend>vs_common</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
