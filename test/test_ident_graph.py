"""`vs launch ident` and `vs launch calibrate` on the simulated rig, lockstep."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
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
        node.command = lambda header, u: sent.append(u)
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
        node.command = lambda header, u: sent.append(u)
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


LOOP_TOPICS_EXCEPT = ("/diagnostics",)  # status: its values and stamps are wall-clock
# latched lifecycle states: the recorder may join before or after a node's activation, so a bag
# opens with the latest state or with the one before it, and the state's heartbeat repeats it
# on the wall clock; only the last is the experiment's
STATE_TOPICS = ("/actuator/state",)


def state_values(raw: bytes) -> dict[str, str]:
    """A recorded actuator state's values but `active_since` (the clock's reading when it
    became active: the heartbeat republishes it, and two runs' clocks differ)."""
    from rosbags.typesys import Stores, get_typestore

    msg: Any = get_typestore(Stores.ROS2_JAZZY).deserialize_cdr(
        raw, "diagnostic_msgs/msg/DiagnosticStatus"
    )
    return {kv.key: kv.value for kv in msg.values if kv.key != "active_since"}


def lockstep_ident_bag(tmp_path: Path, tag: str) -> tuple[dict[str, list[bytes]], str]:
    """A small lockstep identification (5 and 20 Hz) recorded: every recorded topic but
    /diagnostics as its messages' bytes (header stamps and data; not the log times), and the
    sim's log."""
    from rosbags.rosbag2 import Reader

    bag, logs = tmp_path / f"bag_{tag}", tmp_path / f"logs_{tag}"
    p = subprocess.run(
        [
            str(BIN / "vs"),
            *("launch", "ident", "--sim", "--fs", "100", "--clock", "lockstep"),
            *("--duration", "20", "--record", str(bag), "--logs", str(logs)),
            *("--set", "ident.frequencies=2", "--set", "ident.f_min=0.05"),
        ],
        capture_output=True,
        text=True,
        timeout=90,
    )
    assert p.returncode == 0, p.stdout + p.stderr
    out: dict[str, list[bytes]] = {}
    with Reader(bag) as r:
        for conn, _, raw in r.messages():
            if conn.topic not in LOOP_TOPICS_EXCEPT:
                out.setdefault(conn.topic, []).append(bytes(raw))
    return out, (logs / "sim.log").read_text()


def test_lockstep_identification_runs_are_identical_and_end_at_a_frame(ros_domain, tmp_path):
    """Issue 27: two lockstep runs of the same plan gave 1868 and 1672 frames, and each bag
    ended with frames the sim resent for a command that never came. Now the bags hold the same
    messages, byte for byte (stamps and data), and the run ends at the experiment's last frame:
    the plan, then one frame answered with a stop, on the encoder, the centroid and the
    command alike; the sim resent nothing but, on a slow host, frame 0 (held for the tracker's
    first centroid)."""
    from rosbags.typesys import Stores, get_typestore

    from vs_control.identification import SteppedSine

    decode = get_typestore(Stores.ROS2_JAZZY).deserialize_cdr

    a, log_a = lockstep_ident_bag(tmp_path, "a")
    b, log_b = lockstep_ident_bag(tmp_path, "b")
    plan = SteppedSine(100.0, tuple(np.round(np.linspace(0.05, 0.2, 2) * 100.0, 6)), (0.1,))
    frames = plan.reference().size + 1
    loop = ("/actuator/encoder", "/tracker/centroid", "/control/command")
    assert [len(a[t]) for t in loop] == [frames] * 3
    assert sorted(a) == sorted(b)
    for topic in a:
        if topic in STATE_TOPICS:  # the last state, but when it began (a clock reading)
            assert state_values(a[topic][-1]) == state_values(b[topic][-1]), topic
        else:
            assert a[topic] == b[topic], topic
    # each frame once, in order, from frame 0; the last command stops the arm
    enc = [decode(m, "sensor_msgs/msg/JointState") for m in a["/actuator/encoder"]]
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in enc]
    assert np.allclose(stamps, np.arange(frames) / 100.0, atol=1e-9)
    last = decode(a["/control/command"][-1], "sensor_msgs/msg/JointState")
    assert list(last.velocity) == [0.0]
    for log in (log_a, log_b):
        # frame 0 waits for the tracker's first centroid (the sim resends it after 0.25 s
        # when a loaded host is slower: by design); no other frame is resent
        resent = re.findall(r"frame (\d+) resent", log)
        assert set(resent) <= {"0"} and "without it" not in log, resent
        assert f"run complete at frame {frames - 1} (the announced last frame)" in log


