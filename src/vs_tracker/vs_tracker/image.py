"""sensor_msgs/Image pixels as the tracker measures them (mono8), without ROS: the tracker
node and the offline tracking of a recorded bag use the same conversion."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import cv2
import numpy as np

from .centroid import ImageError

_COLOUR = {
    "rgb8": (3, cv2.COLOR_RGB2GRAY),
    "bgr8": (3, cv2.COLOR_BGR2GRAY),
    "rgba8": (4, cv2.COLOR_RGBA2GRAY),
    "bgra8": (4, cv2.COLOR_BGRA2GRAY),
}


class ImageMessage(Protocol):
    """The fields of a sensor_msgs/Image that the conversion reads."""

    @property
    def height(self) -> int: ...
    @property
    def width(self) -> int: ...
    @property
    def step(self) -> int: ...
    @property
    def encoding(self) -> str: ...
    @property
    def is_bigendian(self) -> int: ...
    @property
    def data(self) -> Sequence[int] | bytes | np.ndarray: ...


def image_to_mono8(msg: ImageMessage) -> np.ndarray:
    """A sensor_msgs/Image's pixels (an rclpy message or a rosbags one: the same fields) as a
    2-D uint8 array, or ImageError saying what is wrong."""
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    if h == 0 or w == 0:
        raise ImageError(f"empty image ({w}x{h})")
    enc = msg.encoding.lower()
    channels, bytes_per = {"mono8": (1, 1), "8uc1": (1, 1), "mono16": (1, 2), "16uc1": (1, 2)}.get(
        enc, (_COLOUR[enc][0], 1) if enc in _COLOUR else (0, 0)
    )
    if channels == 0:
        raise ImageError(f"unsupported encoding '{msg.encoding}' (use mono8)")
    if step < w * channels * bytes_per:
        raise ImageError(f"step {step} is shorter than a row of {w} {enc} pixels")
    data = msg.data
    if len(data) != h * step:
        raise ImageError(f"buffer of {len(data)} bytes, expected height x step = {h * step}")
    buf = np.frombuffer(
        bytes(data) if not isinstance(data, bytes | memoryview) else data, dtype=np.uint8
    ).reshape(h, step)
    if bytes_per == 2:
        dt = ">u2" if msg.is_bigendian else "<u2"
        rows = buf[:, : w * 2].copy().view(dt)
        return (rows >> 8).astype(np.uint8)
    img = buf[:, : w * channels]
    if channels == 1:
        return np.ascontiguousarray(img)
    return cv2.cvtColor(np.ascontiguousarray(img).reshape(h, w, channels), _COLOUR[enc][1])
