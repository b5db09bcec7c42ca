"""The lockstep sim without a command source (issue 27: `sim_node -p clock:=lockstep` with
`tracker_node` crawled at 2 frames/s, three warnings a frame): one line at start, frames at full
speed open loop, and locked to the drives of a source that appears."""

from __future__ import annotations

import re

import numpy as np
from geometry_msgs.msg import PointStamped
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

EVERY_MESSAGE = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=5000, reliability=ReliabilityPolicy.BEST_EFFORT
)
OPEN_LOOP = "running open loop at full speed"


def log_time(line: str) -> float:
    """The wall time (s) of a ROS log line."""
    m = re.search(r"\[(\d+\.\d+)\]", line)
    if m is None:
        raise ValueError(f"no time in the log line {line!r}")
    return float(m.group(1))


def test_standalone_lockstep_sim_and_tracker_run_open_loop_at_full_speed(processes, peer, tmp_path):
    """README's standalone example in lockstep: the sim says once that it runs open loop, then
    steps as fast as it can (hundreds of frames a second here, against 2 before) with no
    warning, and the tracker follows it."""
    fs, duration = 100.0, 3.0
    log = tmp_path / "sim.log"
    centroids: list[float] = []
    peer.node.create_subscription(
        PointStamped,
        "/tracker/centroid",
        lambda m: centroids.append(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9),
        EVERY_MESSAGE,
    )
    processes.start("tracker_node", log=tmp_path / "tracker.log")
    sim = processes.start(
        "sim_node",
        *("-p", "clock:=lockstep", "-p", f"frame_rate:={fs}", "-p", f"duration:={duration}"),
        log=log,
    )
    assert peer.spin_until(lambda: sim.poll() is not None, 60.0), "the sim did not finish"
    peer.spin_until(lambda: False, 0.5)
    assert sim.returncode == 0
    lines = log.read_text().splitlines()
    frames = round(duration * fs) + 1
    start = [ln for ln in lines if OPEN_LOOP in ln]
    end = [ln for ln in lines if "run complete" in ln]
    assert len(start) == 1 and len(end) == 1, lines
    assert f"{frames} frames published" in end[0] and f"{frames} open loop" in end[0]
    assert not [ln for ln in lines if "WARN" in ln or "ERROR" in ln], lines
    rate = frames / (log_time(end[0]) - log_time(start[0]))
    print(f"open loop: {frames} frames at {rate:.0f} frames/s, {len(centroids)} tracked")
    assert rate > 100.0  # the run was 2 frames/s
    assert len(centroids) > 0 and max(centroids) > 0.9 * duration  # tracked to the end


def test_a_command_source_that_appears_locks_each_frame_to_its_drive(processes, peer, tmp_path):
    """Open loop at first; once a drive publisher appears each frame waits for its drive: from
    the frame the sim names on, every step moves the arm by exactly K_M u T (the drive of that
    frame, applied at its instant), with no frame produced without one."""
    fs, duration, u = 100.0, 2.0, 0.5
    log = tmp_path / "sim.log"
    encoders: list[tuple[float, float]] = []
    node = peer.node
    drive = None

    def on_encoder(msg: JointState) -> None:
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        encoders.append((t, msg.position[0]))
        if drive is not None:
            cmd = JointState()
            cmd.header.stamp = msg.header.stamp
            cmd.velocity = [u]
            drive.publish(cmd)

    node.create_subscription(JointState, "/actuator/encoder", on_encoder, EVERY_MESSAGE)
    sim = processes.start(
        "sim_node",
        *("-p", "clock:=lockstep", "-p", f"frame_rate:={fs}", "-p", f"duration:={duration}"),
        *("-p", "wait_image_subscribers:=0", "-p", "wait_for:=['/actuator/encoder:1']"),
        *("-p", "encoder_counts:=0", "-p", "lockstep_timeout:=5.0"),  # an ideal encoder
        log=log,
    )
    assert peer.spin_until(lambda: len(encoders) >= 20, 30.0), "no open-loop frames"
    drive = node.create_publisher(JointState, "/sim/drive", 10)
    assert peer.spin_until(lambda: sim.poll() is not None, 60.0), "the sim did not finish"
    peer.spin_until(lambda: False, 0.3)
    assert sim.returncode == 0
    text = log.read_text()
    locked = re.search(r"from frame (\d+) each frame waits for its drive", text)
    assert OPEN_LOOP in text and locked, text
    k0 = int(locked.group(1))
    frames = dict(encoders)  # by stamp (a resent frame comes again with its stamp)
    stamps = sorted(frames)
    assert len(stamps) == round(duration * fs) + 1
    index = {round(t * fs): frames[t] for t in stamps}
    assert all(index[k] == 0.0 for k in range(k0 + 1))  # open loop: the drive held at zero
    steps = np.diff([index[k] for k in range(k0, len(stamps))])
    assert len(steps) > 50
    assert np.allclose(steps, u / fs, rtol=0, atol=1e-12), steps  # K_M = 1
    assert "without their command" in text and " 0 without their command" in text
