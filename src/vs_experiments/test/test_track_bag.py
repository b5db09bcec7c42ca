"""A bag of images and encoder readings without centroids: tracked offline, measured as if
the tracker had run, through `vs analyze compare`."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from vs_bags.reader import BagError, read_series, topic_counts
from vs_control.identification import SteppedSine
from vs_experiments.offline import sim_model, simulate_ident, write_bag
from vs_experiments.track_bag import track_images
from vs_sim.render import SensorConfig

VS = str(Path(sys.executable).parent / "vs")


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    """The same run twice: with the tracker's centroids, and with its images instead."""
    tmp = tmp_path_factory.mktemp("images")
    plan = SteppedSine(100.0, (3.0, 8.0, 15.0), (0.1,), 1.0, 1.0, min_measure_s=1.5)
    run = simulate_ident(
        sim_model(100.0), plan, sensor=SensorConfig(width=64, height=64), keep_images=True
    )
    write_bag(run, tmp / "centroids")
    write_bag(run, tmp / "images", leave_out=("centroid",))
    return run, tmp / "centroids", tmp / "images"


def test_the_images_tracked_offline_are_the_trackers_centroids(bags):
    run, with_c, images = bags
    assert "/tracker/centroid" not in topic_counts(images)
    series, bad = track_images(images, "/camera/image_raw")
    recorded = read_series(with_c, {"/tracker/centroid": "point.x"})["/tracker/centroid"]
    assert bad == 0 and len(series) == run.stamp.size
    assert np.array_equal(series.stamp, recorded.stamp)
    assert np.array_equal(series.value, recorded.value, equal_nan=True)  # the same tracker


def test_compare_on_the_image_bag_equals_compare_on_the_centroid_bag(bags, tmp_path):
    run, with_c, images = bags
    out = {}
    for name, bag in (("centroids", with_c), ("images", images)):
        p = subprocess.run(
            [VS, "analyze", "compare", str(bag), "--json", str(tmp_path / f"{name}.json")],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert p.returncode == 0, p.stderr
        out[name] = (p.stdout, json.loads((tmp_path / f"{name}.json").read_text()))
    said = f"tracked its {run.stamp.size} images (/camera/image_raw) offline"
    assert said in out["images"][0]
    assert "offline" not in out["centroids"][0]
    for path in ("camera", "motor"):
        assert out["images"][1][path]["error"] == out["centroids"][1][path]["error"]


def test_a_bag_without_centroids_or_images_says_what_is_missing(bags, tmp_path):
    run, _, _ = bags
    bare = tmp_path / "bare"
    write_bag(replace(run, images=None), bare, leave_out=("centroid",))
    p = subprocess.run([VS, "analyze", "compare", str(bare)], capture_output=True, text=True)
    assert p.returncode == 2 and "no /tracker/centroid messages" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1
    with pytest.raises(BagError, match="no /camera/image_raw images to track"):
        track_images(bare, "/camera/image_raw")
