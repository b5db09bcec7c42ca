"""Phasor fit at a known frequency."""

import numpy as np
import pytest

from vs_model.sine import phasor, ratio_db_deg


def test_phasor_recovers_amplitude_and_phase_despite_offset_drift_and_nans():
    k = np.arange(500)
    x = 3.0 * np.cos(2 * np.pi * 7 * k / 100 + 0.4) + 2.0 + 0.001 * k
    x[10] = np.nan
    a = phasor(x, 7.0, 100.0)
    assert abs(a) == pytest.approx(3.0, rel=1e-6) and np.angle(a) == pytest.approx(0.4, abs=1e-6)
    g, p = ratio_db_deg(a, phasor(np.cos(2 * np.pi * 7 * k / 100), 7.0, 100.0))
    assert g == pytest.approx(20 * np.log10(3)) and p == pytest.approx(np.degrees(0.4))


def test_too_few_samples():
    with pytest.raises(ValueError, match="fewer than 4"):
        phasor(np.array([1.0, np.nan, 2.0]), 1.0, 100.0)


def test_cached_fits_equal_a_fresh_least_squares_and_respect_the_gaps(monkeypatch):
    """The same segment twice (the second from the cache), then the same ends with a gap
    (NaNs): each equals numpy's lstsq on its own samples; the cache stays under its bound."""
    import numpy as np

    from vs_model import sine

    rng = np.random.default_rng(1)
    k = np.arange(1000, 1400)
    x = 3.0 * np.cos(2 * np.pi * 7.0 * k / 500.0 + 0.4) + 0.5 + rng.normal(0, 0.1, k.size)

    def lstsq(x: np.ndarray) -> complex:
        ok = np.isfinite(x)
        kk, w = k[ok], 2 * np.pi * 7.0 / 500.0
        b = np.column_stack([np.cos(w * kk), -np.sin(w * kk), np.ones(kk.size), kk - kk.mean()])
        c, *_ = np.linalg.lstsq(b, x[ok], rcond=None)
        return complex(c[0], c[1])

    first = phasor(x, 7.0, 500.0, 1000)
    again = phasor(x + 1.0, 7.0, 500.0, 1000)  # same basis, from the cache
    gap = x.copy()
    gap[100:130] = np.nan
    holed = phasor(gap, 7.0, 500.0, 1000)
    assert abs(first - lstsq(x)) < 1e-12 and abs(again - lstsq(x + 1.0)) < 1e-12
    assert abs(holed - lstsq(gap)) < 1e-12 and abs(holed - first) > 1e-6
    monkeypatch.setattr(sine, "BASIS_CACHE_BYTES", 40_000)
    for f in (1.0, 2.0, 3.0, 4.0):
        phasor(x, f, 500.0, 1000)
    assert sine._cached_bytes <= 40_000 or len(sine._CACHE) == 1
