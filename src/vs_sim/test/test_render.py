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


def rounded_normal_moments(mean, sd):
    """Mean and standard deviation of clip(rint(N(mean, sd^2)), 0, 255)."""
    from scipy.special import ndtr

    v = np.arange(256.0)
    cdf = ndtr((np.r_[v - 0.5, 255.5] - mean) / sd)
    p = np.diff(cdf)
    p[0] += cdf[0]
    p[-1] += 1.0 - cdf[-1]
    m = (p * v).sum()
    return m, np.sqrt((p * (v - m) ** 2).sum())


def test_background_noise_has_the_configured_mean_and_deviation_and_changes_every_frame():
    cfg = SensorConfig(background=4.0, read_noise=1.5)
    s = Sensor(cfg, seed=4)
    frames = np.array([s.blank() for _ in range(12)], dtype=float)
    mean, sd = rounded_normal_moments(4.0, 1.5)  # 4.001, 1.527: rounding adds 1/12 DN^2
    assert frames.mean() == pytest.approx(mean, abs=0.02)
    assert frames.std() == pytest.approx(sd, rel=0.01)
    noise = frames - frames.mean()
    for a, b in zip(noise[:-1], noise[1:]):  # every frame its own noise
        assert not np.array_equal(a, b)
        assert abs(np.corrcoef(a.ravel(), b.ravel())[0, 1]) < 0.02


def test_lit_pixels_carry_fresh_read_noise_on_the_signal():
    cfg = SensorConfig(background=4.0, read_noise=1.5, spot_peak=60.0)
    s = Sensor(cfg, seed=5)
    stack = np.array([s.render(np.array([100.3]), np.array([50.7])) for _ in range(600)], float)
    amp = 60.0 * 2.0 * np.pi * 4.0
    signal = amp * np.outer(
        pixel_profile([50.7], 0, 256, 2.0)[0], pixel_profile([100.3], 0, 256, 2.0)[0]
    )
    for y, x in [(51, 100), (50, 101), (49, 98), (53, 103)]:  # from the peak to the flank
        mean, sd = rounded_normal_moments(4.0 + signal[y, x], 1.5)
        assert stack[:, y, x].mean() == pytest.approx(mean, abs=0.25)
        assert stack[:, y, x].std() == pytest.approx(sd, rel=0.1)


def test_the_closed_form_path_is_the_limit_of_many_instants():
    s = Sensor(SensorConfig(background=0.0, read_noise=0.0, spot_peak=1000.0))
    # two pieces of the exposure: 30 % at one speed, then 70 % at another
    ends = [(60.2, 75.0), (75.0, 131.9)]
    w = [0.3, 0.7]
    exact = s.render_path([a for a, _ in ends], [b for _, b in ends], 40.4, w)
    n = [1200, 2800]
    xs = np.concatenate([a + (b - a) * (np.arange(k) + 0.5) / k for (a, b), k in zip(ends, n)])
    weights = np.repeat(np.array(w) / n, n)
    many = s.render(xs, np.full_like(xs, 40.4), weights)
    diff = exact.astype(int) - many.astype(int)
    assert np.abs(diff).max() <= 1 and np.count_nonzero(diff) < 0.02 * np.count_nonzero(exact)
    x, y = centroid(exact)
    assert x == pytest.approx(float(xs @ weights), abs=0.01) and y == pytest.approx(40.4, abs=0.01)
    s = Sensor(QUIET)
    still = s.render_path([100.3], [100.3], 50.7, [1.0])
    assert np.array_equal(still, s.render(np.array([100.3]), np.array([50.7])))
    assert s.render_path([-50.0], [-40.0], 50.0, [1.0]).max() == 0  # outside the image
    assert s.render_path([np.nan], [10.0], 50.0, [1.0]).max() == 0
