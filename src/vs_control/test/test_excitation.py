"""The excitation while servoing: its band from the loop, its period, its seed, its plan."""

from __future__ import annotations

import numpy as np
import pytest

from vs_control.excitation import (
    BANDWIDTH_LEVEL,
    DEFAULT_AMPLITUDE_PX,
    sensitivity,
    sensitivity_bandwidth,
    servo_excitation,
)
from vs_control.servo import ServoSettings, build_controller
from vs_model.errors import ModelError

DEADBEAT_200 = build_controller(ServoSettings(frame_rate=200.0, reference="step"))


def test_the_band_ends_where_the_loop_stops_rejecting():
    fb = sensitivity_bandwidth(DEADBEAT_200, 200.0)
    assert fb == pytest.approx(15.6, abs=0.2)
    assert sensitivity(DEADBEAT_200, np.array([fb]))[0] >= BANDWIDTH_LEVEL
    assert np.all(sensitivity(DEADBEAT_200, np.linspace(0.1, fb - 0.1, 50)) < BANDWIDTH_LEVEL)
    e = servo_excitation(DEADBEAT_200, 200.0)
    assert e.period == 200 and max(e.plan.f_hz) <= fb
    assert e.plan.lines == (1, 3, 7, 9, 11, 15) and e.plan.detection == (5, 13)


def test_one_period_repeats_from_frame_zero_at_its_peak_amplitude():
    e = servo_excitation(DEADBEAT_200, 200.0)
    x = e.series(1000)
    assert np.array_equal(x[:200], x[600:800])
    assert [e.offset(k) for k in (0, 201, 999)] == [x[0], x[1], x[199]]
    assert np.max(np.abs(x)) == pytest.approx(DEFAULT_AMPLITUDE_PX)
    assert e.rms() == pytest.approx(1.32, abs=0.01)


def test_a_seed_repeats_the_phases_and_another_changes_them():
    a, b = (servo_excitation(DEADBEAT_200, 200.0, seed=3) for _ in range(2))
    c = servo_excitation(DEADBEAT_200, 200.0, seed=4)
    assert np.array_equal(a.series(200), b.series(200))
    assert not np.allclose(a.series(200), c.series(200))


def test_the_metadata_says_the_lines_and_that_it_repeats():
    meta = servo_excitation(DEADBEAT_200, 200.0, amplitude_px=0.5).metadata()
    assert meta["signal"] == "servo_multisine" and meta["periods"] is None
    assert meta["period_frames"] == 200 and meta["lines"] == [1, 3, 7, 9, 11, 15]
    assert meta["amplitude_px"] == 0.5 and meta["start_frame"] == 0


def test_a_period_too_long_for_the_band_is_refused():
    with pytest.raises(ModelError, match="no band"):
        servo_excitation(DEADBEAT_200, 200.0, period_s=0.1)


def test_a_slow_loop_gets_a_longer_period():
    """The RST at 200 frames/s with 6 ms (natural period 10 frames) reaches |S| = -3 dB at
    2.55 Hz: 1 s lines would leave one line below it, 2 s lines put 3 (0.5, 1.5, 2.5 Hz);
    the deadbeat's 13 Hz band keeps the 1 s default."""
    from vs_control.excitation import excitation_period, sensitivity_bandwidth, servo_excitation
    from vs_control.servo import ServoSettings, build_controller

    rst = build_controller(
        ServoSettings(kind="rst", integrator=True, frame_rate=200.0, actuation_delay=0.006)
    )
    assert sensitivity_bandwidth(rst, 200.0) == pytest.approx(2.55, abs=0.01)
    assert excitation_period(rst, 200.0) == 2.0
    assert servo_excitation(rst, 200.0, period_s=None).plan.f_hz.tolist() == [0.5, 1.5, 2.5]
    db = build_controller(ServoSettings(kind="deadbeat", frame_rate=200.0, reference="step"))
    assert excitation_period(db, 200.0) == 1.0
