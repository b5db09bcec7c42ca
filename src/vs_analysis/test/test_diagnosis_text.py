"""vs_analysis.diagnosis_text: the misfit in words."""

from __future__ import annotations

import numpy as np

from vs_analysis.diagnosis_text import describe_misfit
from vs_analysis.frequency import Point


def _pts(f):
    return [Point(fi, 1 + 0j, 0.0, 0.0, 5, 1.0, 0.0, 0.0, 0.1) for fi in f]


def test_a_pure_delay_is_described_as_linear_phase_at_the_same_gain():
    f = np.arange(1.0, 21.0)
    r = 1j * (-2 * np.pi * f * 1.3e-3)  # ln(H_meas / H_model) of a 1.3 ms delay
    text = describe_misfit("camera", f, r, _pts(f))
    assert "phase lag growing linearly with frequency (-9.4 deg at 20 Hz)" in text
    assert "at the same gain" in text


def test_a_gain_peak_is_described():
    f = np.arange(1.0, 21.0)
    r = np.log(1 + 0.3 * (f / 20) ** 2) + 0j
    assert "gain rising by up to 2.28 dB (at 20 Hz)" in describe_misfit("motor", f, r, _pts(f))
