"""vs_analysis.noise: the bootstrap gives the chi2 that noise gives, and only noise."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vs_analysis.frequency import Point, Segment, response, segments
from vs_analysis.noise import calibrate, replicate

FS = 100.0
FREQS = (2.0, 4.0, 5.0)  # whole samples per period: 50, 25, 20
AMP, GAIN, LAG = 1.0, 0.8, 0.3


def stepped_sine(periods: int = 26, distortion: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Input and noise-free output of a stepped sine through a gain and a phase lag, with an
    optional 5th harmonic on the output (a deterministic distortion the estimator leaves)."""
    x, y = [], []
    for f in FREQS:
        w = 2 * np.pi * f * np.arange(round(periods * FS / f)) / FS
        x.append(AMP * np.sin(w))
        y.append(GAIN * AMP * np.sin(w - LAG) + distortion * np.sin(5 * (w - LAG)))
    return np.concatenate(x), np.concatenate(y)


def exact_chi2(sigma: float):  # noqa: ANN201
    """chi2 of ln(H / H_true) with the exact sds for white output noise sigma: each of ln|H|
    and arg H has sd sqrt(2 / N) sigma / |output phasor| over N samples (2 dof per point)."""

    def chi2(name: str, measured: list[Point], truth: list[Point]) -> tuple[float, int]:
        total, dof = 0.0, 0
        by = {p.start: p for p in truth}
        for p in measured:
            n = p.periods * FS / p.f_hz  # one block per period here
            sd = math.sqrt(2.0 / n) * sigma / (abs(by[p.start].h) * p.input_amplitude)
            r = np.log(p.h / by[p.start].h)
            total += (r.real**2 + r.imag**2) / sd**2
            dof += 2
        return total, dof

    return chi2


def test_white_noise_with_exact_sds_gives_one_per_degree_of_freedom():
    """The statistics' number: chi2 of the true response with exact sds is 1 per dof; the
    bootstrap of one recording measures it (100 replicates: 6 % scatter on 1.0)."""
    x, y = stepped_sine()
    sigma = 0.02
    y = y + np.random.default_rng(3).normal(0.0, sigma, y.size)
    segs = segments(x, FS)
    assert [round(s.f_hz, 3) for s in segs] == list(FREQS)
    cal = calibrate(FS, {"path": (x, y)}, segs, exact_chi2(sigma), replicates=100)
    assert 0.8 < cal.scale["path"] < 1.25, cal.scale
    assert 0 < cal.sd("path") < 0.1
    # sds twice the true scatter: noise gives a quarter of the dof
    wide = calibrate(FS, {"path": (x, y)}, segs, exact_chi2(2 * sigma), replicates=100)
    assert wide.scale["path"] == pytest.approx(cal.scale["path"] / 4, rel=1e-9)


def test_a_deterministic_residual_counts_as_noise_the_generous_side():
    """A 5th harmonic on the output (which the estimator does not fit) and no noise at all: the
    blocks resample it as if it were noise, so the calibration gives it a chi2 above 0 (the
    verdict errs towards 'not noise' only for misfits larger than it)."""
    x, y = stepped_sine(distortion=0.05)
    segs = segments(x, FS)
    cal = calibrate(FS, {"path": (x, y)}, segs, exact_chi2(0.02), replicates=8)
    assert cal.scale["path"] > 0.1


def test_a_replicate_keeps_the_missing_samples_missing_and_adds_no_others():
    """Blocks of a quarter period from the segment's own residual, each with one sign."""
    x, y = stepped_sine()
    y = y + np.random.default_rng(4).normal(0.0, 0.02, y.size)
    y[[100, 1001, 1500]] = np.nan
    segs = segments(x, FS)
    clean = np.where(np.isfinite(y), 0.0, np.nan)
    out = replicate(clean, y, segs, FS, np.random.default_rng(5))
    a, b = segs[0].crossings[0], segs[-1].crossings[-1]
    assert set(np.flatnonzero(np.isnan(out[a:b])) + a) == {100, 1001, 1500}
    for s in segs:
        lo, hi = s.crossings[0], s.crossings[-1]
        own = np.abs(np.nan_to_num(y[lo:hi]))
        got = np.abs(out[lo:hi][np.isfinite(out[lo:hi])])
        assert np.isin(got, own).all()  # drawn from this segment's residual only
        assert not np.allclose(got, own[np.isfinite(y[lo:hi])])  # resampled, not copied


def test_responses_without_uncertainty_are_the_same_responses():
    """A prediction measured as the data are, without the scatter: same h and harmonics."""
    x, y = stepped_sine()
    y = y + np.random.default_rng(6).normal(0.0, 0.02, y.size)
    segs = segments(x, FS)
    full, bare = response(x, y, segs, FS), response(x, y, segs, FS, uncertainty=False)
    assert [p.h for p in full] == [p.h for p in bare]
    assert [p.harmonic3 for p in full] == [p.harmonic3 for p in bare]
    assert all(math.isnan(p.gain_sd_db) for p in bare)


def test_a_path_that_no_replicate_can_measure_keeps_the_nominal_units():
    """No segment with whole periods after settling: nothing to bootstrap, no error; the
    verdict falls back to the sds' own units (1 per dof)."""
    x, y = stepped_sine()
    # each segment cut to 3 periods: none left to measure after the 2 settling ones
    segs = [Segment(s.f_hz, s.crossings[:4]) for s in segments(x, FS)]
    assert len(segs) == 3
    cal = calibrate(FS, {"path": (x, y)}, segs, exact_chi2(0.02), replicates=4)
    assert cal.scale == {"path": 1.0} and cal.per_replicate == {"path": ()}
    assert cal.sd("path") == math.inf
