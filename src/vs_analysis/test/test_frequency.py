"""Segmentation and frequency responses from stepped sines, on synthetic data."""

import numpy as np
import pytest

from vs_analysis.frequency import AnalysisError, Grid, response, segments
from vs_control.identification import SteppedSine
from vs_model.transfer import DiscreteTransfer

FS = 100.0


def test_segments_are_found_from_the_data_alone():
    plan = SteppedSine(FS, (2.0, 7.5, 13.0, 20.0), (0.1,))
    segs = segments(plan.reference(), FS)
    assert [s.f_hz for s in segs] == pytest.approx([2.0, 7.5, 13.0, 20.0], rel=2e-3)


def test_response_of_a_known_filter_with_noise():
    plan = SteppedSine(FS, (3.0, 11.0, 19.0), (0.1,))
    x = plan.reference()
    h = DiscreteTransfer([0.3, 0.5, 0.2], [1.0], 1 / FS)
    y = h.filter(x) + np.random.default_rng(0).normal(scale=1e-4, size=x.size)
    pts = response(x, y, segments(x, FS), FS)
    f = np.array([p.f_hz for p in pts])
    expected = h.frequency_response(f)
    assert np.allclose([p.h for p in pts], expected, rtol=1e-2)
    assert all(p.coherence > 0.99 and p.gain_sd_db < 0.05 for p in pts)
    assert all(p.harmonic2 < 0.01 and p.harmonic3 < 0.01 for p in pts)  # linear: no harmonics


def test_a_dead_zone_shows_odd_harmonics():
    plan = SteppedSine(FS, (5.0,), (0.1,))
    x = plan.reference()
    y = np.sign(x) * np.maximum(np.abs(x) - 0.04, 0.0)
    (p,) = response(x, y, segments(x, FS), FS)
    assert p.harmonic3 > 0.05 and p.harmonic3 > 10 * p.harmonic2  # odd, not even


def test_frame_drops_are_counted_not_filled():
    stamps = np.arange(200) / FS
    g = Grid.from_stamps(np.delete(stamps, [50, 51, 120]))
    assert g.fs == pytest.approx(FS) and g.drops == 3
    placed = g.place(np.delete(stamps, [50]), np.ones(199), 200)
    assert np.isnan(placed[50]) and np.nansum(placed) == 199


def test_no_excitation_is_a_clear_error():
    with pytest.raises(AnalysisError, match="no sinusoidal excitation"):
        segments(np.r_[np.zeros(100), np.ones(100)], FS)
    with pytest.raises(AnalysisError, match="record a longer run"):
        Grid.from_stamps(np.arange(5) / FS)
