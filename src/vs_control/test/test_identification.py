"""The stepped-sine plan of the closed-loop identification."""

import numpy as np
import pytest

from vs_control.identification import SteppedSine, encoder_loop_gain
from vs_model.errors import ModelError


def test_default_plan_is_the_papers_range():
    plan = SteppedSine.default(200.0)
    assert plan.frequencies[0] == pytest.approx(2.0) and plan.frequencies[-1] == pytest.approx(40.0)
    segs = plan.segments()
    assert segs[0].start == 0 and all(a.stop == b.start for a, b in zip(segs, segs[1:]))
    r = plan.reference()
    assert r.size == segs[-1].stop and np.max(np.abs(r)) <= 0.05 + 1e-12


def test_several_amplitudes_repeat_the_frequencies():
    plan = SteppedSine(100.0, (5.0, 10.0), (0.1, 0.3))
    assert [(s.frequency, s.amplitude) for s in plan.segments()] == [
        (5.0, 0.1),
        (10.0, 0.1),
        (5.0, 0.3),
        (10.0, 0.3),
    ]


@pytest.mark.parametrize(
    "kw, message",
    [
        ({"frequencies": (60.0,)}, "fs/2"),
        ({"frequencies": ()}, "at least one"),
        ({"frequencies": (5.0,), "amplitudes": (0.0,)}, "amplitude"),
        ({"frequencies": (5.0,), "measure_periods": 0}, "measure_periods"),
    ],
)
def test_bad_plans(kw, message):
    with pytest.raises(ModelError, match=message):
        SteppedSine(100.0, **kw)


def test_encoder_loop_gain():
    assert encoder_loop_gain(0.01) == pytest.approx(50.0)
    with pytest.raises(ModelError):
        encoder_loop_gain(0.01, 2.5)
