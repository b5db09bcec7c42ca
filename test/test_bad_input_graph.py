"""Bad input on every input topic of a running live servo graph (100 frames/s), published by
a test peer: NaN and Inf in every field, empty arrays, images of the wrong size, encoding or
step, stamps from the future and the far past, repeated and out of order, a flood at ten
times the frame rate, a second publisher on the command topic. No node dies, each refusal is
counted on /diagnostics, each reason is logged at most about once a second, and every drive
the actuator sends the simulated board is finite and within the command limit."""

from __future__ import annotations

import math
import re
import time
from collections import Counter
from pathlib import Path

from vs_bringup.launch import build_graph, keep_stops

FS = 100.0
COMMAND_LIMIT = 100.0  # the actuator's default
NAN, INF = math.nan, math.inf
ODD = [NAN, INF, -INF, 1e300, -1e300]


def repeated_lines(text: str) -> Counter:
    """How often each WARN or ERROR line came, its numbers blanked (one reason, one key)."""
    out: Counter = Counter()
    for line in text.splitlines():
        m = re.match(r"^\[(WARN|ERROR)\] \[[\d.]+\] \[[\w./]+\]: (.*)$", line)
        if m:
            out[re.sub(r"[-+]?[\d.]+(e[-+]?\d+)?|nan|inf", "#", m.group(2))] += 1
    return out


