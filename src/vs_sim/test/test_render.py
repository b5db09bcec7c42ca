"""Exposure-integrated rendering: light, position and blur of the spot."""

import numpy as np
import pytest

from vs_sim.render import Sensor, SensorConfig, pixel_profile

QUIET = SensorConfig(background=0.0, read_noise=0.0, spot_peak=100.0)


def centroid(img):
    w = img.astype(float)
    ys, xs = np.indices(img.shape)
    return (w * xs).sum() / w.sum(), (w * ys).sum() / w.sum()


def test_pixel_profile_sums_to_one_and_is_centred():
    p = pixel_profile(np.array([10.3]), 0, 21, 2.0)
    assert p.sum() == pytest.approx(1.0, abs=1e-6)
    assert (p[0] * np.arange(21)).sum() == pytest.approx(10.3, abs=1e-5)


def test_still_spot_has_sub_pixel_centroid_and_peak():
    img = Sensor(QUIET).render(np.array([100.3]), np.array([50.7]))
    x, y = centroid(img)
    assert x == pytest.approx(100.3, abs=0.02) and y == pytest.approx(50.7, abs=0.02)
    assert 80 <= img.max() <= 100


def test_motion_blur_spreads_the_light_and_centres_on_the_mean():
    xs = np.linspace(80.0, 120.0, 400)
    img = Sensor(QUIET).render(xs, np.full_like(xs, 60.0))
    x, _ = centroid(img)
    assert x == pytest.approx(100.0, abs=0.05)
    lit = np.flatnonzero(img[60] > 5)
    assert lit.min() < 82 and lit.max() > 118  # a trace, not a dot
    assert img.max() < 30  # the light of one spot spread over 40 px


def test_saturation_and_quantisation():
    img = Sensor(SensorConfig(spot_peak=1000.0)).render(np.array([10.0]), np.array([10.0]))
    assert img.dtype == np.uint8 and img.max() == 255


def test_marker_outside_the_image_renders_nothing():
    s = Sensor(SensorConfig())
    img = s.render(np.array([-50.0]), np.array([-50.0]))
    assert img.max() < 20  # noise only
    assert s.render(np.array([np.nan]), np.array([np.nan])).max() < 20
