"""The actuation schedule: each command takes effect a fixed delay after its image's instant;
a command arriving after that instant is late (applied on arrival, counted)."""

import math

import pytest

from vs_actuator.timing import ActuationSchedule


def test_instant_is_the_stamp_plus_the_delay_and_lateness_is_counted():
    s = ActuationSchedule(delay=0.002)
    assert s.instant(1.000, now=1.0015) == (pytest.approx(1.002), False)  # 0.5 ms to spare
    at, late = s.instant(1.002, now=1.0047)  # 0.7 ms after its instant
    assert at == pytest.approx(1.004) and late
    assert (s.on_time, s.late) == (1, 1)
    assert s.late_max == pytest.approx(0.0007)


def test_held_commands_come_out_in_time_order_when_due():
    s = ActuationSchedule(delay=0.004)
    s.push(1.006, "b")
    s.push(1.004, "a")
    assert s.next_due() == pytest.approx(1.004)
    assert s.due(1.0039) == []  # nothing before its instant
    assert s.due(1.0061) == [(1.004, "a"), (1.006, "b")]
    assert s.next_due() == math.inf


def test_a_stop_drops_every_held_command():
    s = ActuationSchedule(delay=0.01)
    s.push(2.0, "x")
    s.push(2.01, "y")
    assert s.clear() == 2 and s.due(10.0) == []


@pytest.mark.parametrize("delay", [-0.001, math.nan, math.inf])
def test_a_negative_or_non_finite_delay_is_refused_in_one_line(delay):
    with pytest.raises(ValueError, match="actuation_delay must be >= 0 s"):
        ActuationSchedule(delay=delay)
