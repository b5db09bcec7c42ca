"""Centroid extraction: accuracy, weighting, area of interest, loss and recovery, a fast
(faint) marker, the dark level, bad images."""

import numpy as np
import pytest

from vs_sim.render import Sensor, SensorConfig
from vs_tracker.centroid import CentroidTracker, ImageError, TrackerConfig, dark_level


def spot(x, y, **kw):
    return Sensor(SensorConfig(**kw), seed=2).render(np.array([x]), np.array([y]))


def test_sub_pixel_accuracy_with_noise():
    errs = []
    for x in np.linspace(100.0, 101.0, 11):
        c = CentroidTracker().update(spot(x, 80.25))
        errs.append(c.x - x)
        assert c.y == pytest.approx(80.25, abs=0.05)
    assert np.max(np.abs(errs)) < 0.05


def test_binary_weighting_is_available():
    c = CentroidTracker(TrackerConfig(weighting="binary")).update(spot(60.5, 60.0))
    assert c.x == pytest.approx(60.5, abs=0.1)


def test_area_of_interest_follows_and_loss_gives_nan_then_recovers():
    t = CentroidTracker(TrackerConfig(roi_half_size=10))
    assert t.update(spot(50, 50)).searched_full_image
    c = t.update(spot(54, 50))
    assert not c.searched_full_image and c.x == pytest.approx(54, abs=0.05)
    jump = t.update(spot(200, 200))  # left the area of interest: whole image searched
    assert jump.searched_full_image and jump.x == pytest.approx(200, abs=0.05)
    dark = np.full((256, 256), 3, np.uint8)
    lost = t.update(dark)
    assert lost.lost and np.isnan(lost.y)
    back = t.update(spot(30, 40))
    assert not back.lost and back.x == pytest.approx(30, abs=0.05)


def streak(x_from, x_to, y=127.5, seed=0, **kw):
    """The simulator's frame of a marker moving from x_from to x_to at constant speed."""
    return Sensor(SensorConfig(**kw), seed=seed).render_path([x_from], [x_to], y, [1.0])


def test_a_fast_blurred_marker_is_kept_where_the_fixed_threshold_loses_it():
    """79 px in one exposure (a 22.5 px deadbeat step at 100 frames/s): no pixel of the streak
    is above 20 DN and the paper's fixed threshold finds nothing; thresholded at a fraction of
    its peak, above the noise floor, it is found at the exposure mean."""
    a, b = 127.5, 127.5 + 78.75
    errs = []
    for seed in range(10):
        img = streak(a, b, seed=seed)
        assert CentroidTracker(TrackerConfig(peak_fraction=0.0)).update(img).lost
        c = CentroidTracker().update(img)
        assert not c.lost and c.threshold < TrackerConfig().threshold
        assert c.y == pytest.approx(127.5, abs=0.1)
        errs.append(c.x - 0.5 * (a + b))
    assert np.sqrt(np.mean(np.square(errs))) < 0.75
    assert np.max(np.abs(errs)) < 1.5


def test_the_faint_threshold_follows_the_area_of_interest_to_the_whole_image():
    """A streak longer than the area of interest reaches its border: the whole image is
    searched in the same frame, at the faint threshold."""
    t = CentroidTracker()
    assert not t.update(spot(127.5, 127.5)).lost
    c = t.update(streak(127.5, 227.5))
    assert not c.lost and c.searched_full_image
    assert c.x == pytest.approx(177.5, abs=2.0)


def test_a_hot_pixel_does_not_hide_a_faint_marker():
    """A saturated pixel far from the streak: too few pixels for a marker above threshold, so
    it neither sets the peak nor weighs in; alone it is no marker."""
    img = streak(127.5, 127.5 + 78.75)
    clean = CentroidTracker().update(img)
    img[20, 30] = img[21, 30] = 255
    c = CentroidTracker().update(img)
    assert not c.lost and (c.x, c.y, c.pixels) == (clean.x, clean.y, clean.pixels)
    dark = Sensor(SensorConfig(), seed=0).blank()
    dark[20, 30] = 255
    assert CentroidTracker().update(dark).lost


@pytest.mark.parametrize("x_to", [60.0, 64.0, 70.0])
def test_a_bright_marker_is_thresholded_as_in_the_paper(x_to):
    """Still, slow or moving up to 10 px in an exposure: the marker peaks above threshold /
    peak_fraction, so the configured threshold applies and the centroid is the paper's."""
    img = streak(60.0, x_to, y=80.25, seed=3)
    c = CentroidTracker().update(img)
    paper = CentroidTracker(TrackerConfig(peak_fraction=0.0)).update(img)
    assert c.threshold == paper.threshold == TrackerConfig().threshold
    assert (c.x, c.y, c.pixels) == (paper.x, paper.y, paper.pixels)


@pytest.mark.parametrize("read_noise", [0.5, 1.5, 3.0])
def test_noise_alone_is_not_a_marker(read_noise):
    """A frame without the marker: the faint threshold stays above the noise (5 sd)."""
    for seed in range(30):
        dark = Sensor(SensorConfig(read_noise=read_noise), seed=seed).blank()
        assert CentroidTracker().update(dark).lost


@pytest.mark.parametrize("background, read_noise", [(4.0, 1.5), (10.0, 2.0), (30.0, 5.0)])
def test_dark_level_measures_the_background_and_the_noise_beside_the_marker(background, read_noise):
    img = streak(100.0, 180.0, y=60.0, seed=1, background=background, read_noise=read_noise)
    level, sd = dark_level(img)
    assert level == background
    # rounding to whole DN adds 1/12 DN^2
    assert sd == pytest.approx(np.hypot(read_noise, 12**-0.5), rel=0.05)
    assert dark_level(np.zeros((64, 64), np.uint8)) == (0.0, 0.0)


@pytest.mark.parametrize(
    "image, message",
    [
        (np.zeros((4, 4, 3), np.uint8), "2-D uint8"),
        (np.zeros((4, 4), np.uint16), "2-D uint8"),
        (np.zeros((0, 4), np.uint8), "empty"),
        ("not an image", "2-D uint8"),
    ],
)
def test_bad_images_raise_image_error(image, message):
    with pytest.raises(ImageError, match=message):
        CentroidTracker().update(image)


@pytest.mark.parametrize(
    "kw, message",
    [
        ({"threshold": 300}, "threshold"),
        ({"weighting": "peak"}, "weighting"),
        ({"roi_half_size": 0}, "roi_half_size"),
        ({"min_pixels": 0}, "min_pixels"),
        ({"peak_fraction": 1.0}, "peak_fraction"),
        ({"peak_fraction": -0.1}, "peak_fraction"),
        ({"noise_sigmas": -1.0}, "noise_sigmas"),
        ({"noise_sigmas": float("nan")}, "noise_sigmas"),
    ],
)
def test_bad_config(kw, message):
    with pytest.raises(ValueError, match=message):
        TrackerConfig(**kw)
