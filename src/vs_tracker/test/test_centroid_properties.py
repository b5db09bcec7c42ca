"""Properties of the centroid extraction: whatever the configuration and whatever the sequence
of mono8 images (any size from 1x1, 1xN and Nx1 up; black, white, constant, noise, spots;
the size changing between frames, so the area of interest may fall outside), the centroid is
either the 'lost' value (NaN x and y, no pixels) or inside the image, [0, width - 1] x
[0, height - 1], from at least min_pixels pixels; anything but a non-empty 2-D uint8 array is
refused with ImageError."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from vs_tracker.centroid import CentroidTracker, ImageError, TrackerConfig

# bounded, reproducible, no example database in the tree
PROPERTY = settings(max_examples=200, deadline=None, derandomize=True, database=None)

configs = st.builds(
    TrackerConfig,
    threshold=st.sampled_from([20, 0, 254]) | st.integers(0, 254),
    weighting=st.sampled_from(["intensity", "binary"]),
    roi_half_size=st.sampled_from([32, 2]) | st.integers(2, 80),
    min_pixels=st.sampled_from([3, 1]) | st.integers(1, 50),
    peak_fraction=st.sampled_from([0.5, 0.0]) | st.floats(0.0, 0.99),
    noise_sigmas=st.sampled_from([5.0, 0.0]) | st.floats(0.0, 20.0),
)
sizes = st.tuples(st.integers(1, 96), st.integers(1, 96)) | st.sampled_from(
    [(1, 1), (1, 200), (200, 1), (2, 2)]
)


@st.composite
def images(draw: st.DrawFn) -> np.ndarray:
    h, w = draw(sizes)
    kind = draw(st.sampled_from(["constant", "noise", "spots", "any"]))
    if kind == "constant":  # all black, all white, or any level
        return np.full((h, w), draw(st.sampled_from([0, 255]) | st.integers(0, 255)), np.uint8)
    if kind == "any":
        return draw(hnp.arrays(np.uint8, (h, w)))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    img = rng.integers(0, draw(st.integers(1, 256)), (h, w), dtype=np.uint8, endpoint=False)
    if kind == "spots":  # a few bright pixels and squares on the noise, edges included
        for _ in range(draw(st.integers(1, 4))):
            y, x = draw(st.integers(0, h - 1)), draw(st.integers(0, w - 1))
            r = draw(st.integers(0, 4))
            img[max(y - r, 0) : y + r + 1, max(x - r, 0) : x + r + 1] = draw(st.integers(0, 255))
    return img


@PROPERTY
@given(configs, st.lists(images(), min_size=1, max_size=6))
def test_the_centroid_is_lost_or_inside_the_image(config, frames):
    tracker = CentroidTracker(config)
    for img in frames:
        c = tracker.update(img)
        h, w = img.shape
        if c.lost:
            assert math.isnan(c.x) and math.isnan(c.y) and c.pixels == 0
            assert tracker.last is None
            continue
        assert 0.0 <= c.x <= w - 1 and 0.0 <= c.y <= h - 1, (c, img.shape)
        assert c.pixels >= config.min_pixels
        assert 0 <= c.threshold <= config.threshold
        assert tracker.last == (c.x, c.y)


not_mono8: st.SearchStrategy[object] = st.one_of(
    hnp.arrays(st.sampled_from([np.float32, np.float64, np.uint16, np.int8, np.bool_]), (4, 5)),
    hnp.arrays(np.uint8, st.sampled_from([(4,), (4, 5, 3), (2, 3, 1), (0, 5), (5, 0), ()])),
    st.lists(st.lists(st.integers(0, 255), min_size=1, max_size=4), min_size=1, max_size=4),
    st.none() | st.integers() | st.text(max_size=4),
)


@PROPERTY
@given(not_mono8)
def test_anything_but_a_non_empty_2d_uint8_array_is_refused(image):
    with pytest.raises(ImageError):
        CentroidTracker().update(image)
