"""The recorder's bag survives its recorder: SIGKILLed mid-run, `vs bag repair` (vs_bags.repair)
gives back every message flushed before the kill, read by rosbags and by pip's mcap; a
disk that fills (a file size limit on the recorder's process) stops the recording with one
line, the bag closed and readable, the node still up."""

from __future__ import annotations

import resource
import signal
import subprocess
import time
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import make_reader

from vs_bags.reader import read_series
from vs_bags.repair import repair
from vs_bringup.processes import BIN, node_environment
from vs_recorder.recorder_node import FLUSH_PERIOD

RATE = 200.0  # encoder messages per second from the test peer
# what a kill may lose: the messages of the last flush period, and those on their way (the
# peer's executor, DDS, the recorder's queue and writer thread) on a loaded two-core host
MAY_LOSE_S = FLUSH_PERIOD + 0.5


def mcap_positions(bag: Path) -> list[float]:
    """position[0] of each /actuator/encoder message, read with pip's mcap (no rosbags)."""
    from vs_bags.typestore import typestore  # the CDR only: the reader is mcap's

    (path,) = bag.glob("*.mcap")
    store, out = typestore(), []
    with open(path, "rb") as f:
        for _, _, m in make_reader(f).iter_messages(["/actuator/encoder"]):
            msg: Any = store.deserialize_cdr(bytes(m.data), "sensor_msgs/msg/JointState")
            out.append(float(msg.position[0]))
    return out


def publish(peer, pub, first: int, count: int, width: int = 1) -> list[float]:
    """`count` encoder messages at RATE, position[0] = first, first + 1, ...; publish times."""
    from sensor_msgs.msg import JointState

    times = []
    next_at = time.monotonic()
    for k in range(first, first + count):
        msg = JointState()
        msg.header.stamp.sec, msg.header.stamp.nanosec = k // 1000, (k % 1000) * 1_000_000
        msg.name = ["arm"]
        msg.position = [float(k)] + [0.0] * (width - 1)
        pub.publish(msg)
        times.append(time.time())
        next_at += 1.0 / RATE
        peer.spin_until(lambda: time.monotonic() >= next_at, 1.0)  # noqa: B023
    return times


def test_a_killed_recorders_bag_is_repaired_with_every_flushed_message(processes, peer, tmp_path):
    from sensor_msgs.msg import JointState

    from vs_common.qos import profile

    bag, log = tmp_path / "bag", tmp_path / "recorder.log"
    args = ("-p", f"bag:={bag}", "-p", "topics:=['actuator/encoder']")
    rec = processes.start("recorder_node", *args, log=log)
    pub = peer.node.create_publisher(JointState, "/actuator/encoder", profile("reliable"))
    assert peer.spin_until(lambda: pub.get_subscription_count() > 0, 30.0), log.read_text()
    peer.spin_until(lambda: False, 0.5)
    sent = publish(peer, pub, 0, 700)  # 3.5 s
    killed_at = time.time()
    rec.send_signal(signal.SIGKILL)
    assert rec.wait(timeout=10) == -signal.SIGKILL
    publish(peer, pub, 700, 40)  # the graph goes on publishing: nobody records it
    assert not (bag / "metadata.yaml").exists()

    # the next start on that bag names the repair, in one line
    again = processes.start("recorder_node", *args, log=tmp_path / "again.log")
    assert again.wait(timeout=30) == 2
    said = (tmp_path / "again.log").read_text().strip().splitlines()
    assert said[-1] == (
        f"recorder_node: error: bag {bag} exists and was never closed (its recorder killed?):"
        f" `vs bag repair {bag}` rebuilds it; record to a new name"
    ), said

    result = repair(bag)
    got = result.messages["/actuator/encoder"]
    flushed = sum(t <= killed_at - MAY_LOSE_S for t in sent)  # surely on disk at the kill
    assert flushed <= got <= len(sent), (flushed, got, result)
    assert len(sent) - got <= MAY_LOSE_S * RATE + 1  # lost: at most the last 1.5 s (300)
    # every message kept, in order, none missing before the last one kept
    series = read_series(bag, {"/actuator/encoder": "position[0]"})["/actuator/encoder"]
    assert np.array_equal(series.value, np.arange(got, dtype=float))
    assert mcap_positions(bag) == list(range(got))
    assert repair(bag).healthy


def limited(size: int):
    """preexec_fn: a file size limit of `size` bytes, SIGXFSZ ignored (writes raise EFBIG)."""

    def apply() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (size, size))

    return apply


def test_a_full_disk_stops_the_recording_with_the_bag_closed(processes, peer, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from sensor_msgs.msg import JointState

    from vs_common.qos import profile

    bag, log = tmp_path / "bag", tmp_path / "recorder.log"
    limit = 600_000  # bytes: reached after about 2.2 s of 1.35 kB messages at 200 /s
    cmd = [str(BIN / "recorder_node"), "--ros-args", "-p", f"bag:={bag}"]
    cmd += ["-p", "topics:=['actuator/encoder']"]
    with open(log, "w") as out:
        rec = subprocess.Popen(  # noqa: PLW1509 - the limit must be set in the child
            cmd,
            stdout=out,
            stderr=subprocess.STDOUT,
            env=node_environment(),
            start_new_session=True,
            preexec_fn=limited(limit),
        )
    processes.procs.append(rec)  # stopped by the fixture whatever happens
    statuses: list[DiagnosticStatus] = []
    peer.node.create_subscription(
        DiagnosticArray, "/diagnostics", lambda m: statuses.extend(m.status), 10
    )
    pub = peer.node.create_publisher(JointState, "/actuator/encoder", profile("reliable"))
    assert peer.spin_until(lambda: pub.get_subscription_count() > 0, 30.0), log.read_text()
    peer.spin_until(lambda: False, 0.5)
    publish(peer, pub, 0, 1000, width=160)  # 5 s of them: 1.35 MB, beyond the limit
    assert peer.spin_until(lambda: "recording stopped" in log.read_text(), 10.0), log.read_text()
    assert rec.poll() is None  # the node stays up (and the loop, which it is not part of)
    errors = lambda: [s for s in statuses if s.level == DiagnosticStatus.ERROR]  # noqa: E731
    assert peer.spin_until(lambda: bool(errors()), 5.0)
    assert errors()[-1].message.startswith("recording stopped: the file size limit was hit")
    rec.send_signal(signal.SIGTERM)
    assert rec.wait(timeout=10) == 0
    text = log.read_text()
    assert "Traceback" not in text
    (line,) = [x for x in text.splitlines() if "recording stopped" in x]
    assert f"recording stopped: the file size limit was hit (writing {bag})" in line
    kept = int(line.split("closed with the ")[1].split()[0])
    assert 0 < kept < 1000
    assert (bag / "bag.mcap").stat().st_size <= limit
    assert repair(bag).healthy  # closed: summary, footer and metadata.yaml written
    series = read_series(bag, {"/actuator/encoder": "position[0]"})["/actuator/encoder"]
    assert np.array_equal(series.value, np.arange(kept, dtype=float))
    assert mcap_positions(bag) == list(range(kept))
