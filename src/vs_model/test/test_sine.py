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
