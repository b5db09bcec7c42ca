"""sim_node and tracker_node as separate processes: lockstep repeatability, stamps carried from
the image to the centroid, the sim's bad parameters; the deadbeat's fast, blurred marker tracked
(the renderer's frames of its designed motion, and the live loop)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PointStamped
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from vs_bags.reader import read_series
from vs_control.loop_simulation import ControlLaw, simulate, steps
from vs_control.servo import ServoSettings, build_controller, design_model
from vs_sim.render import Sensor, SensorConfig
from vs_tracker.centroid import CentroidTracker, TrackerConfig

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


def deadbeat_exposures(step: float, fs: float = 100.0, n: int = 24) -> tuple[np.ndarray, ...]:
    """The deadbeat's designed motion for a step (px) at sample 2 and back at n / 2, on the
    live clock's plant (one frame of actuation delay, command limit 100): the marker's offset
    (px) at the start and end of each frame's exposure, and the loop's predicted centroid."""
    s = ServoSettings(kind="deadbeat", frame_rate=fs, actuation_delay=1.0 / fs)
    controller = build_controller(s)
    assert controller.plant is not None  # a synthesised controller keeps its design plant
    run = simulate(
        controller.plant, ControlLaw(controller, limit=100.0), steps(n, [(2, step), (n // 2, 0.0)])
    )
    px_per_command = design_model(s).loop_gain  # K_M K_I T: px per frame per command unit
    # command k acts from (k + 1) T (the actuation delay) to (k + 2) T: frame k + 2's exposure
    at = np.concatenate([[0.0, 0.0], np.cumsum(px_per_command * run.command)])[:n]  # at k T
    return np.concatenate([[0.0], at[:-1]]), at, run.output


@pytest.mark.parametrize("step", [22.5, 28.5])
def test_the_deadbeats_blurred_marker_is_tracked_in_every_frame(step):
    """The frames the renderer makes of a deadbeat step at 100 frames/s (22.5 px: 79 px in
    one exposure; 28.5 px, the largest step below the command limit: 100 px) and back. The
    paper's fixed threshold loses the marker in them; the tracker finds it in every frame at
    the exposure mean, the centroid the loop was designed on."""
    start, end, predicted = deadbeat_exposures(step)
    x0 = y = 127.5  # the sim's image centre
    assert np.allclose(0.5 * (start + end), predicted)  # the loop's centroid: the exposure mean
    assert np.max(np.abs(end - start)) > 3.0 * step  # the designed overshoot, within a frame
    sensor = Sensor(SensorConfig(), seed=7)
    images = [sensor.render_path([x0 + a], [x0 + b], y, [1.0]) for a, b in zip(start, end)]
    paper = CentroidTracker(TrackerConfig(peak_fraction=0.0))
    assert any(paper.update(img).lost for img in images)
    tracker = CentroidTracker()
    found = [tracker.update(img) for img in images]
    assert not any(c.lost for c in found)
    err = np.array([c.x for c in found]) - (x0 + predicted)
    assert np.max(np.abs(err)) < 2.5 and np.sqrt(np.mean(err**2)) < 1.0


def test_a_large_deadbeat_step_on_the_live_clock_loses_no_frame(ros_domain, tmp_path):
    """`vs launch servo --sim` at 100 frames/s, a 22.5 px step and back (issue 27: 19 frames
    lost): every centroid in the bag is a number and the tracker counted no lost frame, some
    faint. A run that failed or lost the marker while its nodes counted frames off their
    schedule (a shared machine) is run again, at most three times; one that failed without
    any such fault is a failure at once."""
    tried = []
    for attempt in range(3):
        where = tmp_path / f"run{attempt}"
        report = where / "report.json"
        argv = ["launch", "servo", "--sim", "--fs", "100", "--duration", "1.2"]
        argv += ["--record", str(where / "bag"), "--logs", str(where / "logs")]
        argv += ["--json", str(report), "--set", "controller.reference_steps=[0.2,22.5,0.7,0.0]"]
        p = subprocess.run([str(BIN / "vs"), *argv], capture_output=True, text=True, timeout=60)
        assert report.is_file(), p.stdout + p.stderr
        status = json.loads(report.read_text())["status"]
        node = {k.rsplit("/", 1)[-1]: v for k, v in status.items()}
        x = read_series(where / "bag", {"/tracker/centroid": "point.x"})["/tracker/centroid"]
        lost = int(np.sum(~np.isfinite(x.value)))
        tracker = node["tracker"]
        if p.returncode == 0 and lost == 0 and int(tracker["marker_lost_frames"]) == 0:
            assert len(x) >= 115
            assert int(tracker["marker_faint_frames"]) > 0  # the blurred frames
            return
        faults = {
            f"{n}.{key}": node.get(n, {}).get(key)
            for n, key in (
                ("sim", "frames_dropped"),
                ("sim", "drives_late"),
                ("tracker", "images_missing"),
                ("actuator", "commands_late"),
            )
            if float(node.get(n, {}).get(key, 0)) > 0
        }
        assert faults, f"exit {p.returncode}, {lost} frames lost, no fault against the schedule"
        tried.append((p.returncode, lost, faults))
    raise AssertionError(f"no run of 3 kept the marker: {tried}")
