"""`camera_node`: /camera/image_raw (mono8) from a device, a video file or an image folder.

Stamps are the capture instants (see :mod:`vs_camera.source`), not the publish time. Files and
folders are paced at their frame rate; a device is read as fast as it delivers, on its own
thread so a slow subscriber never stalls the capture. A source that cannot be opened is a
one-line error and exit status 2.
"""

from __future__ import annotations

import threading
import time

from sensor_msgs.msg import CameraInfo, Image

from vs_common import topics as T
from vs_common.camera_info import OPTICAL_FRAME, camera_info
from vs_common.diagnostics import StatusPublisher
from vs_common.node import VsNode, run, timer_clock
from vs_common.parameters import Parameter, ParameterSchema, StartupError, qos_parameter
from vs_common.stamps import to_stamp

from .source import Capture, SourceError, open_source

PARAMETERS = ParameterSchema(
    Parameter("source", "", "device index, /dev/videoN, video file or folder"),
    Parameter("frame_rate", 0.0, "Hz (0: the source's own)", 0.0, 10000.0),
    Parameter("exposure", 0.0, "exposure, s (0: leave as is)", 0.0, 1.0),
    Parameter("loop", False, "replay a file or folder forever"),
    Parameter("frame_id", OPTICAL_FRAME, "frame_id of the images (an optical frame)"),
    Parameter("duration", 0.0, "stop after s (0: never)", 0.0, 1e7),
    Parameter("wait_for_subscribers", 0, "files: start once this many subscribers", 0, 100),
    qos_parameter("image", "reliable"),
    qos_parameter("camera_info", "reliable"),
)


class CameraNode(VsNode):
    """Publishes what a device, a video file or an image folder captures, as mono8 images."""

    PARAMETERS = PARAMETERS

    def __init__(self) -> None:
        super().__init__("camera")
        v = PARAMETERS.declare(self)
        spec, rate, exposure = v.text("source"), v.number("frame_rate"), v.number("exposure")
        self.loop = v.flag("loop")
        self.frame_id = v.text("frame_id")
        self.duration = v.number("duration")
        self.wait_subscribers = v.integer("wait_for_subscribers")
        try:
            self.source = open_source(spec, rate, exposure)
        except SourceError as exc:
            raise StartupError(str(exc)) from None
        if self.source.report is not None:
            for line in self.source.report.lines():
                self.get_logger().info(line)
        self.pub = self.create_publisher(Image, T.IMAGE.name, v.qos("image"))
        self.pub_info = self.create_publisher(CameraInfo, T.CAMERA_INFO.name, v.qos("camera_info"))
        self.published = 0
        self.started = time.monotonic()
        self.status = StatusPublisher(self, self.diagnostics)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self.capture_loop, daemon=True)
        self.thread.start()
        self.create_timer(0.05, self.check_done, clock=timer_clock(self))

    def diagnostics(self) -> tuple[str, str, dict[str, object]]:
        """Level, message and values of this node's /diagnostics status."""
        running = not self.stop.is_set()
        return (
            "ok" if running else "warn",
            "capturing" if running else "source ended",
            {"frames_published": self.published, "source": type(self.source).__name__},
        )

    def capture_loop(self) -> None:
        deadline = time.monotonic() + 10.0
        while (
            not self.source.live
            and self.pub.get_subscription_count() < self.wait_subscribers
            and time.monotonic() < deadline
            and not self.stop.is_set()
        ):
            time.sleep(0.01)
        try:
            while not self.stop.is_set():
                t_start = time.monotonic()
                for cap in self.source:
                    if self.stop.is_set():
                        return
                    if not self.source.live:  # pace files at their frame rate
                        delay = t_start + cap.index / self.source.frame_rate - time.monotonic()
                        if delay > 0:
                            time.sleep(delay)
                    self.publish(cap)
                if not self.loop or self.source.live:
                    break
        except SourceError as exc:
            self.get_logger().error(str(exc))
        finally:
            self.stop.set()

    def publish(self, cap: Capture) -> None:
        msg = Image()
        msg.header.stamp = to_stamp(cap.stamp)
        msg.header.frame_id = self.frame_id
        msg.height, msg.width = cap.image.shape
        msg.encoding = "mono8"
        msg.step = msg.width
        msg.data = cap.image.tobytes()
        self.pub.publish(msg)
        self.pub_info.publish(camera_info(msg.header, msg.width, msg.height))
        self.published += 1

    def check_done(self) -> None:
        over = self.duration > 0 and time.monotonic() - self.started > self.duration
        if over or self.stop.is_set():
            self.stop.set()
            self.get_logger().info(f"camera done: {self.published} frames published")
            self.finish(0)

    def destroy_node(self) -> None:
        self.stop.set()
        if self.thread.is_alive():
            self.thread.join(timeout=2.0)
        self.source.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Console script `camera_node`."""
    return run(CameraNode, args, name="camera_node")


if __name__ == "__main__":
    raise SystemExit(main())
