<!-- The servo loop on the simulated rig (no hardware), realtime clock, with a recording.
     ros2 launch vs_bringup servo_sim.launch.xml namespace:=/left bag:=/tmp/left_bag -->
<launch>
  <arg name="namespace" default="/"/>
  <arg name="params" default="$(find-pkg-share vs_bringup)/config/servo.yaml"/>
  <arg name="frame_rate" default="100.0"/>
  <!-- s from an image's instant to its command taking effect, for the controller and the
       actuator alike: one frame period, at least 6 ms (vs_common.loop_timing) -->
  <arg name="actuation_delay" default="$(eval 'max(1.0 / $(var frame_rate), 0.006)')"/>
  <arg name="bag" default="servo_bag"/>
  <!-- the loop nodes' SCHED_FIFO priority where permitted (0: normal scheduling) -->
  <arg name="rt_priority" default="10"/>
  <group>
    <push_ros_namespace namespace="$(var namespace)"/>
    <node pkg="vs_recorder" exec="recorder_node" name="recorder">
      <!-- below the loop: real-time priority 1 under a real-time loop, else normal (niced) -->
      <env name="VS_RT_PRIORITY" value="$(eval '1 if $(var rt_priority) > 1 else 0')"/>
      <param from="$(var params)"/>
      <param name="bag" value="$(var bag)"/>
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
      <param name="driver" value="sim"/>
      <param name="autostart" value="true"/>
    </node>
    <node pkg="vs_sim" exec="sim_node" name="sim">
      <env name="VS_RT_PRIORITY" value="$(var rt_priority)"/>
      <param from="$(var params)"/>
      <param name="frame_rate" value="$(var frame_rate)"/>
    </node>
  </group>
</launch>
