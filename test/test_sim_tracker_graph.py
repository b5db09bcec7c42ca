"""sim_node and tracker_node as separate processes: lockstep repeatability, stamps carried from
the image to the centroid, the sim's bad parameters."""

from __future__ import annotations

import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from geometry_msgs.msg import PointStamped
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

BIN = Path(sys.executable).parent

FS = 200.0
FRAMES = 80
# the peer keeps every message (a short queue of centroids overflowed once the rig got fast)
EVERY_MESSAGE = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT
)


def closed_encoder_loop(processes, peer, tmp_path, tag):
    """Lockstep sim + tracker; the test peer closes a P loop on the encoder (a 10 Hz sine),
    sending frame k's drive once frame k's centroid is in too."""
    processes.start(
        "sim_node",
        "-p",
        "clock:=lockstep",
        "-p",
        f"frame_rate:={FS}",
        "-p",
        f"duration:={FRAMES / FS}",
        "-p",
        "seed:=4",
        "-p",
        "lockstep_timeout:=2.0",
        "-p",
        "wait_for:=['/tracker/centroid:1']",
        log=tmp_path / f"sim_{tag}.log",
    )
    # lockstep: the tracker queues every image (its live default keeps only the newest)
    processes.start(
        "tracker_node", "-p", "qos.image:=reliable", log=tmp_path / f"tracker_{tag}.log"
    )
    node = peer.node
    centroids: list[tuple[int, int, float, float]] = []
    encoders: list[tuple[int, int, float]] = []
    made = []
    drive = None

    waiting: dict[tuple[int, int], JointState] = {}  # frame -> its drive, until its centroid
    tracked: set[tuple[int, int]] = set()

    def send_when_tracked(frame: tuple[int, int]) -> None:
        # paced by the tracker too, as a servo loop is: the sim cannot run ahead of it
        if frame in waiting and frame in tracked and drive is not None:
            drive.publish(waiting.pop(frame))

    def on_encoder(msg: JointState) -> None:
        k = round((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9) * FS)
        encoders.append((msg.header.stamp.sec, msg.header.stamp.nanosec, msg.position[0]))
        ref = 0.2 * math.sin(2 * math.pi * 10.0 * k / FS)
        cmd = JointState()
        cmd.header.stamp = msg.header.stamp
        cmd.velocity = [0.5 * FS * (ref - msg.position[0])]
        frame = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        waiting[frame] = cmd
        send_when_tracked(frame)

    def on_centroid(m: PointStamped) -> None:
        centroids.append((m.header.stamp.sec, m.header.stamp.nanosec, m.point.x, m.point.y))
        frame = (m.header.stamp.sec, m.header.stamp.nanosec)
        tracked.add(frame)
        send_when_tracked(frame)

    made.append(
        node.create_subscription(JointState, "/actuator/encoder", on_encoder, EVERY_MESSAGE)
    )
    made.append(
        node.create_subscription(PointStamped, "/tracker/centroid", on_centroid, EVERY_MESSAGE)
    )
    # the sim starts once a drive publisher exists: create it when our subscriptions are matched
    assert peer.spin_until(lambda: all(sub.get_publisher_count() > 0 for sub in made), 30.0)
    peer.spin_until(lambda: False, 0.5)  # let the other side match our readers too
    drive = node.create_publisher(JointState, "/sim/drive", 10)
    t0 = time.monotonic()
    peer.spin_until(lambda: len(encoders) >= FRAMES and len(centroids) >= FRAMES, 60.0)
    print(
        f"run {tag}: {len(encoders)} encoder, {len(centroids)} centroid messages in "
        f"{time.monotonic() - t0:.1f} s"
    )
    peer.spin_until(lambda: False, 0.5)  # the last messages
    node.destroy_publisher(drive)
    for sub in made:
        node.destroy_subscription(sub)
    return encoders, centroids


