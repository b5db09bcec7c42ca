"""The sim's messages: its image, its encoder reading and its ground truth, each stamped with
the frame's instant."""

from __future__ import annotations

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PointStamped
from sensor_msgs.msg import Image, JointState

from .rig import Frame


def image(frame: Frame, stamp: Time, frame_id: str) -> Image:
    """The frame's image, mono8."""
    img = Image()
    img.header.stamp = stamp
    img.header.frame_id = frame_id
    img.height, img.width = frame.image.shape
    img.encoding = "mono8"
    img.is_bigendian = 0
    img.step = img.width
    img.data = frame.image.tobytes()
    return img


def position(stamp: Time, value: float) -> JointState:
    """A position of the joint `arm` (rad)."""
    msg = JointState()
    msg.header.stamp = stamp
    msg.name = ["arm"]
    msg.position = [value]
    return msg


def point(stamp: Time, frame_id: str, x: float, y: float) -> PointStamped:
    """An image point, pixels."""
    pt = PointStamped()
    pt.header.stamp = stamp
    pt.header.frame_id = frame_id
    pt.point.x, pt.point.y = float(x), float(y)
    return pt
