"""tracker_node and camera_node as processes: bad images, runtime parameters, a video file, a
missing device."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
from geometry_msgs.msg import PointStamped
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Image

from vs_sim.render import Sensor, SensorConfig

BIN = Path(sys.executable).parent


def image(pixels: np.ndarray, encoding: str = "mono8", sec: int = 0, data: bytes | None = None):
    msg = Image()
    msg.header.stamp.sec = sec
    msg.header.frame_id = "camera"
    msg.height, msg.width = pixels.shape[:2]
    channels = 1 if pixels.ndim == 2 else pixels.shape[2]
    msg.encoding = encoding
    msg.step = msg.width * channels * pixels.itemsize
    msg.data = pixels.tobytes() if data is None else data
    return msg


def spot(x: float, y: float) -> np.ndarray:
    return Sensor(SensorConfig(), seed=1).render(np.array([x]), np.array([y]))


def test_tracker_node_defines_an_output_for_every_bad_image(processes, peer, tmp_path):
    proc = processes.start("tracker_node", log=tmp_path / "tracker.log")
    node = peer.node
    got: dict[int, PointStamped] = {}
    sub = node.create_subscription(
        PointStamped,
        "/tracker/centroid",
        lambda m: got.__setitem__(m.header.stamp.sec, m),
        qos_profile_sensor_data,
    )
    pub = node.create_publisher(Image, "/camera/image_raw", 10)
    assert peer.spin_until(
        lambda: pub.get_subscription_count() > 0 and sub.get_publisher_count() > 0, 30.0
    )
    good = spot(100.25, 60.5)
    cases = [
        image(good, sec=1),  # tracked
        image(np.zeros((4, 4), np.uint8), "yuv422", sec=2),  # unsupported encoding
        image(good, sec=3, data=good.tobytes()[:1000]),  # truncated buffer
        image(np.dstack([good] * 3), "rgb8", sec=4),  # converted to mono8
        image(np.full((256, 256), 3, np.uint8), sec=5),  # dark: marker lost
        image(spot(30.0, 40.0), sec=6),  # marker back
        image(np.zeros((0, 0), np.uint8), sec=7),  # empty
    ]
    for msg in cases:  # resend while discovery completes on the best-effort reader's side
        for _ in range(10):
            pub.publish(msg)
            if peer.spin_until(lambda s=msg.header.stamp.sec: s in got, 1.0):
                break
    assert sorted(got) == [1, 2, 3, 4, 5, 6, 7]
    assert got[1].point.x == pytest_approx(100.25) and got[1].header.frame_id == "camera"
    for sec in (2, 3, 5, 7):
        assert math.isnan(got[sec].point.x) and math.isnan(got[sec].point.y)
    assert got[4].point.x == pytest_approx(100.25)
    assert got[6].point.x == pytest_approx(30.0)
    # out-of-range and unknown values at run time are refused; the node keeps running
    from rclpy.parameter_client import AsyncParameterClient

    client = AsyncParameterClient(node, "tracker")
    assert client.wait_for_services(timeout_sec=10.0)
    fut = client.set_parameters(
        [Parameter("threshold", value=999), Parameter("weighting", value="peak")]
    )
    peer.spin_until(fut.done, 10.0)
    assert [r.successful for r in fut.result().results] == [False, False]
    fut = client.set_parameters([Parameter("threshold", value=40)])
    peer.spin_until(fut.done, 10.0)
    assert fut.result().results[0].successful
    assert proc.poll() is None
    log = (tmp_path / "tracker.log").read_text()
    assert "unsupported encoding 'yuv422'" in log and "buffer of 1000 bytes" in log
    assert "marker lost" in log and "Traceback" not in log


def pytest_approx(x: float):
    import pytest

    return pytest.approx(x, abs=0.05)


def test_camera_node_publishes_a_video_file_with_capture_stamps(processes, peer, tmp_path):
    path = tmp_path / "marker.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 50.0, (128, 96))
    assert writer.isOpened()
    for k in range(40):
        frame = np.zeros((96, 128), np.uint8)
        cv2.circle(frame, (20 + 2 * k, 48), 4, 255, -1)
        writer.write(cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR))
    writer.release()
    frames: list[Image] = []
    sub = peer.node.create_subscription(Image, "/camera/image_raw", frames.append, 50)
    assert peer.spin_until(lambda: sub.get_publisher_count() == 0, 1.0)
    processes.start(
        "camera_node",
        "-p",
        f"source:={path}",
        "-p",
        "duration:=10.0",
        "-p",
        "wait_for_subscribers:=1",
        log=tmp_path / "camera.log",
    )
    peer.spin_until(lambda: len(frames) >= 40, 30.0)
    assert len(frames) == 40
    assert all(f.encoding == "mono8" and (f.width, f.height) == (128, 96) for f in frames)
    stamps = np.array([f.header.stamp.sec + f.header.stamp.nanosec * 1e-9 for f in frames])
    assert np.allclose(np.diff(stamps), 1 / 50.0, atol=1e-6)  # the file's instants, not arrival
    xs = [np.argmax(np.frombuffer(bytes(f.data), np.uint8).reshape(96, 128)[48]) for f in frames]
    assert xs[-1] - xs[0] > 60  # the marker moves across


def test_camera_node_missing_source_is_one_line_and_exit_2(ros_domain, tmp_path):
    for spec, message in [
        ("/dev/video99", "cannot open device"),
        (str(tmp_path / "none.avi"), "no such video file"),
        (str(tmp_path), "no images"),
    ]:
        p = subprocess.run(
            [str(BIN / "camera_node"), "--ros-args", "-p", f"source:={spec}"],
            capture_output=True,
            text=True,
            timeout=30,
        )
        assert p.returncode == 2, p.stderr
        assert message in p.stderr and "Traceback" not in p.stderr
