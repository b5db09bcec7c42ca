"""The effect catalogue: names of DESIGN.md, parameter checks, static maps."""

import math

import numpy as np
import pytest

from vs_model.effects import EFFECTS, lattice_counts, make_effect, parse_effect
from vs_model.errors import ModelError

DESIGN_NAMES = {
    "exposure",
    "delay",
    "frame_delay",
    "motor_gain",
    "motor_lag",
    "dead_zone",
    "asymmetric_gain",
    "saturation",
    "encoder_quantization",
    "rolling_shutter",
    "projection",
    "compute_delay",
}
# the project's additions to DESIGN.md's names (docs/architecture.md)
STAND_INS = {"motor_dynamics"}


def test_catalogue_has_exactly_the_design_names_and_the_stand_in():
    assert set(EFFECTS) == DESIGN_NAMES | STAND_INS
    assert {n for n, cls in EFFECTS.items() if cls.stand_in} == STAND_INS


def test_the_motor_stand_in_is_a_second_order_mode_in_series_with_the_motor():
    """motor_dynamics composes with the rest of the motor path: beside a 2 ms lag the
    continuous velocity response is K_M / ((1 + tau s)(1 + 2 z s / w + s^2 / w^2)), unit gain
    at DC, -90 deg at the mode from the mode alone."""
    from vs_model.modelfile import builtin

    base = builtin("paper", 100.0).with_effect(make_effect("motor_lag", tau=0.002))
    m = base.with_effect(make_effect("motor_dynamics", f_hz=30.0, damping=0.2))
    mo, ref = m.motion(), base.motion()
    assert mo.order == ref.order + 2

    def velocity_response(motion, f):  # noqa: ANN001, ANN202
        s = 2j * math.pi * f
        x = np.linalg.solve(s * np.eye(motion.order) - motion.a, motion.b[:, 0])
        return s * (motion.c @ x)

    w = 2 * math.pi * 30.0
    for f in (0.01, 10.0, 30.0):
        s = 2j * math.pi * f
        mode = w * w / (s * s + 2 * 0.2 * w * s + w * w)
        assert velocity_response(mo, f) == pytest.approx(velocity_response(ref, f) * mode)
    assert abs(velocity_response(mo, 0.01) / velocity_response(ref, 0.01)) == pytest.approx(
        1.0, abs=1e-6
    )


@pytest.mark.parametrize(
    "name, params, message",
    [
        ("shutter_jitter", {}, "unknown effect 'shutter_jitter'"),
        ("delay", {"seconds": -0.001}, "delay.seconds must be > 0 s"),
        ("delay", {"seconds": 0}, "delay.seconds must be > 0 s"),
        ("motor_lag", {"tau": 0.0}, "motor_lag.tau must be > 0 s"),
        ("exposure", {"fraction": 1.5}, "exposure.fraction must be <= 1"),
        ("exposure", {"fraction": "wide"}, "must be a number"),
        ("frame_delay", {"frames": 1.5}, "whole number"),
        ("delay", {"secs": 0.001}, "has no parameter 'secs'"),
        ("saturation", {"limit": math.inf}, "must be finite"),
        ("rolling_shutter", {"row": 300}, "row must be < rows"),
    ],
)
def test_bad_parameters_name_the_problem(name, params, message):
    with pytest.raises(ModelError, match=message):
        make_effect(name, **params)


def test_parse_effect_syntax():
    assert parse_effect("delay:seconds=0.0013")["seconds"] == 0.0013
    assert parse_effect("delay:0.002")["seconds"] == 0.002
    assert parse_effect("exposure")["fraction"] == 1.0
    with pytest.raises(ModelError, match="unknown effect"):
        parse_effect("nope:x=1")


def test_static_maps():
    u = np.array([-1.0, -0.02, 0.0, 0.03, 0.5])
    assert np.allclose(make_effect("dead_zone", width=0.05).map_command(u), [-0.95, 0, 0, 0, 0.45])
    assert np.allclose(make_effect("asymmetric_gain", ratio=2.0).map_command(u)[0], -2.0)
    assert np.allclose(make_effect("saturation", limit=0.25).map_command(u)[[0, 4]], [-0.25, 0.25])
    q = 2 * math.pi / 2000
    enc = make_effect("encoder_quantization", counts=2000).map_encoder(np.array([0.4 * q, 0.6 * q]))
    assert np.allclose(enc, [0.0, q])
    assert make_effect("projection", radius=80).map_image(
        np.array([math.pi / 2]), 1.0
    ) == pytest.approx(80)


def test_the_encoder_lattice_is_read_off_the_readings():
    q = 2 * math.pi / 2000
    x = 0.1 * np.sin(np.linspace(0, 20, 3000))
    assert lattice_counts(np.floor(x / q + 0.5) * q) == 2000.0
    assert lattice_counts(x) is None  # a continuous signal has no lattice
    e = make_effect("encoder_quantization", counts=500)
    assert e.read_off(np.floor(x / q + 0.5) * q) == {"counts": 2000.0}
    assert e.read_off(x) is None  # no lattice: no quantisation to add
    assert make_effect("delay").read_off(x) == {}  # nothing to read: fitted


def test_a_delay_knows_how_to_tell_itself_from_an_exposure_and_a_lag():
    delay = make_effect("delay")
    assert "Nyquist" in delay.separate_from(make_effect("exposure"))
    assert "a step response" in delay.separate_from(make_effect("motor_lag"))
    assert delay.separate_from(make_effect("frame_delay")) == ""
    assert make_effect("exposure").separate_from(delay) == ""  # the delay says it
