"""vs_analysis.predict: linear models give the exact response; static maps are simulated."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vs_analysis.frequency import response, segments
from vs_analysis.predict import predict, predicted_motion
from vs_model.effects import DeadZone
from vs_model.modelfile import builtin


def sine_run(fs: float, f: float, amp: float, periods: int = 12):
    k = np.arange(int(periods * fs / f))
    u = amp * np.sin(2 * np.pi * f * k / fs)
    return u, np.cumsum(u) / fs


def test_linear_model_is_its_frequency_response():
    model = builtin("paper", 100.0)
    u, x = sine_run(100.0, 5.0, 1.0)
    segs = segments(u, 100.0)
    pts = response(u, x, segs, 100.0)
    pred = predict(model, 100.0, pts, pts, (x, x, u, segs))
    assert pred.motor[0] == pytest.approx(model.motor().frequency_response([5.0])[0], rel=1e-12)


@pytest.mark.parametrize("ratio", [0.2, 0.5, 0.8])
def test_dead_zone_gain_is_the_describing_function(ratio):
    """A sine of amplitude A through a dead zone of width w: fundamental gain
    N = 1 - (2/pi) (asin(w/A) + (w/A) sqrt(1 - (w/A)^2))."""
    fs, f, amp = 1000.0, 2.0, 1.0  # 500 samples per period: sampling changes N < 1e-3
    u, x = sine_run(fs, f, amp)
    segs = segments(u, fs)
    model = builtin("paper", fs)
    enc, _ = predicted_motion(model.with_effect(DeadZone(width=ratio * amp)), u, x, segs)
    lin, _ = predicted_motion(model, u, x, segs)
    g = response(u, enc, segs, fs)[0].h / response(u, lin, segs, fs)[0].h
    n = 1 - (2 / math.pi) * (math.asin(ratio) + ratio * math.sqrt(1 - ratio**2))
    assert abs(g) == pytest.approx(n, rel=2e-3)
    assert abs(np.angle(g)) < 1e-3  # a dead zone adds no phase
