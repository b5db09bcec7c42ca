"""The numbers of the claims table's second reading (issue 26), derived again here from vs_control
and vs_model directly (not through the reproduction): the linear loops, in milliseconds."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vs_control.design import settling_samples
from vs_control.loop_simulation import ControlLaw, closed_loop_response, simulate
from vs_control.paper import printed_eq3
from vs_control.servo import ServoSettings, build_controller
from vs_model.effects import ComputeDelay
from vs_model.modelfile import builtin
from vs_model.transfer import DiscreteTransfer, pmul

EQ3 = ServoSettings("deadbeat", "paper", 100.0, reference="ramp")


def plant(fs: float, delay: float = 0.0) -> DiscreteTransfer:
    """The paper's plant with the camera, K_M = 1, K_I = 100 (the ServoSettings defaults)."""
    model = replace(builtin("paper", fs), motor_velocity_gain=1.0, interaction_gain=100.0)
    return (model.with_effect(ComputeDelay(seconds=delay)) if delay else model).plant()


def settling(y: np.ndarray) -> int:
    """Samples until y stays within 2 % of 1."""
    return int(np.flatnonzero(np.abs(y - 1.0) > 0.02)[-1]) + 1


def test_eq3_follows_a_ramp_with_two_samples_of_error():
    run = simulate(plant(100.0), ControlLaw(build_controller(EQ3)), np.arange(10.0))
    assert run.error == pytest.approx([0, 1, 0.75, 0, 0, 0, 0, 0, 0, 0], abs=1e-9)
    printed = simulate(plant(100.0), ControlLaw(printed_eq3(1.0, 0.01)), np.arange(60.0))
    assert printed.error[-1] == pytest.approx(0.5, abs=1e-6)  # no integrator: a constant lag


def test_the_plant_has_nothing_stable_to_cancel_and_printed_eq3_cancels_minus_one():
    p = plant(100.0)
    assert np.roots(p.den) == pytest.approx([1.0])  # the motor's integrator
    assert np.roots(np.trim_zeros(p.num, "f")) == pytest.approx([-1.0])  # the camera's zero
    assert sorted(np.roots(printed_eq3(1.0, 0.01).s).real) == pytest.approx([-1.0, 0.75])


def test_eq3_overshoots_75_percent_in_the_image_150_for_the_arm():
    c = build_controller(EQ3)
    image = closed_loop_response(c, plant(100.0), 6)
    assert image == pytest.approx([0, 1.25, 1.75, 1, 1, 1])
    arm = DiscreteTransfer(pmul([0.0, 1.0], c.t), c.characteristic(plant(100.0)), 0.01).step(4)
    assert arm == pytest.approx([0, 2.5, 1, 1])  # K_M T K_I = 1 px per unit and frame


def test_deadbeat_takes_three_samples_and_five_times_the_command_at_500_hz():
    for fs, peak in ((100.0, 25.0), (500.0, 125.0)):
        s = replace(EQ3, frame_rate=fs)
        model = replace(builtin("paper", fs), motor_velocity_gain=1.0, interaction_gain=100.0)
        assert settling_samples(build_controller(s), model) == 3
        step = np.r_[np.zeros(5), np.full(20, 10.0)]
        run = simulate(plant(fs), ControlLaw(build_controller(s)), step)
        assert np.max(np.abs(run.command)) == pytest.approx(peak)


def test_natural_period_read_as_2_pi_over_omega_n():
    n = 10.0 / (2 * math.pi)  # 2 pi / omega_n = 10 T: omega_n T = 0.628
    rst = ServoSettings("rst", "paper", 500.0, natural_period=n, integrator=True)
    assert settling(closed_loop_response(build_controller(rst), plant(500.0), 100)) == 10
    no_camera = build_controller(replace(rst, model="paper-no-camera"))
    assert np.max(np.abs(no_camera.poles(plant(500.0)))) == pytest.approx(0.7652, abs=1e-4)


def test_fig13_step_deadbeat_with_the_stated_millisecond():
    c = build_controller(ServoSettings("deadbeat", "paper", 500.0, reference="step"))
    y = closed_loop_response(c, plant(500.0, 1e-3), 100)
    assert settling(y) == 11 and (y.max() - 1) * 100 == pytest.approx(31.4, abs=0.05)
    assert settling(closed_loop_response(c, plant(500.0, 0.32e-3), 100)) == 4  # < 10 ms
    assert settling(closed_loop_response(c, plant(500.0, 0.34e-3), 100)) == 5  # 10 ms
    designed = ServoSettings("deadbeat", "paper", 500.0, reference="step", actuation_delay=1e-3)
    y = closed_loop_response(build_controller(designed), plant(500.0, 1e-3), 100)
    assert settling(y) == 2 and y.max() == pytest.approx(1.0)


def test_the_camera_attenuates_by_frequency_not_by_speed():
    cam = builtin("paper", 100.0).camera()
    g5, g20 = cam.bode([5.0, 20.0])[0]
    assert g5 == pytest.approx(20 * math.log10(math.cos(math.pi * 0.05)))
    assert g20 == pytest.approx(-1.84, abs=0.005)  # any amplitude: S(z) is linear
