"""DiscreteTransfer: algebra, poles and frequency response, cross-checked against scipy.signal."""

import numpy as np
import pytest
from scipy import signal

from vs_model.errors import ModelError
from vs_model.transfer import DiscreteTransfer, z_roots


def test_frequency_response_matches_scipy_dbode():
    h = DiscreteTransfer([0.0, 0.3, 0.2], [1.0, -1.2, 0.5], 0.01)
    f = np.linspace(0.5, 49.5, 50)
    g, p = h.bode(f)
    w, mag, phase = signal.dbode(h.to_scipy(), w=2 * np.pi * f * h.dt)
    assert np.allclose(g, mag, atol=1e-9)
    # dbode unwraps from its own start; compare modulo 360.
    assert np.allclose(np.mod(p - phase + 180, 360) - 180, 0.0, atol=1e-9)


def test_averaging_filter_response_is_cosine_with_half_sample_lag():
    s = DiscreteTransfer([0.5, 0.5], [1.0], 1 / 100)
    f = np.array([1.0, 10.0, 20.0, 40.0])
    g, p = s.bode(f)
    assert np.allclose(g, 20 * np.log10(np.cos(np.pi * f / 100)))
    assert np.allclose(p, -180 * f / 100)


def test_series_and_feedback_compose_like_scipy():
    a = DiscreteTransfer([0.0, 1.0], [1.0, -1.0], 0.01)
    b = DiscreteTransfer([2.0, -1.0], [1.0, -1.0], 0.01)
    loop = (a * b).feedback()
    # (2w - w^2) / ((1-w)^2 + 2w - w^2) = 2w - w^2: eq. (4)'s closed loop is a FIR.
    assert np.allclose(loop.minreal().num, [0.0, 2.0, -1.0])
    assert np.allclose(loop.minreal().den, [1.0])
    f = np.array([3.0, 17.0])
    direct = a.frequency_response(f) * b.frequency_response(f)
    assert np.allclose(loop.frequency_response(f), direct / (1 + direct))


def test_poles_include_delays_and_roots_are_in_z():
    h = DiscreteTransfer([0.0, 0.0, 1.0], [1.0, -0.5], 0.01)
    assert sorted(np.abs(h.poles())) == pytest.approx([0.0, 0.5])
    assert z_roots([1.0, 1.0]) == pytest.approx([-1.0])
    assert h.input_delay() == 2


def test_quotient_removes_common_delays_and_refuses_non_causal():
    num = DiscreteTransfer([0.0, 0.5, 0.5], [1.0, -1.0], 0.01)
    den = DiscreteTransfer([0.0, 1.0], [1.0, -1.0], 0.01)
    q = (num / den).minreal()
    assert np.allclose(q.num, [0.5, 0.5]) and np.allclose(q.den, [1.0])
    with pytest.raises(ModelError, match="non-causal"):
        den / DiscreteTransfer([0.0, 0.0, 1.0], [1.0], 0.01)


def test_bad_inputs_are_model_errors():
    with pytest.raises(ModelError, match="zero denominator"):
        DiscreteTransfer([1.0], [0.0], 0.01)
    with pytest.raises(ModelError, match="non-finite"):
        DiscreteTransfer([np.nan], [1.0], 0.01)
    with pytest.raises(ModelError, match="sampling periods differ"):
        DiscreteTransfer.gain(1, 0.01) * DiscreteTransfer.gain(1, 0.002)


def test_filter_stable_runs_poles_outside_the_circle_backwards():
    """1 / (1 - 3 z^-1) diverges causally; its stable (anticausal) inverse has the same
    frequency response, and a transfer with its poles inside filters as `filter` does."""
    import math

    h = DiscreteTransfer(np.array([1.0, 0.5]), np.array([1.0, -3.0]), 0.01)
    n, f = np.arange(4000), 7.0
    x = np.sin(2 * math.pi * f * n * 0.01)
    y = h.filter_stable(x)
    e = np.exp(-2j * math.pi * f * n[1000:3000] * 0.01)
    measured = np.sum(y[1000:3000] * e) / np.sum(x[1000:3000] * e)
    assert measured == pytest.approx(h.frequency_response([f])[0], rel=1e-9)
    assert np.abs(y).max() < 1.0
    g = DiscreteTransfer(np.array([0.5]), np.array([1.0, -0.5]), 0.01)
    assert np.array_equal(g.filter_stable(x), g.filter(x))
