<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vs_bags</name>
  <version>0.1.0</version>
  <description>Bag I/O, ROS-free: the reader, the writer's messages, one typestore (rosbags).</description>
  <maintainer email="maintainers@visual-servoing.invalid">Visual-servoing toolkit maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-ruamel.yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <!-- the independent MCAP reader of the repair tests (pip `mcap`): rosdep has no key of
       its own for it; mcap-ros2-support, which it has, requires it -->
  <test_depend>mcap-ros2-support</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
