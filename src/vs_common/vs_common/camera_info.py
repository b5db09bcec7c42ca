"""sensor_msgs/CameraInfo beside every image (REP-104): same stamp and optical frame.

The image's frame is an optical frame (REP-103: z forward along the optical axis, x right, y down
in the image; `camera_optical_frame` by default). The centroid (/tracker/centroid) is in the
same frame in pixel units: x to the right and y down from the top-left pixel's centre, z the
number of lit pixels. The camera is not calibrated here: K, D, R and P are left zero, as the
message's documentation asks for an uncalibrated camera; a calibration tool fills them.
"""

from __future__ import annotations

OPTICAL_FRAME = "camera_optical_frame"


def camera_info(header: object, width: int, height: int) -> object:
    """An uncalibrated CameraInfo for an image of `width` x `height` pixels with `header`."""
    from sensor_msgs.msg import CameraInfo

    info = CameraInfo()
    info.header = header
    info.width, info.height = int(width), int(height)
    info.distortion_model = "plumb_bob"
    return info
