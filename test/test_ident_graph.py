"""`vs launch ident` and `vs launch calibrate` on the simulated rig, lockstep."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import yaml

from vs_model.effects import make_effect
from vs_model.modelfile import builtin

BIN = Path(sys.executable).parent


def vs(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / "vs"), *argv], capture_output=True, text=True, timeout=180)


def test_ident_graph_measures_the_camera_with_a_hidden_delay(ros_domain, tmp_path):
    p = vs(
        "launch",
        "ident",
        "--sim",
        "--fs",
        "100",
        "--clock",
        "lockstep",
        "--logs",
        str(tmp_path),
        "--set",
        "ident.frequencies=4",
        "--set",
        "sim.effects=['delay:seconds=0.002']",
    )
    assert p.returncode == 0, p.stdout + p.stderr
    log = (tmp_path / "ident.log").read_text()
    rows = [
        tuple(map(float, m))
        for m in re.findall(r"^\s+([\d.]+)\s+[\d.e-]+\s+(-?[\d.]+)\s+(-?[\d.]+)$", log, re.M)
    ]
    assert len(rows) == 4
    f = np.array([r[0] for r in rows])
    g, ph = (
        builtin("paper", 100.0).with_effect(make_effect("delay", seconds=0.002)).camera().bode(f)
    )
    assert np.allclose([r[1] for r in rows], g - g[0], atol=0.2)  # K_I taken at the lowest f
    assert np.allclose([r[2] for r in rows], ph, atol=1.0)


def test_calibrate_graph_writes_the_identified_gains(ros_domain, tmp_path):
    out = tmp_path / "rig.yaml"
    p = vs(
        "launch",
        "calibrate",
        "--sim",
        "--fs",
        "100",
        "--clock",
        "lockstep",
        "--logs",
        str(tmp_path),
        "--set",
        f"calibrate.output={out}",
        "--set",
        "interaction_gain=120.0",
    )
    assert p.returncode == 0, p.stdout + p.stderr
    model = yaml.safe_load(out.read_text())
    assert abs(model["interaction_gain"] - 120.0) < 0.5
    # 0.1 % from the sim's 2000-count encoder (0.99903 in 5 of 5 runs with both cores
    # saturated, since commands are aligned by frame stamp); the pure-code test pins the
    # method to 1e-9
    assert abs(model["motor_velocity_gain"] - 1.0) < 0.005


def test_calibrate_holds_still_until_the_camera_is_seen(ros_domain):
    """No centroid yet (the tracker's side of discovery lags under load: a CI run got 0 of 82
    moves seen, the first centroid arriving after them): the node answers each frame with a
    zero command and starts no move; the first centroid starts the moves."""
    import rclpy
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import JointState

    from vs_control.encoder_loop_node import CalibrateNode

    rclpy.init(args=["--ros-args", "-p", "frames:=5", "-p", "frame_rate:=100.0"])
    try:
        node = CalibrateNode()
        sent: list[float] = []
        node.command = lambda header, u: sent.append(u)  # type: ignore[method-assign]
        for frame in range(30):
            m = JointState()
            m.header.stamp = Time(sec=0, nanosec=frame * 10_000_000)
            m.position = [0.0]
            if frame == 20:
                c = PointStamped()
                c.header.stamp = m.header.stamp
                c.point.x = 128.0
                node.on_centroid(c)
            node.on_encoder(m)
        assert sent[:20] == [0.0] * 20 and node.k == 10  # held, then 10 frames of moves
        assert any(u != 0.0 for u in sent[20:])
        node.destroy_node()
    finally:
        rclpy.shutdown()


def test_calibrate_waits_for_the_trackers_centroids_before_it_estimates(ros_domain):
    """The encoder loop runs ahead of the tracker (lockstep under load: the CI failure of
    'the marker was not seen moving'). With no centroid in yet when the moves end, the node
    holds still (zero commands) instead of estimating; once the centroids arrive it estimates
    from them and finishes with success."""
    import rclpy
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import JointState

    from vs_control.encoder_loop_node import CalibrateNode

    rclpy.init(args=["--ros-args", "-p", "frames:=5", "-p", "frame_rate:=100.0"])
    try:
        node = CalibrateNode()
        sent: list[float] = []
        node.command = lambda header, u: sent.append(u)  # type: ignore[method-assign]
        pos, frame = 0.0, 0

        def encoder() -> None:
            nonlocal pos, frame
            m = JointState()
            m.header.stamp = Time(sec=frame // 100, nanosec=(frame % 100) * 10_000_000)
            m.position = [pos]
            node.on_encoder(m)
            pos += (sent[-1] if sent else 0.0) / 100.0  # the motor: K_M = 1
            frame += 1

        seen = PointStamped()  # the camera is seen (the tracker connected), then lags behind
        seen.header.stamp = Time(sec=0, nanosec=0)
        seen.point.x = 128.0
        node.on_centroid(seen)
        positions = []
        for _ in range(20 + 2 + 10):  # the moves, two more, ten held
            positions.append(pos)
            encoder()
        assert not node.finished and sent[-10:] == [0.0] * 10  # held still, waiting
        for k, p in enumerate(positions):  # the tracker catches up
            c = PointStamped()
            c.header.stamp = Time(sec=k // 100, nanosec=(k % 100) * 10_000_000)
            c.point.x = 128.0 + 100.0 * p
            node.on_centroid(c)
        encoder()
        assert node.finished and node.exit_code == 0
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
