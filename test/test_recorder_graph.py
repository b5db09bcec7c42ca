"""The recorder in a stack: any topic (its type from the graph), the publishers' QoS in the
bag (a latched topic replays latched), the distribution's name, names resolved in its
namespace."""

from __future__ import annotations

import signal

import numpy as np
import pytest
import yaml
from rosbags.rosbag2 import Reader


def test_any_topic_with_its_offered_qos_and_the_distribution(processes, peer, tmp_path):
    from geometry_msgs.msg import PointStamped
    from std_msgs.msg import String

    from vs_common.qos import profile

    rec = processes.start(
        "recorder_node",
        *("-r", "__ns:=/left", "-p", f"bag:={tmp_path / 'bag'}"),
        # a topic outside the project's table, a latched one of the table, one never offered
        *("-p", "topics:=['operator/note','control/reference','nobody/here']"),
        log=tmp_path / "recorder.log",
    )
    node = peer.node
    note = node.create_publisher(String, "/left/operator/note", 10)
    ref = node.create_publisher(PointStamped, "/left/control/reference", profile("latched"))
    msg = PointStamped()
    msg.point.x = 120.0
    ref.publish(msg)  # before the recorder subscribes: latched, it still gets it
    assert peer.spin_until(lambda: note.get_subscription_count() > 0, 30.0)
    assert peer.spin_until(lambda: ref.get_subscription_count() > 0, 30.0)
    peer.spin_until(lambda: False, 0.5)
    for k in range(5):
        note.publish(String(data=f"note {k}"))
        peer.spin_until(lambda: False, 0.02)
    peer.spin_until(lambda: False, 0.5)
    rec.send_signal(signal.SIGTERM)
    assert rec.wait(timeout=10) == 0
    with Reader(tmp_path / "bag") as r:
        conns = {c.topic: c for c in r.connections}
        counts = {c.topic: c.msgcount for c in r.connections}
    assert counts == {"/left/operator/note": 5, "/left/control/reference": 1}
    assert conns["/left/operator/note"].msgtype == "std_msgs/msg/String"  # from the graph
    qos = conns["/left/control/reference"].ext.offered_qos_profiles
    assert [q.durability.name for q in qos] == ["TRANSIENT_LOCAL"]  # replays latched
    assert [q.reliability.name for q in qos] == ["RELIABLE"]
    meta = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())
    assert meta["rosbag2_bagfile_information"]["ros_distro"] == "jazzy"
    log = (tmp_path / "recorder.log").read_text()
    assert "recording /left/operator/note (std_msgs/msg/String), found on the graph" in log
    assert "never offered: /left/nobody/here" in log


def test_a_resent_frame_is_stored_once(processes, peer, tmp_path):
    """The lockstep sim sends a frame again when its command is lost, with the same stamp and
    bytes: the bag holds each frame once (two runs' bags stay equal whether or not a message
    was lost), and the closing line counts the copy."""
    from builtin_interfaces.msg import Time
    from sensor_msgs.msg import JointState

    from vs_common.qos import profile
    from vs_recorder.recorder_node import header_stamp

    log = tmp_path / "recorder.log"
    rec = processes.start(
        "recorder_node",
        *("-p", f"bag:={tmp_path / 'bag'}", "-p", "topics:=['actuator/encoder']"),
        log=log,
    )
    node = peer.node
    enc = node.create_publisher(JointState, "/actuator/encoder", profile("reliable"))
    assert peer.spin_until(lambda: enc.get_subscription_count() > 0, 30.0)
    peer.spin_until(lambda: False, 0.5)
    for frame in (0, 1, 1, 2):  # frame 1 resent
        msg = JointState()
        msg.header.stamp = Time(sec=0, nanosec=frame * 10_000_000)
        msg.position = [0.1 * frame]
        enc.publish(msg)
        peer.spin_until(lambda: False, 0.05)
    peer.spin_until(lambda: False, 0.5)
    rec.send_signal(signal.SIGTERM)
    assert rec.wait(timeout=10) == 0
    with Reader(tmp_path / "bag") as r:
        stamps = [header_stamp(raw) for _, _, raw in r.messages()]
    assert np.allclose(stamps, [0.0, 0.01, 0.02])
    assert "actuator/encoder 3 (0 missing) (1 resent, stored once)" in log.read_text()


@pytest.mark.parametrize(
    ("topics", "ready"),
    [
        ("['/left/tracker/centroid','/left/actuator/encoder']", "['tracker/centroid']"),
        ("['tracker/centroid','actuator/encoder']", "['/left/tracker/centroid']"),
        ("['/left/tracker/centroid']", "['/left/tracker/centroid']"),
    ],
    ids=["absolute-relative", "relative-absolute", "absolute-absolute"],
)
def test_names_a_user_writes_are_resolved_before_they_are_compared(
    processes, peer, tmp_path, topics, ready
):
    """In namespace /left, the recorded topics and ready_when_matched in any spelling: the
    recorder resolves both the ROS way (it compared a relative name with an absolute one and
    refused `vs launch sense --record B --set "recorder.topics=['/camera/image_raw', ...]"`),
    and announces itself ready once the centroid's publisher is matched."""
    from geometry_msgs.msg import PointStamped
    from std_msgs.msg import Empty

    from vs_common.qos import profile

    log = tmp_path / "recorder.log"
    processes.start(
        "recorder_node",
        *("-r", "__ns:=/left", "-p", f"bag:={tmp_path / 'bag'}"),
        *("-p", f"topics:={topics}", "-p", f"ready_when_matched:={ready}"),
        log=log,
    )
    node = peer.node
    pub = node.create_publisher(PointStamped, "/left/tracker/centroid", profile("sensor_data"))
    probe = node.create_publisher(Empty, "/left/vs/recorder_ready", 1)
    assert peer.spin_until(lambda: probe.get_subscription_count() > 0, 30.0), log.read_text()
    assert pub.get_subscription_count() == 1
    assert "matched the publishers of" in log.read_text()


def test_a_ready_name_not_recorded_is_a_one_line_refusal(processes, tmp_path):
    rec = processes.start(
        "recorder_node",
        *("-p", f"bag:={tmp_path / 'bag'}", "-p", "topics:=['/tracker/centroid']"),
        *("-p", "ready_when_matched:=['actuator/encoder']"),
        log=tmp_path / "recorder.log",
    )
    assert rec.wait(timeout=30) == 2
    said = (tmp_path / "recorder.log").read_text().strip().splitlines()
    assert said[-1].startswith(
        "recorder_node: error: ready_when_matched names actuator/encoder, which is not recorded"
    )
    assert "Traceback" not in "\n".join(said)
