<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vs_monitor</name>
  <version>0.1.0</version>
  <description>The model-health monitor node: does the design model still fit the loop?</description>
  <maintainer email="maintainers@visual-servoing.invalid">Visual-servoing toolkit maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>vs_common</exec_depend>
  <exec_depend>vs_model</exec_depend>
  <exec_depend>vs_analysis</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
