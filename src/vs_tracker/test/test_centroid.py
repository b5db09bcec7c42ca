"""Centroid extraction: accuracy, weighting, area of interest, loss and recovery, bad images."""

import numpy as np
import pytest

from vs_sim.render import Sensor, SensorConfig
from vs_tracker.centroid import CentroidTracker, ImageError, TrackerConfig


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
    ],
)
def test_bad_config(kw, message):
    with pytest.raises(ValueError, match=message):
        TrackerConfig(**kw)
