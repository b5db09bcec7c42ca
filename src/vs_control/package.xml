<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vs_control</name>
  <version>0.1.0</version>
  <description>Controller synthesis (P, deadbeat, RST), loop simulation, controller and ident nodes.</description>
  <maintainer email="maintainers@visual-servoing.invalid">Visual-servoing toolkit maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>vs_model</exec_depend>
  <exec_depend>vs_common</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <test_depend>vs_sim</test_depend>
  <test_depend>vs_tracker</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
