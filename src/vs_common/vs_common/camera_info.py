"""sensor_msgs/CameraInfo beside every image (REP-104): same stamp and optical frame.

The image's frame is an optical frame (REP-103: z forward along the optical axis, x right, y down
in the image; `camera_optical_frame` by default). The centroid (/tracker/centroid) is in the
same frame in pixel units: x to the right and y down from the top-left pixel's centre, z the
number of lit pixels. The camera is not calibrated here: K, D, R and P are left zero, as the
message's documentation asks for an uncalibrated camera; a calibration tool fills them.
"""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from sensor_msgs.msg import CameraInfo
    from std_msgs.msg import Header

OPTICAL_FRAME = "camera_optical_frame"


@functools.lru_cache(maxsize=4)
def _uncalibrated(width: int, height: int) -> CameraInfo:
    from sensor_msgs.msg import CameraInfo

    info = CameraInfo()
    info.width, info.height = width, height
    info.distortion_model = "plumb_bob"
    return info


def camera_info(header: Header, width: int, height: int) -> CameraInfo:
    """An uncalibrated CameraInfo for an image of `width` x `height` pixels with `header`:
    one message per size, built once and given each image's header (publish it before the
    next call; the per-frame path allocates nothing)."""
    info = _uncalibrated(int(width), int(height))
    info.header = header
    return info
