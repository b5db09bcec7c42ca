<!-- The servo loop on a rig: camera, tracker, controller, actuator (ROS 2 XML launch format).
     ros2 launch vs_bringup servo.launch.xml namespace:=/left driver:=serial port:=/dev/ttyUSB0
     Parameters from config/servo.yaml (the file `vs launch` reads); `params` for your own.
     With autostart:=false a lifecycle manager configures and activates the actuator. -->
<launch>
  <arg name="namespace" default="/"/>
  <arg name="params" default="$(find-pkg-share vs_bringup)/config/servo.yaml"/>
  <arg name="frame_rate" default="100.0"/>
  <!-- s from an image's instant to its command taking effect, for the controller and the
       actuator alike: one frame period, at least 6 ms (vs_common.loop_timing) -->
  <arg name="actuation_delay" default="$(eval 'max(1.0 / $(var frame_rate), 0.006)')"/>
  <arg name="driver" default="null"/>
  <arg name="port" default=""/>
  <arg name="source" default="0"/>
  <arg name="autostart" default="true"/>
  <!-- the loop nodes' SCHED_FIFO priority where permitted (0: normal scheduling) -->
  <arg name="rt_priority" default="10"/>
  <group>
    <push_ros_namespace namespace="$(var namespace)"/>
    <node pkg="vs_camera" exec="camera_node" name="camera">
      <env name="VS_RT_PRIORITY" value="$(var rt_priority)"/>
      <param from="$(var params)"/>
      <param name="source" value="$(var source)"/>
      <param name="frame_rate" value="$(var frame_rate)"/>
    </node>
    <node pkg="vs_tracker" exec="tracker_node" name="tracker">
      <env name="VS_RT_PRIORITY" value="$(var rt_priority)"/>
      <param from="$(var params)"/>
    </node>
    <node pkg="vs_control" exec="controller_node" name="controller">
      <env name="VS_RT_PRIORITY" value="$(var rt_priority)"/>
      <param from="$(var params)"/>
      <param name="frame_rate" value="$(var frame_rate)"/>
      <param name="actuation_delay" value="$(var actuation_delay)"/>
    </node>
    <node pkg="vs_actuator" exec="actuator_node" name="actuator">
      <env name="VS_RT_PRIORITY" value="$(var rt_priority)"/>
      <param from="$(var params)"/>
      <param name="frame_rate" value="$(var frame_rate)"/>
      <param name="actuation_delay" value="$(var actuation_delay)"/>
      <param name="driver" value="$(var driver)"/>
      <param name="port" value="$(var port)"/>
      <param name="autostart" value="$(var autostart)"/>
    </node>
  </group>
</launch>
