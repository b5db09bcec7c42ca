"""Properties of the image conversion (sensor_msgs/Image to mono8): whatever the message's size,
step, encoding, byte order and buffer, the result is a height x width uint8 array or an
ImageError saying what is wrong, never another exception."""

from dataclasses import dataclass

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from vs_tracker.centroid import ImageError
from vs_tracker.image import image_to_mono8

# bounded, reproducible, no example database in the tree
PROPERTY = settings(max_examples=200, deadline=None, derandomize=True, database=None)

ENCODINGS = ["mono8", "8UC1", "mono16", "16UC1", "rgb8", "bgr8", "rgba8", "bgra8"]
BYTES_PER_PIXEL = {"mono8": 1, "8UC1": 1, "mono16": 2, "16UC1": 2, "rgb8": 3, "bgr8": 3}


@dataclass
class Message:
    height: int
    width: int
    step: int
    encoding: str
    is_bigendian: int
    data: bytes


@st.composite
def messages(draw: st.DrawFn) -> Message:
    h, w = draw(st.integers(0, 24)), draw(st.integers(0, 24))
    encoding = draw(st.sampled_from(ENCODINGS) | st.sampled_from(["yuv422", "", "MONO8"]))
    row = w * BYTES_PER_PIXEL.get(encoding, 4)
    step = draw(st.sampled_from([row, row + 3, max(row - 1, 0)]) | st.integers(0, 128))
    size = draw(st.sampled_from([h * step, h * step + 1, max(h * step - 1, 0), 0]))
    data = draw(st.binary(min_size=size, max_size=size))
    return Message(h, w, step, encoding, draw(st.integers(0, 1)), data)


@PROPERTY
@given(messages())
def test_an_image_message_gives_a_mono8_array_or_says_what_is_wrong(msg):
    try:
        img = image_to_mono8(msg)
    except ImageError:
        return
    assert img.dtype == np.uint8 and img.shape == (msg.height, msg.width)
    assert msg.encoding.lower() in [e.lower() for e in ENCODINGS]
    assert len(msg.data) == msg.height * msg.step
