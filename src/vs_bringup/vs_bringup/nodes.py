"""The one table of the graph's node executables: the console script, the node name it starts
and its class ('module:Class'). The launcher, the composed runner, the parameter page and the
tests read it; each package's setup.py lists its own scripts (a test checks they agree)."""

from __future__ import annotations

NODES: tuple[tuple[str, str, str], ...] = (
    ("sim_node", "sim", "vs_sim.sim_node:SimNode"),
    ("tracker_node", "tracker", "vs_tracker.tracker_node:TrackerNode"),
    ("camera_node", "camera", "vs_camera.camera_node:CameraNode"),
    ("controller_node", "controller", "vs_control.controller_node:ControllerNode"),
    ("actuator_node", "actuator", "vs_actuator.actuator_node:ActuatorNode"),
    ("recorder_node", "recorder", "vs_recorder.recorder_node:RecorderNode"),
    ("monitor_node", "monitor", "vs_monitor.monitor_node:MonitorNode"),
    ("ident_node", "ident", "vs_control.encoder_loop_node:IdentNode"),
    ("calibrate_node", "calibrate", "vs_control.encoder_loop_node:CalibrateNode"),
)
CLASSES = {exe: cls for exe, _, cls in NODES}  # exe -> "module:Class"
NODE_NAMES = {exe: name for exe, name, _ in NODES}  # exe -> node name
NAMES = tuple(name for _, name, _ in NODES)  # what --set NODE.NAME may name
