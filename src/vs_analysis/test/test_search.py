"""vs_analysis.search: the pieces that need no recording."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vs_analysis.search import Joint, encoder_counts


def test_encoder_counts_from_the_lattice_of_readings():
    q = 2 * math.pi / 2000
    x = 0.1 * np.sin(np.linspace(0, 20, 3000))
    assert encoder_counts(np.floor(x / q + 0.5) * q) == 2000.0
    assert encoder_counts(x) is None  # a continuous signal has no lattice


def test_a_trade_off_names_the_combination_the_data_determines():
    """Delay and exposure on a piecewise-linear motion: only d + a T/2 is seen (T = 2 ms).
    A covariance that determines d + 0.001 a to 2.5 us and leaves a free along d = 1.3 ms -
    0.001 a (sd 0.1): the pair is reported with correlation -1, the combination, its value
    (0.8 ms + 0.5 x 1 ms = 1.3 ms) and its sd; an uncorrelated pair is not reported."""
    from vs_model.effects import parse_effect
    from vs_model.modelfile import builtin

    model = (
        builtin("paper", 500.0)
        .with_effect(parse_effect("delay:seconds=0.0008"))
        .with_effect(parse_effect("exposure:fraction=0.5"))
    )
    m = np.array([-0.001, 1.0])  # the direction the data cannot see
    n = np.array([1.0, 0.001]) / math.hypot(1.0, 0.001)
    cov = 0.1**2 * np.outer(m, m) + (2.5e-6) ** 2 * np.outer(n, n)
    params = [("delay", "seconds"), ("exposure", "fraction")]
    (t,) = Joint(model, None, 4, params, cov).trade_offs()
    assert t.parameters == ("delay.seconds", "exposure.fraction")
    assert t.correlation < -0.999
    assert t.determined == "delay.seconds + 0.001 x exposure.fraction"
    assert t.value == pytest.approx(0.0013, rel=1e-9)
    assert t.sd == pytest.approx(2.5e-6, rel=0.01)
    independent = np.diag([1e-10, 1e-4])
    assert Joint(model, None, 4, params, independent).trade_offs() == []
