"""The actuator's decisions: each bad command gets a defined drive and a reason."""

import math

import pytest

from vs_actuator.safety import ActuatorSafety, Limits

LIM = Limits(
    command_limit=10.0,
    rate_limit=1000.0,
    position_min=-1.0,
    position_max=1.0,
    frame_period=0.01,
    watchdog_periods=3,
    max_command_age=0.05,
)


@pytest.mark.parametrize(
    "u, stamp, reason, drive",
    [
        (5.0, 1.0, "ok", 5.0),
        (50.0, 1.0, "clipped", 10.0),  # out of range: clipped to the limit
        (math.nan, 1.0, "invalid", 0.0),  # NaN: zero
        (math.inf, 1.0, "invalid", 0.0),  # infinite: zero
        (5.0, 0.5, "stale", 0.0),  # stamped 0.5 s before now: refused, zero
    ],
)
def test_each_command_gets_a_defined_drive(u, stamp, reason, drive):
    s = ActuatorSafety(Limits(command_limit=10.0, max_command_age=0.05))
    d = s.command(u, stamp, now=1.0)
    assert (d.reason, d.output) == (reason, drive)


def test_rate_limit_and_position_limits():
    s = ActuatorSafety(LIM)
    s.command(0.0, 1.0, 1.0)
    d = s.command(8.0, 1.005, 1.005)
    assert d.reason == "rate" and d.output == pytest.approx(5.0)  # 1000/s * 0.005 s = 5
    s.command(0.0, 1.02, 1.02)
    assert s.command(8.0, 1.021, 1.021).output == pytest.approx(1.0)
    s.encoder(1.2)
    assert s.command(1.0, 1.03, 1.03).reason == "position_limit"
    assert s.command(-1.0, 1.04, 1.04).output < 0  # driving back inside is allowed


def test_watchdog_trips_once_after_the_configured_periods():
    s = ActuatorSafety(LIM)
    s.command(5.0, 1.0, 1.0)
    assert s.tick(1.02) is None
    d = s.tick(1.031)
    assert d is not None and (d.reason, d.output) == ("watchdog", 0.0)
    assert s.tick(1.05) is None  # reported once
    assert s.command(1.0, 1.06, 1.06).reason == "ok"  # a new command re-arms


def test_emergency_stop_latches_until_reset():
    s = ActuatorSafety(LIM)
    s.emergency_stop()
    assert s.command(1.0, 1.0, 1.0).reason == "estop"
    s.reset()
    assert s.command(1.0, 1.0, 1.0).reason == "ok"


def test_bad_limits():
    with pytest.raises(ValueError, match="position_min"):
        Limits(position_min=1.0, position_max=0.0)