def test_lockstep_ident_starts_at_the_same_frame_whichever_message_comes_first(ros_domain):
    """On sim time the experiment's first frame is answered once its own centroid is in
    (issue 27: frame 0's centroid came before its encoder sample in one run and after it in
    another, and the plan started a frame later): both orders, and a resent frame 0, give the
    same commands; the last frame is announced on vs/last_frame from the first, answered with
    a stop, and the result follows once its centroid is in."""
    from types import SimpleNamespace

    import rclpy
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import JointState

    from vs_common.stamps import from_stamp
    from vs_control.encoder_loop_node import IdentNode

    fs = 100.0

    def stamp(frame: int) -> Time:
        return Time(sec=frame // 100, nanosec=(frame % 100) * 10_000_000)

    def run(centroid_first: bool) -> tuple[list[tuple[float, float]], list[float], IdentNode]:
        node = IdentNode()
        sent: list[tuple[float, float]] = []
        announced: list[float] = []
        node.command = lambda header, u: sent.append((from_stamp(header.stamp), u))  # type: ignore[method-assign]
        node.pub_last = SimpleNamespace(  # type: ignore[assignment]
            publish=lambda t: announced.append(from_stamp(t))
        )
        pos = 0.0

        def encoder(frame: int) -> None:
            m = JointState()
            m.header.stamp = stamp(frame)
            m.position = [pos]
            node.on_encoder(m)

        def centroid(frame: int) -> None:
            c = PointStamped()
            c.header.stamp = stamp(frame)
            c.point.x = 128.0 + 100.0 * pos
            node.on_centroid(c)

        if centroid_first:
            centroid(0)
            encoder(0)
        else:
            encoder(0)
            encoder(0)  # resent: still unanswered
            assert sent == []
            centroid(0)
        assert len(sent) == 1 and node.k == 1
        frame = 0
        while not node.finished and frame < 1000:
            pos += sent[-1][1] / fs  # the motor, K_M = 1
            frame += 1
            encoder(frame)
            centroid(frame)  # the tracker after the encoder loop (it runs ahead)
        return sent, announced, node

    rclpy.init(args=["--ros-args", *("-p", "use_sim_time:=true", "-p", "frequencies:=1")])
    try:
        a, announced_a, node_a = run(centroid_first=True)
        node_a.destroy_node()
        b, announced_b, node_b = run(centroid_first=False)
        node_b.destroy_node()
    finally:
        rclpy.shutdown()
    assert a == b
    assert len(a) == node_a.length == node_a.reference.size + 1
    assert np.allclose([t for t, _ in a], np.arange(len(a)) / fs, rtol=0, atol=1e-9)
    assert announced_a == announced_b and np.allclose(announced_a, [(len(a) - 1) / fs])
    assert a[-1][1] == 0.0 and any(u != 0.0 for _, u in a)
    assert node_a.finished and node_a.exit_code == 0


def test_a_multisine_identification_on_the_graph_is_read_from_its_plan(ros_domain, tmp_path):
    """`vs launch ident --signal multisine` (lockstep, a 1.3 ms delay hidden in the sim):
    the bag records the plan on ident/plan, compare reads the layout from it and finds what
    the stepped sine finds (camera error 0.106 against the paper model, 0.0082 when nothing is
    hidden), in 441 frames (the plan's 440, then the stop) against the stepped sine's 2517."""
    bag = tmp_path / "ms"
    p = vs(
        *("launch", "ident", "--sim", "--clock", "lockstep", "--signal", "multisine"),
        *("--record", str(bag), "--logs", str(tmp_path / "logs")),
        "--set",
        "sim.effects=['delay:seconds=0.0013']",
    )
    assert p.returncode == 0, p.stdout + p.stderr
    assert "multisine: camera Bode (encoder -> centroid)" in p.stdout
    from vs_analysis.compare import compare, measure
    from vs_bags.reader import read_text, topic_counts

    plan = json.loads(read_text(bag, "/ident/plan")[-1])
    assert plan["signal"] == "multisine" and plan["lines"] == [1, 3, 7, 9, 11, 15, 17, 19]
    assert topic_counts(bag)["/actuator/encoder"] == 441
    m = measure(bag)
    assert m.excitation == "multisine"
    result = compare(m, builtin("paper", 100.0))
    assert result["camera"]["error"] == pytest.approx(0.106, abs=0.005)
    assert result["camera"]["nonlinearity"]["verdict"] == "linear"
    assert set(result["motor"]["nonlinearity"]) >= {"odd_db", "even_db", "noise_odd_db", "verdict"}


def test_in_lockstep_each_frame_waits_for_its_centroid(ros_domain, monkeypatch):
    """On sim time the encoder loop may not run ahead of the tracker: a frame is answered
    only once its centroid is in (a demo run under CI load lost 18 of 441 images from the
    tracker's queue of 10, and the multisine's periods were cut); a centroid that does not
    come in CENTROID_WAIT_S s lets the frames go on, without waiting again."""
    import time

    import rclpy
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import JointState

    from vs_control import encoder_loop_node
    from vs_control.encoder_loop_node import CalibrateNode

    monkeypatch.setattr(encoder_loop_node, "CENTROID_WAIT_S", 0.05)
    rclpy.init(args=["--ros-args", "-p", "frames:=5", "-p", "use_sim_time:=true"])
    try:
        node = CalibrateNode()
        sent: list[float] = []
        node.command = lambda header, u: sent.append(u)

        def stamp(k: int) -> Time:
            return Time(sec=0, nanosec=k * 10_000_000)

        def frame(k: int, seen: bool) -> None:
            m = JointState()
            m.header.stamp, m.position = stamp(k), [0.0]
            node.on_encoder(m)
            if seen:
                c = PointStamped()
                c.header.stamp, c.point.x = stamp(k), 128.0
                node.on_centroid(c)

        for k in range(4):
            frame(k, seen=False)
            assert len(sent) == k  # held: its centroid is not in
            c = PointStamped()
            c.header.stamp, c.point.x = stamp(k), 128.0
            node.on_centroid(c)
            assert len(sent) == k + 1 and node.k == k + 1  # answered once it is
        frame(4, seen=False)  # the tracker stops
        time.sleep(0.1)
        node.on_wall_timer()
        assert node.k == 5 and not node.hold_for_camera
        frame(5, seen=False)
        assert node.k == 6  # no more waiting
        node.destroy_node()
    finally:
        rclpy.shutdown()
