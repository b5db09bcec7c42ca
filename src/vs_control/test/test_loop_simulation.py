"""Loop simulation and the thresholded integrator."""

import numpy as np
import pytest

from vs_control.loop_simulation import (
    ControlLaw,
    closed_loop_response,
    simulate,
    step_metrics,
    steps,
)
from vs_control.paper import printed_eq4
from vs_control.synthesis import deadbeat, proportional, rst
from vs_model.errors import ModelError
from vs_model.modelfile import builtin

CAM = builtin("paper", 100.0).with_loop_gain(1.0).plant()


def test_simulation_equals_the_linear_closed_loop():
    c = deadbeat(CAM, "ramp")
    run = simulate(CAM, ControlLaw(c), np.ones(30))
    assert np.allclose(run.output, closed_loop_response(c, CAM, 30))


def test_deadbeat_two_steps_settle_in_30_ms():
    ref = steps(120, [(10, 20.0), (60, -10.0)])
    m = step_metrics(simulate(CAM, ControlLaw(deadbeat(CAM, "ramp")), ref))
    assert [s.settling_samples for s in m] == [3, 3]


def test_eq4_diverges_on_the_camera_plant_and_saturation_bounds_the_command():
    ref = steps(200, [(10, 20.0)])
    run = simulate(CAM, ControlLaw(printed_eq4(1.0, 0.01)), ref, saturation=5.0)
    assert np.nanmax(np.abs(run.command)) <= 5.0
    assert step_metrics(run)[0].settling_samples is None
    free = simulate(CAM, ControlLaw(printed_eq4(1.0, 0.01)), ref, divergence=1e6)
    assert np.isnan(free.output[-1])  # stopped once |y| passed the divergence bound


def test_zero_threshold_is_the_linear_law_and_large_errors_integrate_normally():
    c = rst(builtin("paper", 500.0).with_loop_gain(1.0).plant(), integrator=True)
    rng = np.random.default_rng(3)
    r, y = rng.normal(size=50) * 10, rng.normal(size=50)
    a, b, d = ControlLaw(c), ControlLaw(c, 1e-12), ControlLaw(c, 0.01)
    ua = [a.update(ri, yi) for ri, yi in zip(r, y)]
    ub = [b.update(ri, yi) for ri, yi in zip(r, y)]
    ud = [d.update(ri, yi) for ri, yi in zip(r, y)]
    assert np.allclose(ua, ub) and np.allclose(ua, ud)  # |e| > 0.01 throughout


def test_threshold_freezes_the_integrator_for_small_errors():
    c = deadbeat(CAM, "ramp")
    law = ControlLaw(c, threshold=0.5)
    law.update(10.0, 0.0)
    frozen = law._x
    for _ in range(5):
        law.update(0.2, 0.0)  # |e| below the threshold
    assert law._x == frozen
    law.update(1.0, 0.0)
    assert law._x > frozen


def test_threshold_needs_an_integrator():
    with pytest.raises(ModelError, match="needs a controller with an integrator"):
        ControlLaw(proportional(2.0, 0.01), threshold=0.1)
    with pytest.raises(ModelError, match=">= 0"):
        ControlLaw(proportional(2.0, 0.01), threshold=-1.0)


def test_plant_without_delay_is_refused():
    from vs_model.transfer import DiscreteTransfer

    with pytest.raises(ModelError, match="at least one sample of delay"):
        simulate(
            DiscreteTransfer([1.0], [1.0], 0.01), ControlLaw(proportional(1, 0.01)), np.ones(3)
        )


def test_command_limit_bounds_the_law_and_its_memory():
    c = printed_eq4(1.0, 0.01)
    free = ControlLaw(c)
    bounded = ControlLaw(c, limit=2.0)
    for _ in range(3):
        u_free = free.update(100.0, 0.0)
        u_bounded = bounded.update(100.0, 0.0)
    assert abs(u_bounded) == 2.0 and abs(u_free) > 100.0
    # the recursion continues from the bounded value: one step back inside is immediate
    assert abs(bounded.update(0.0, 0.0)) < 2.0 + 1e-12
    with pytest.raises(ModelError, match="command limit"):
        ControlLaw(c, limit=0.0)


@pytest.mark.parametrize("centre", [127.5, 600.0])
def test_thresholded_law_starts_bumplessly_and_agrees_with_the_linear_law(centre):
    # RST at 500 frames/s with integrator (Fig. 12): Q_T(1) != Q_R(1), so a primed split law
    # that ignored the branch's rest value commanded -87 units at r = y = 127.5 px
    c = rst(builtin("paper", 500.0).with_loop_gain(1.0).plant(), integrator=True)
    split, linear = ControlLaw(c, threshold=0.5), ControlLaw(c)
    split.prime(centre, centre)
    linear.prime(centre, centre)
    assert split.update(centre, centre) == pytest.approx(0.0, abs=1e-9)
    # and a step large enough to keep |e| over the threshold: the two laws are the same law
    ua = [split.update(centre + 20.0, centre - k * 0.01) for k in range(20)]
    ub = [linear.update(centre + 20.0, centre - k * 0.01) for k in range(20)]
    assert np.allclose(ua, ub, rtol=1e-9, atol=1e-9 * centre)


def test_saturated_thresholded_law_keeps_the_sign_of_the_linear_law():
    # primed at 600 px the integrator holds about +78 against the rest branch; clamping it to
    # the command limit (2) once reversed the drive: +2 became -2 for ever
    c = rst(builtin("paper", 500.0).with_loop_gain(1.0).plant(), integrator=True)
    split, linear = ControlLaw(c, threshold=0.5, limit=2.0), ControlLaw(c, limit=2.0)
    split.prime(600.0, 600.0)
    linear.prime(600.0, 600.0)
    us = [split.update(700.0, 600.0) for _ in range(10)]
    ul = [linear.update(700.0, 600.0) for _ in range(10)]
    assert np.allclose(us, ul, atol=1e-9)  # 0.93, 1.8, then +2 at the limit
    assert us[2:] == [2.0] * 8
