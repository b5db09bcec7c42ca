"""The actuator's decisions: each bad command gets a defined drive and a reason."""

import math
from dataclasses import replace

import pytest

from vs_actuator.safety import DEFAULT_LIMITS, ActuatorSafety, Decision, Limits

LIM = Limits(
    command_limit=10.0,
    rate_limit=1000.0,
    frame_period=0.01,
    watchdog_periods=3,
    max_command_age=0.05,
)
BOUNDED = replace(LIM, position_min=-1.0, position_max=1.0)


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
    s = ActuatorSafety(BOUNDED)
    s.encoder(0.0, 1.0)
    s.command(0.0, 1.0, 1.0)
    d = s.command(8.0, 1.005, 1.005)
    assert d.reason == "rate" and d.output == pytest.approx(5.0)  # 1000/s * 0.005 s = 5
    s.command(0.0, 1.02, 1.02)
    assert s.command(8.0, 1.021, 1.021).output == pytest.approx(1.0)
    s.encoder(1.2, 1.025)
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
    assert s.reset(now=1.0) is None
    assert s.command(1.0, 1.01, 1.01).reason == "ok"


@pytest.mark.parametrize("source", ["topic", "service", "driver"])
def test_a_stop_latches_whatever_its_source_and_a_false_clears_nothing(source):
    s = ActuatorSafety(LIM)
    if source == "topic":
        s.stop_request(True)
    else:
        s.emergency_stop(source, "why")
    assert s.state().latched and s.state().source == source
    assert s.stop_request(False) is None  # a pendant publishing its released state
    assert s.command(1.0, 2.0, 2.0) == Decision(0.0, "estop")  # still latched
    assert s.state().latched and not s.state().asserted
    assert s.reset(now=2.0) is None and not s.state().latched


def test_reset_is_refused_while_the_stop_is_still_asserted():
    s = ActuatorSafety(LIM)
    s.stop_request(True)
    assert "still asserted" in s.reset(now=1.0)
    assert s.state().latched  # refused: nothing changed
    s.stop_request(False)
    assert s.reset(now=1.0) is None


def test_after_a_reset_only_a_fresh_command_moves_the_motor():
    """A command decided before the reset (stamped at or before it) drives zero; the first
    stamped after it drives; the watchdog waits for that first one."""
    s = ActuatorSafety(LIM)
    s.command(5.0, 0.99, 1.0)
    s.emergency_stop("service")
    s.reset(now=1.0)
    assert s.command(5.0, 0.995, 1.001) == Decision(0.0, "before_reset")
    assert s.command(5.0, 1.0, 1.002) == Decision(0.0, "before_reset")
    assert s.tick(1.5) is None  # no fresh command yet: nothing for the watchdog to stop
    assert s.command(5.0, 1.003, 1.004) == Decision(5.0, "ok")


def test_the_watchdog_stays_quiet_while_stopped():
    """Commands refused by the stop are not valid commands, but the motor is stopped already:
    no watchdog trip is reported on top of the stop."""
    s = ActuatorSafety(LIM)
    s.command(5.0, 1.0, 1.0)
    s.emergency_stop("service")
    assert s.tick(2.0) is None


def test_a_second_stop_keeps_the_first_cause():
    s = ActuatorSafety(LIM)
    s.emergency_stop("driver", "port gone")
    s.emergency_stop("service")
    assert (s.state().source, s.state().why) == ("driver", "port gone")


def test_limits_changed_at_runtime_apply_to_the_next_command():
    s = ActuatorSafety(LIM)
    assert s.command(8.0, 1.0, 1.0).output == 8.0
    s.set_limits(Limits(command_limit=2.0))
    assert s.command(8.0, 1.01, 1.01) == Decision(2.0, "clipped")


def test_the_defaults_are_finite_and_leave_the_papers_experiments_alone():
    """Finite defaults (docs/integration.md, "Safe defaults"): no experiment of the paper
    reaches them; unlimited is an explicit .inf."""
    assert math.isfinite(DEFAULT_LIMITS.command_limit)
    assert math.isfinite(DEFAULT_LIMITS.rate_limit)


def test_bad_limits():
    with pytest.raises(ValueError, match="position_min"):
        Limits(position_min=1.0, position_max=0.0)


# Found by the properties (test_safety_properties.py): each drove the motor beyond a limit.


