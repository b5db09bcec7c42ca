"""Two simulated instruments in two namespaces on one DDS domain: each servos, each bag holds
only its own messages, and an emergency stop in one leaves the other running."""

from __future__ import annotations

import subprocess
import time

import numpy as np
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from vs_bags.reader import read_series
from vs_bringup.processes import BIN
from vs_experiments.servo_report import last_status, servo_report


def start(ns: str, tmp_path) -> subprocess.Popen:
    return subprocess.Popen(
        [
            str(BIN / "vs"),
            *("launch", "servo", "--sim", "--clock", "lockstep", "--fs", "100"),
            *("--duration", "3", "--namespace", ns, "--record", str(tmp_path / ns[1:])),
            *("--compose", "tracker,controller,actuator", "--logs", str(tmp_path / f"logs{ns}")),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


def topics(bag) -> set[str]:
    with Reader(bag) as r:
        return {c.topic for c in r.connections if c.msgcount}


STORE = get_typestore(Stores.ROS2_JAZZY)


def diagnostics_names(bag) -> set[str]:
    return set(last_status(str(bag)))


def test_two_instruments_without_cross_talk_and_a_stop_in_one(peer, tmp_path):
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Bool

    from vs_common.qos import deep

    node = peer.node
    applied: list[JointState] = []
    # a deep queue: lockstep runs ahead of the peer's spin, and a sensor_data depth of 5 lost
    # all but 40 of the run's 300 drives in a CI run
    node.create_subscription(
        JointState, "/right/actuator/applied", applied.append, deep(qos_profile_sensor_data, 500)
    )
    stop = node.create_publisher(Bool, "/right/actuator/estop", 10)
    procs = {ns: start(ns, tmp_path) for ns in ("/left", "/right")}
    stopped_after = None
    try:
        # the stop once the right loop has applied half a second of drives (its first step)
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline and stopped_after is None:
            peer.spin_until(lambda: len(applied) >= 50, 0.5)
            if len(applied) >= 50:
                stopped_after = len(applied)
                for _ in range(3):
                    stop.publish(Bool(data=True))
                    peer.spin_until(lambda: False, 0.05)
            if any(p.poll() is not None for p in procs.values()):
                break
        out = {ns: p.communicate(timeout=180)[0] for ns, p in procs.items()}
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()
    assert stopped_after is not None, (len(applied), out)
    for ns, p in procs.items():
        assert p.returncode == 0, (ns, out[ns][-3000:])
    left, right = tmp_path / "left", tmp_path / "right"
    # no cross-talk: each bag holds its own namespace's topics and statuses only
    for bag, ns in ((left, "/left"), (right, "/right")):
        assert all(t.startswith(ns + "/") or t == "/diagnostics" for t in topics(bag)), bag
        names = diagnostics_names(bag)
        assert names and all(n.startswith(ns + "/") for n in names), names
        assert f"{ns}/actuator" in names and f"{ns}/controller" in names
    # the left instrument servoed both steps as in Fig. 10 (deadbeat, 100 frames/s, lockstep)
    rep = servo_report(str(left))
    assert len(rep.steps) == 2 and all(s.settling is not None for s in rep.steps)
    assert rep.commands == rep.frames
    # the right one stopped: every drive after the stop is zero, its motor still
    d = read_series(right, {"/actuator/applied": "velocity[0]", "/actuator/encoder": "position[0]"})
    with Reader(right) as r:
        conns = [c for c in r.connections if c.topic == "/right/actuator/applied"]
        reasons = [
            STORE.deserialize_cdr(raw, c.msgtype).name[0]
            for c, _, raw in r.messages(connections=conns)
        ]
    first = reasons.index("estop")
    assert set(reasons[first:]) == {"estop"} and first >= 40
    assert np.all(d["/actuator/applied"].value[first:] == 0.0)
    enc = d["/actuator/encoder"].value
    assert np.ptp(enc[first + 2 :]) == 0.0  # the integrator motor holds still at zero drive
    assert "EMERGENCY STOP (topic)" in (tmp_path / "logs/right" / "container.log").read_text()
    assert "EMERGENCY STOP" not in (tmp_path / "logs/left" / "container.log").read_text()
    # the right controller heard of the stop and held its law
    assert "law held" in (tmp_path / "logs/right" / "container.log").read_text()