def test_lockstep_runs_are_bit_for_bit_repeatable(processes, peer, tmp_path):
    enc_a, cen_a = closed_encoder_loop(processes, peer, tmp_path, "a")
    processes.stop_all()
    enc_b, cen_b = closed_encoder_loop(processes, peer, tmp_path, "b")
    # the frames both runs saw in full are identical (a trailing message may miss the cut)
    assert len(enc_a) >= FRAMES and enc_a[:FRAMES] == enc_b[:FRAMES]
    assert len(cen_a) >= FRAMES and cen_a[:FRAMES] == cen_b[:FRAMES]
    # the arm moved: the loop was closed through the graph
    assert np.ptp([e[2] for e in enc_a]) > 0.2
    # stamps go from the image to the centroid: every centroid has an encoder of the same instant
    enc_stamps = {(s, n) for s, n, _ in enc_a}
    assert all((s, n) in enc_stamps for s, n, _, _ in cen_a)


def test_sim_node_bad_parameters_exit_2_with_one_line(ros_domain):
    for arg, message in [
        ("frame_rate:=0.0", "out of range"),
        ("effects:=['warp']", "unknown effect"),
        ("clock:=sundial", "must be one of"),
    ]:
        p = subprocess.run(
            [str(BIN / "sim_node"), "--ros-args", "-p", arg],
            capture_output=True,
            text=True,
            timeout=30,
        )
        assert p.returncode == 2 and message in p.stderr and "Traceback" not in p.stderr


def test_camera_info_beside_each_image_in_the_optical_frame(processes, peer):
    """sensor_msgs/CameraInfo with each image's stamp, size and optical frame (REP-103/104),
    published while someone listens."""
    from sensor_msgs.msg import CameraInfo, Image

    processes.start("sim_node", "-p", "frame_rate:=100.0", "-p", "duration:=3.0")
    images, infos = {}, {}
    node = peer.node
    node.create_subscription(
        Image, "/camera/image_raw", lambda m: images.setdefault(m.header.stamp.nanosec, m), 10
    )
    node.create_subscription(
        CameraInfo, "/camera/camera_info", lambda m: infos.setdefault(m.header.stamp.nanosec, m), 10
    )
    assert peer.spin_until(lambda: len(set(images) & set(infos)) >= 20, 30.0)
    both = sorted(set(images) & set(infos))
    img, info = images[both[-1]], infos[both[-1]]
    assert (info.width, info.height) == (img.width, img.height) == (256, 256)
    assert info.header.frame_id == img.header.frame_id == "camera_optical_frame"
    assert info.header.stamp == img.header.stamp
    assert list(info.k) == [0.0] * 9  # uncalibrated, as the message documents


def test_realtime_duration_counts_from_the_loop_closing(processes, peer, tmp_path):
    """A command source on the graph whose first drive comes 0.4 s after frame 0 (discovery
    completing late under load): the sim runs its 0.5 s duration from that drive on, so the
    last frame is 0.5 s after the loop closed (not after frame 0), and it logs the frame."""
    fs, duration, late = 100.0, 0.5, 0.4
    node = peer.node
    drive = node.create_publisher(JointState, "/sim/drive", 10)
    stamps: list[float] = []
    first_drive: list[float] = []

    def on_encoder(msg: JointState) -> None:
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        stamps.append(t)
        if t - stamps[0] >= late - 1e-6:
            first_drive.append(first_drive[0] if first_drive else t)
            cmd = JointState()
            cmd.header.stamp = msg.header.stamp
            cmd.velocity = [0.0]
            drive.publish(cmd)

    node.create_subscription(JointState, "/actuator/encoder", on_encoder, EVERY_MESSAGE)
    log = tmp_path / "sim.log"
    sim = processes.start(
        "sim_node",
        "-p",
        f"frame_rate:={fs}",
        "-p",
        f"duration:={duration}",
        "-p",
        "wait_image_subscribers:=0",
        "-p",
        "wait_for:=['/actuator/encoder:1']",
        log=log,
    )
    peer.spin_until(lambda: sim.poll() is not None, 30.0)
    peer.spin_until(lambda: False, 0.2)
    assert sim.poll() == 0
    assert first_drive, "no frame reached the peer"
    # the drive for frame 40 closed the loop; frames to 40 + 50 follow (some may drop late)
    assert stamps[-1] - first_drive[0] >= duration - 1.5 / fs
    assert stamps[-1] - stamps[0] < late + duration + 0.1
    text = log.read_text()
    assert "loop closed at frame 4" in text and "the duration counts from here" in text