def test_a_non_finite_encoder_reading_is_refused_and_the_last_finite_one_counts():
    """Was: a NaN reading after one beyond position_max let a positive drive through."""
    s = ActuatorSafety(BOUNDED)
    assert s.encoder(1.2, 1.0)
    assert not s.encoder(math.nan, 1.0) and not s.encoder(math.inf, 1.0)
    assert s.command(1.0, 1.0, 1.0) == Decision(0.0, "position_limit")


def test_the_rate_limit_does_not_delay_the_position_limits_zero():
    """Was: 7.0 ('rate'): the motor, beyond position_max, kept being driven outwards while the
    rate limit brought the drive down from 8."""
    s = ActuatorSafety(BOUNDED)
    s.encoder(0.0, 1.0)
    s.command(0.0, 1.0, 1.0)
    assert s.command(8.0, 1.01, 1.01) == Decision(8.0, "ok")
    s.encoder(1.2, 1.01)
    assert s.command(8.0, 1.011, 1.011) == Decision(0.0, "position_limit")


def test_a_drive_above_a_lowered_command_limit_falls_to_it_at_once():
    """Was: 9.0 ('rate') above the new limit of 2: the rate limit brought the drive down."""
    s = ActuatorSafety(LIM)
    s.command(0.0, 1.0, 1.0)
    assert s.command(10.0, 1.01, 1.01) == Decision(10.0, "ok")
    s.set_limits(replace(LIM, command_limit=2.0))
    assert s.command(8.0, 1.011, 1.011) == Decision(2.0, "clipped")


def test_without_a_recent_encoder_reading_position_limits_allow_no_drive():
    """Was: before the first reading (NaN) every drive passed the position limits."""
    s = ActuatorSafety(BOUNDED)
    assert s.command(5.0, 1.0, 1.0) == Decision(0.0, "no_position")
    s.encoder(0.0, 1.0)
    assert s.command(5.0, 1.01, 1.01) == Decision(5.0, "ok")
    # the encoder stopped: beyond the watchdog's window (3 periods) no drive either
    assert s.command(5.0, 1.031, 1.031) == Decision(0.0, "no_position")
    assert ActuatorSafety(LIM).command(5.0, 1.0, 1.0) == Decision(5.0, "ok")  # no limits


def test_the_first_drive_at_start_and_after_a_reset_is_rate_limited():
    """Was: 10.0 ('ok') at once: with no drive before, the rate limit was skipped."""
    s = ActuatorSafety(LIM)
    assert s.command(10.0, 1.0, 1.0) == Decision(1000.0 * 0.01, "ok")  # one period's worth
    slow = ActuatorSafety(replace(LIM, rate_limit=100.0))
    assert slow.command(10.0, 1.0, 1.0) == Decision(1.0, "rate")
    slow.emergency_stop("service")
    slow.reset(now=1.5)
    assert slow.command(10.0, 1.51, 1.51) == Decision(1.0, "rate")  # from zero again


def test_after_a_pause_the_drive_changes_by_one_periods_worth():
    """Was: after a watchdog trip, 0.5 s of "room" let the drive jump from 0 to the limit."""
    s = ActuatorSafety(replace(LIM, rate_limit=100.0))
    for k in range(10):
        s.command(10.0, 1.0 + 0.01 * k, 1.0 + 0.01 * k)
    assert s.output == pytest.approx(10.0)
    assert s.tick(1.2) == Decision(0.0, "watchdog")
    assert s.command(10.0, 1.7, 1.7) == Decision(1.0, "rate")


def test_far_future_stamps_are_refused_at_once():
    """Was: held until its instant (the timed board too), renewing the watchdog meanwhile."""
    s = ActuatorSafety(LIM)
    assert s.command(5.0, 1.0 + 1e6, 1.0) == Decision(0.0, "future")
    assert s.command(5.0, 1.04, 1.0) == Decision(5.0, "ok")  # within max_command_age: a skew
    assert s.tick(1.5) == Decision(0.0, "watchdog")


def test_out_of_order_stamps_are_ignored_and_a_restarted_time_base_is_followed():
    s = ActuatorSafety(LIM)
    assert s.command(5.0, 1.02, 1.02) == Decision(5.0, "ok")
    assert s.command(-5.0, 1.01, 1.021) == Decision(5.0, "out_of_order")  # the drive stays
    assert s.command(5.0, 1.02, 1.022) == Decision(5.0, "ok")  # a repeat is decided again
    # sim time restarted (a new lockstep run): the clock and the stamps went back together
    assert s.command(3.0, 0.01, 0.01) == Decision(3.0, "ok")
