"""Synthesis against the paper: eq. (4) exactly, eq. (3) derived (and where the print differs)."""

import math

import numpy as np
import pytest

from vs_control.paper import printed_eq3, printed_eq4
from vs_control.synthesis import deadbeat, factor, proportional, rst, solve_diophantine
from vs_model.effects import make_effect
from vs_model.errors import ModelError
from vs_model.modelfile import builtin
from vs_model.transfer import DiscreteTransfer

K = 1.7  # any loop gain: the coefficients scale as 1/K


def plant(name: str, fs: float = 100.0) -> DiscreteTransfer:
    return builtin(name, fs).with_loop_gain(K).plant()


def test_eq4_reproduced_exactly_from_the_plant_without_camera():
    c = deadbeat(plant("paper-no-camera"), "ramp")
    p = printed_eq4(K, 0.01)
    assert np.allclose(c.s, p.s) and np.allclose(c.r, p.r) and np.allclose(c.t, p.t)
    assert np.allclose(c.poles(), 0.0, atol=1e-6)  # deadbeat: every pole at the origin


def test_eq3_derived_from_the_plant_with_camera():
    """U[k] = +1/4 U[k-1] + 3/4 U[k-2] + (5 E[k] - 3 E[k-1]) / (2K); the paper prints -1/4."""
    c = deadbeat(plant("paper"), "ramp")
    assert np.allclose(c.s, [1.0, -0.25, -0.75])
    assert np.allclose(c.r * 2 * K, [5.0, -3.0])
    assert c.integrators() == 1  # "this has the effect to add an integrator"
    assert np.allclose(c.poles(), 0.0, atol=1e-5)
    printed = printed_eq3(K, 0.01)
    assert np.allclose(printed.r, c.r)  # the error terms agree
    assert printed.s[1] == pytest.approx(-c.s[1])  # the U[k-1] term has the opposite sign
    assert printed.integrators() == 0  # so the printed law has no integrator


def test_printed_eq3_has_a_hidden_pole_at_minus_one():
    """A S + B R = 1 + z^-1/2 - z^-2/2: poles 0.5 and -1, the -1 cancelled by the camera zero."""
    p = plant("paper")
    poles = np.sort_complex(printed_eq3(K, 0.01).poles(p))
    assert np.allclose(poles, [-1.0, 0.0, 0.5], atol=1e-9)
    assert not printed_eq3(K, 0.01).is_stable(p)


def test_controller_without_camera_model_is_unstable_on_the_camera_plant():
    """Eq. (4) on B/A with the camera: 2z^3 - 2z^2 + 3z - 1, poles of radius 1.1228."""
    poles = printed_eq4(K, 0.01).poles(plant("paper"))
    radii = np.sort(np.abs(poles))
    assert radii == pytest.approx([0.39661, 1.12280, 1.12280], abs=1e-4)


def test_eq3_on_the_plant_without_camera_is_unstable_too():
    radii = np.abs(deadbeat(plant("paper"), "ramp").poles(plant("paper-no-camera")))
    assert max(radii) == pytest.approx(2.2736, abs=1e-3)


def test_deadbeat_with_camera_settles_in_three_samples():
    c = deadbeat(plant("paper"), "ramp")
    y = c.closed_loop().step(20)
    assert np.allclose(y[3:], 1.0) and not np.isclose(y[2], 1.0)  # 30 ms < 0.1 s at 100 Hz
    ramp = np.arange(20.0)
    e = ramp - c.closed_loop().filter(ramp)
    assert np.allclose(e[3:], 0.0)  # ramp tracked with zero error: type-2 loop


def test_step_deadbeat_without_integrator_in_the_controller():
    c = deadbeat(plant("paper"), "step")
    assert c.integrators() == 0  # the motor already integrates
    assert np.allclose(c.closed_loop().step(10)[2:], 1.0)


@pytest.mark.parametrize("fs", [100.0, 500.0])
def test_deadbeat_is_finite_for_any_effect_model(fs):
    m = builtin("paper", fs).with_loop_gain(K)
    for spec in ("motor_lag", "delay", "compute_delay"):
        m = m.with_effect(make_effect(spec, **({"tau": 0.003} if spec == "motor_lag" else {})))
    c = deadbeat(m.plant(), "ramp")
    assert c.is_stable()
    y = c.closed_loop().step(60)
    assert np.allclose(y[-20:], 1.0, atol=1e-9)


def test_rst_target_poles_for_natural_period_ten():
    """omega_n = 1/(10 T), xi = 1/sqrt(2): poles of radius exp(-xi/10) = 0.9317."""
    c = rst(plant("paper", 500.0), natural_period=10.0, integrator=True)
    radii = np.sort(np.abs(c.poles()))
    assert radii[-2:] == pytest.approx([math.exp(-(2**-0.5) / 10)] * 2, rel=1e-6)
    assert c.integrators() == 1
    assert c.closed_loop().dc_gain() == pytest.approx(1.0)
    y = c.closed_loop().step(500)
    settle = np.flatnonzero(np.abs(y - 1) > 0.02)[-1] + 1
    assert settle / 500.0 == pytest.approx(0.12, abs=0.01)  # Fig. 12: "approximately 0.1 s"


def test_rst_without_integrator_has_unit_static_gain():
    c = rst(plant("paper", 500.0), natural_period=10.0)
    assert c.integrators() == 0 and c.closed_loop().dc_gain() == pytest.approx(1.0)


def test_factor_keeps_the_camera_zero_and_the_integrator():
    f = factor(plant("paper"))
    assert np.allclose(f.b_minus, [0.0, 1.0, 1.0]) and f.integrators == 1


def test_unstable_and_unsolvable_requests_are_errors():
    p = plant("paper", 500.0)
    with pytest.raises(ModelError, match="damping must be positive"):
        rst(p, damping=-0.5)
    with pytest.raises(ModelError, match="natural period must be positive"):
        rst(p, natural_period=0.0)
    with pytest.raises(ModelError, match="reference must be"):
        deadbeat(p, "parabola")
    with pytest.raises(ModelError, match="share a root"):
        solve_diophantine(np.array([1.0, -1.0]), np.array([0.0, 1.0, -1.0]), np.array([1.0]))
    with pytest.raises(ModelError, match="finite"):
        proportional(math.nan, 0.01)


def test_difference_equation_reads_like_the_paper():
    text = deadbeat(plant("paper"), "ramp").difference_equation(K)
    assert text.startswith("u[k] = 1/4 u[k-1] + 3/4 u[k-2] + (1/K)(5/2 e[k] - 3/2 e[k-1])")


def test_deadbeat_delay_margin_is_about_a_third_of_a_frame():
    """Eq. (3)'s controller tolerates a compute delay up to ~0.36 T: at 100 frames/s it is
    stable with 3.5 ms and unstable with 4 ms (the graph's realtime latency is 3 to 5 ms)."""
    c = deadbeat(plant("paper"), "ramp")

    def radius(seconds: float) -> float:
        m = (
            builtin("paper", 100.0)
            .with_loop_gain(K)
            .with_effect(make_effect("compute_delay", seconds=seconds))
        )
        return float(np.max(np.abs(c.poles(m.plant()))))

    assert radius(0.0035) == pytest.approx(0.990, abs=0.002)
    assert radius(0.004) == pytest.approx(1.033, abs=0.002)
