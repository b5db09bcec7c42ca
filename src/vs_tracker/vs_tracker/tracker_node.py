"""`tracker_node`: /camera/image_raw -> /tracker/centroid (thin wrapper over CentroidTracker).

The centroid (geometry_msgs/PointStamped) carries the image's header: its stamp and its optical
frame (REP-103). x and y are in pixels, x to the right and y down from the centre of the
top-left pixel; they are NaN when the marker is lost; z is the number of pixels above
threshold. A faint (fast, blurred) marker is thresholded below `threshold` (`peak_fraction`,
`noise_sigmas`: vs_tracker.centroid); such frames are counted (`marker_faint_frames`). Images
that cannot be tracked (unsupported encoding, a buffer shorter or longer than height x step)
give a NaN centroid and a log line (each text at most once a second); the node keeps running.
rgb8/bgr8/rgba8/bgra8 and mono16 images are converted to mono8.
"""

from __future__ import annotations

import math
import re
from dataclasses import replace
from typing import Any

from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import SetParametersResult
from sensor_msgs.msg import Image

from vs_common import topics as T
from vs_common.diagnostics import LatencyWindow, StampGaps, StatusPublisher
from vs_common.node import VsNode, run
from vs_common.parameters import Parameter, ParameterSchema, StartupError, qos_parameter
from vs_common.stamps import from_stamp

from .centroid import WEIGHTINGS, CentroidTracker, ImageError, TrackerConfig
from .image import image_to_mono8

C = TrackerConfig()  # the defaults
PARAMETERS = ParameterSchema(
    Parameter("threshold", C.threshold, "illuminated above, DN", 0, 254, runtime=True),
    Parameter("weighting", C.weighting, "centre-of-mass weights", choices=WEIGHTINGS, runtime=True),
    Parameter("roi_half_size", C.roi_half_size, "area of interest, px", 2, 4096, runtime=True),
    Parameter("min_pixels", C.min_pixels, "fewest lit pixels", 1, 100000, runtime=True),
    Parameter(
        "peak_fraction",
        C.peak_fraction,
        "faint marker: threshold at this fraction of its peak (0: never)",
        0.0,
        1.0,
        runtime=True,
    ),
    Parameter(
        "noise_sigmas",
        C.noise_sigmas,
        "faint marker: lowest threshold, noise sd above the background",
        0.0,
        100.0,
        runtime=True,
    ),
    qos_parameter("centroid", "best_effort"),
    qos_parameter("image", "newest"),
)


class TrackerNode(VsNode):
    """Centroid of the marker in each image (OpenCV moments, intensity-weighted)."""

    PARAMETERS = PARAMETERS
    RUNTIME_PARAMETERS = PARAMETERS.runtime

    def __init__(self) -> None:
        super().__init__("tracker")
        v = PARAMETERS.declare(self)
        try:
            values: dict[str, Any] = {k: v[k] for k in self.RUNTIME_PARAMETERS}  # checked here
            self.config = TrackerConfig(**values)
        except ValueError as exc:
            raise StartupError(str(exc)) from None
        self.tracker = CentroidTracker(self.config)
        self.add_on_set_parameters_callback(self.on_parameters)
        self.pub = self.create_publisher(PointStamped, T.CENTROID.name, v.qos("centroid"))
        self.create_subscription(Image, T.IMAGE.name, self.on_image, v.qos("image"))
        self.was_lost = False
        self.lost_count = 0
        self.faint_count = 0  # frames whose marker was thresholded below `threshold`
        self.warned: set[str] = set()
        self.images = 0
        self.refused = 0  # images that could not be tracked (encoding, size, step)
        self.gaps = StampGaps()  # images missing between stamps: dropped by the camera or skipped
        self.latency = LatencyWindow()  # image stamp to centroid published, s
        self.status = StatusPublisher(self, self.diagnostics)

    def on_parameters(self, params: list) -> SetParametersResult:
        fields = set(self.RUNTIME_PARAMETERS)
        try:
            changes = {p.name: p.value for p in params if p.name in fields}
            config = replace(self.config, **changes)
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.config = config
        self.tracker.config = config
        return SetParametersResult(successful=True)

    def on_image(self, msg: Image) -> None:
        self.images += 1
        t = from_stamp(msg.header.stamp)
        self.gaps.add(t)
        out = PointStamped()
        out.header = msg.header
        try:
            image = image_to_mono8(msg)
            if msg.encoding.lower() not in ("mono8", "8uc1") and msg.encoding not in self.warned:
                self.warned.add(msg.encoding)
                self.get_logger().warn(f"converting {msg.encoding} images to mono8")
            c = self.tracker.update(image)
            out.point.x, out.point.y, out.point.z = c.x, c.y, float(c.pixels)
            if c.lost and not self.was_lost:
                self.get_logger().warn("marker lost: publishing NaN until it returns")
            elif not c.lost and self.was_lost:
                self.get_logger().info(f"marker found again at ({c.x:.1f}, {c.y:.1f})")
            self.was_lost = c.lost
            self.lost_count += c.lost
            self.faint_count += not c.lost and c.threshold < self.config.threshold
        except ImageError as exc:
            self.refused += 1
            # once a second per kind of fault, whatever its numbers
            self.report("error", f"image not tracked: {exc}", key=re.sub(r"\d+", "#", str(exc)))
            out.point.x = out.point.y = math.nan
            out.point.z = 0.0
        self.pub.publish(out)
        self.latency.add(self.get_clock().now().nanoseconds * 1e-9 - t)

    def diagnostics(self) -> tuple[str, str, dict[str, object]]:
        values = {
            "images": self.images,
            "images_missing": self.gaps.missing,
            "images_refused": self.refused,
            "marker_lost_frames": self.lost_count,
            "marker_faint_frames": self.faint_count,
            **self.latency.summary(),
        }
        if self.was_lost:
            return "warn", "marker lost", values
        return "ok", "tracking", values

    def destroy_node(self) -> None:
        self.get_logger().info(
            f"tracked {self.images} images; {self.gaps.missing} missing between stamps"
        )
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Console script `tracker_node`."""
    return run(TrackerNode, args, name="tracker_node")


if __name__ == "__main__":
    raise SystemExit(main())