def test_bad_input_on_every_topic_is_refused_counted_and_never_reaches_the_driver(
    processes, peer, tmp_path
):
    from builtin_interfaces.msg import Time
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import PointStamped
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Image, JointState

    from vs_common.qos import profile
    from vs_common.stamps import to_stamp

    sets = ["actuator.position_min=-5.0", "actuator.position_max=5.0"]  # the encoder is read
    nodes = build_graph("servo", True, "realtime", FS, 0.0, None, sets)
    keep_stops(nodes, tmp_path)
    procs = {}
    for n in nodes:
        if n.name == "sim":
            time.sleep(1.5)
        procs[n.name] = processes.start(n.exe, *n.args(), log=tmp_path / f"{n.name}.log", env=n.env)
    node = peer.node
    drives: list[float] = []  # what the actuator sent the board (its messages name 'arm')
    status: dict[str, dict[str, str]] = {}
    node.create_subscription(
        JointState,
        "/sim/drive",
        lambda m: drives.extend(m.velocity[:1]) if list(m.name) == ["arm"] else None,
        qos_profile_sensor_data,
    )
    node.create_subscription(
        DiagnosticArray,
        "/diagnostics",
        lambda m: status.update({s.name: {kv.key: kv.value for kv in s.values} for s in m.status}),
        50,
    )
    pubs = {
        "image": node.create_publisher(Image, "/camera/image_raw", profile("reliable")),
        "centroid": node.create_publisher(
            PointStamped, "/tracker/centroid", qos_profile_sensor_data
        ),
        "command": node.create_publisher(JointState, "/control/command", qos_profile_sensor_data),
        "encoder": node.create_publisher(JointState, "/actuator/encoder", qos_profile_sensor_data),
        "drive": node.create_publisher(JointState, "/sim/drive", qos_profile_sensor_data),
        "reference": node.create_publisher(PointStamped, "/control/reference", profile("latched")),
        "state": node.create_publisher(DiagnosticStatus, "/actuator/state", profile("latched")),
    }
    ref = PointStamped()
    ref.point.x = 128.0  # the stack's reference: the image's centre
    pubs["reference"].publish(ref)
    assert peer.spin_until(lambda: sum(u != 0.0 for u in drives) > 100, 40.0), "no loop"
    for name, pub in pubs.items():  # every peer publisher matched before the bad input
        assert peer.spin_until(pub.get_subscription_count, 10.0), name

    def now() -> float:
        return time.time()

    last = [to_stamp(now())]

    def stamp(kind: str) -> Time:
        """A stamp made as the message is: from the future, the far past, now, the last one
        again (repeated), 50 ms ago (before the controller's last: out of order)."""
        t = now()
        made = {
            "future": lambda: to_stamp(t + 1e3),
            "past": lambda: to_stamp(1.0),
            "now": lambda: to_stamp(t),
            "repeated": lambda: last[0],
            "out_of_order": lambda: to_stamp(t - 0.05),  # before the controller's last
        }[kind]()
        last[0] = made
        return made

    def joint(kind: str, values: list[float], stamp: Time) -> JointState:
        m = JointState()
        m.header.stamp = stamp
        m.name = ["rogue"]
        setattr(m, kind, values)
        return m

    def point(x: float, y: float, z: float, stamp: Time) -> PointStamped:
        m = PointStamped()
        m.header.stamp = stamp
        m.point.x, m.point.y, m.point.z = x, y, z
        return m

    def image(w: int, h: int, step: int, encoding: str, size: int, stamp: Time) -> Image:
        m = Image()
        m.header.stamp = stamp
        m.width, m.height, m.step, m.encoding = w, h, step, encoding
        m.data = bytes(size)
        return m

    def send(pub, msg) -> None:
        pub.publish(msg)
        peer.spin_until(lambda: False, 0.002)

    begun = time.monotonic()
    # stamps the actuator refuses for themselves first; then on-time ones, whose in-range
    # values make the peer a second command source (the stop that latches: below)
    kinds = ["out_of_order", "future", "past", "now", "repeated"]
    for kind in kinds:
        for v in ODD:
            send(pubs["command"], joint("velocity", [v], stamp(kind)))
            send(pubs["encoder"], joint("position", [v], stamp(kind)))
            send(pubs["drive"], joint("velocity", [v], stamp(kind)))
            for fields in ((v, 100.0, 5.0), (100.0, v, 5.0), (100.0, 100.0, v), (v, v, v)):
                send(pubs["centroid"], point(*fields, stamp(kind)))
            send(pubs["reference"], point(v, v, v, stamp(kind)))
        send(pubs["command"], joint("velocity", [], stamp(kind)))  # empty arrays
        send(pubs["encoder"], joint("position", [], stamp(kind)))
        send(pubs["drive"], joint("velocity", [], stamp(kind)))
        send(pubs["command"], joint("velocity", [5.0], stamp(kind)))  # in range, odd stamps
        for bad in (
            (16, 16, 16, "mono8", 10),  # buffer shorter than height x step
            (16, 16, 8, "mono8", 128),  # step shorter than a row
            (16, 16, 16, "bogus", 256),  # unknown encoding
            (16, 16, 16, "rgb8", 256),  # colour, but a mono-sized buffer
            (0, 0, 0, "mono8", 0),  # empty
            (64, 64, 64, "mono8", 64 * 64),  # a valid image of another size
        ):
            send(pubs["image"], image(*bad, stamp(kind)))
        for values in ([], [KeyValue(key="state", value="bogus")]):
            send(pubs["state"], DiagnosticStatus(name="/rogue", values=values))
    # a second command source, in range and on time but off the frame grid: the stamps'
    # rate is not the frame rate any more, and the actuator latches a stop (frame_rate)
    for _ in range(50):
        send(pubs["command"], joint("velocity", [1.0], stamp("now")))
        peer.spin_until(lambda: False, 0.008)
    # a flood at ten times the frame rate, bounded: 1000 commands, then 1000 centroids
    rates = {}
    for topic, bad in (
        ("command", lambda k, t: joint("velocity", [NAN if k % 2 else 1e6], t)),
        ("centroid", lambda k, t: point(NAN, NAN, 0.0, t)),
    ):
        n, start = int(10 * FS), now() + 0.1  # one second's worth, each stamped its instant
        msgs = [bad(k, to_stamp(start + k / (10 * FS))) for k in range(n)]
        flood, t0 = 0, time.monotonic()
        while flood < n:
            for _ in range(10):  # ten a frame period
                pubs[topic].publish(msgs[flood])
                flood += 1
            peer.spin_until(lambda: False, max(0.0, t0 + flood / (10 * FS) - time.monotonic()))
        rates[topic] = round(flood / (time.monotonic() - t0))
    bad_for = time.monotonic() - begun
    peer.spin_until(lambda: False, 1.5)  # the statuses of after the flood
    alive = {k: p.poll() for k, p in procs.items()}
    processes.stop_all()

    assert all(code is None for code in alive.values()), alive  # no node died
    assert drives and all(math.isfinite(u) and abs(u) <= COMMAND_LIMIT for u in drives)
    st = {name.strip("/"): values for name, values in status.items()}
    actuator, controller = st["actuator"], st["controller"]
    for key in ("invalid", "future", "stale", "out_of_order", "encoder_refused"):
        assert int(actuator.get(key, 0)) > 0, (key, actuator)
    assert int(actuator["command_publishers"]) == 2  # the controller and the peer
    assert int(controller["centroids_refused"]) > 0 and int(controller["lost"]) > 0
    assert int(controller["references_refused"]) > 0
    assert int(st["tracker"]["images_refused"]) >= 5 * len(kinds), st["tracker"]
    assert int(st["sim"]["drives_refused"]) > 0
    assert "EMERGENCY STOP (frame_rate" in (tmp_path / "actuator.log").read_text()  # the flood
    for log in tmp_path.glob("*.log"):
        text = log.read_text()
        assert "Traceback" not in text, text
        worst = repeated_lines(text).most_common(1)
        # each reason at most once a second (its first line at once): over the bad input
        # and the 1.5 s after it
        if worst:
            assert worst[0][1] <= bad_for + 1.5 + 2, (log.name, worst)
    print(
        f"bad input for {bad_for:.1f} s (floods of 1000 at {rates} /s): {len(drives)} drives,"
        f" all finite, |u| <= {max(abs(u) for u in drives):.3g}; actuator refusals"
        f" { ({k: actuator.get(k) for k in ('invalid', 'future', 'stale', 'out_of_order')}) }"
    )
    assert Path(tmp_path / "actuator.log").is_file()
