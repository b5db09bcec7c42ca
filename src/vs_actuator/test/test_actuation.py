"""The actuator without ROS: commands held to their instants or sent ahead to a timed board,
late commands applied on arrival and counted, the stop latched until a deliberate reset, the
watchdog, the driver's lifecycle, and what the node publishes."""

from __future__ import annotations

import math
import time

import pytest

from vs_actuator.actuation import Actuation
from vs_actuator.drivers import Driver, DriverError, NullDriver, SimDriver
from vs_actuator.safety import Decision, Limits

LIM = Limits(command_limit=10.0, frame_period=0.01, watchdog_periods=3, max_command_age=0.05)


class Clock:
    def __init__(self, t: float = 100.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


class Out:
    """The node's side: what it would publish and log."""

    def __init__(self) -> None:
        self.applied: list[tuple[str, float, float]] = []  # reason, drive, stamp
        self.logs: list[tuple[str, str]] = []
        self.keys: list[str | None] = []  # each report's rate-limit key
        self.states = 0
        self.statuses = 0

    def report(self, level: str, text: str, period: float = 1.0, key: str | None = None) -> None:
        self.logs.append((level, text))
        self.keys.append(key)

    def publish_applied(self, decision: Decision, stamp: float) -> None:
        self.applied.append((decision.reason, decision.output, stamp))

    def publish_state(self) -> None:
        self.states += 1

    def publish_status(self) -> None:
        self.statuses += 1

    def text(self) -> str:
        return "\n".join(t for _, t in self.logs)


class Failing(Driver):
    def apply(self, drive: float, at: float) -> None:
        raise DriverError("serial write failed: gone")


def actuation(delay: float = 0.004, limits: Limits = LIM) -> tuple[Actuation, Clock, Out]:
    clock, out = Clock(), Out()
    act = Actuation(limits, delay, 1.0 / limits.frame_period, clock, out, steady=clock)
    assert act.configure("null", NullDriver, []) is None and act.activate() is None
    return act, clock, out


def test_a_command_is_held_until_its_instant_then_applied():
    act, clock, out = actuation(delay=0.004)
    act.command(2.0, stamp=clock.t - 0.001)  # 3 ms before its instant
    assert out.applied == [] and act.schedule.next_due() == pytest.approx(clock.t + 0.003)
    clock.t += 0.0029
    act.apply_due()
    assert out.applied == []
    clock.t += 0.0002
    act.apply_due()
    assert out.applied == [("ok", 2.0, pytest.approx(100.0 - 0.001))]
    assert act.apply_lag_max == pytest.approx(0.0001, abs=1e-9)
    assert (act.schedule.on_time, act.schedule.late) == (1, 0)


def test_a_timed_board_receives_the_command_ahead_with_its_instant():
    act, clock, out = actuation(delay=0.004)
    sent: list[tuple[float, float]] = []
    act.configure("sim", lambda: SimDriver(lambda u, at: sent.append((u, at)), clock), [])
    act.command(1.5, stamp=clock.t)
    assert sent == [(1.5, pytest.approx(clock.t + 0.004))] and len(out.applied) == 1


def test_a_late_command_is_applied_on_arrival_counted_and_reported():
    act, clock, out = actuation(delay=0.004)
    act.command(1.0, stamp=clock.t - 0.006)  # 2 ms after its instant
    assert out.applied == [("ok", 1.0, pytest.approx(clock.t - 0.006))]
    assert act.schedule.late == 1 and act.schedule.late_max == pytest.approx(0.002)
    assert "arrived 2.0 ms after its instant (actuation_delay 4.0 ms)" in out.text()


def test_a_refused_command_drives_zero_and_is_reported():
    act, clock, out = actuation()
    act.command(math.nan, stamp=clock.t - 0.01)
    assert out.applied == [("invalid", 0.0, pytest.approx(clock.t - 0.01))]
    assert "invalid, drive 0" in out.text()


def test_a_stop_drops_the_held_commands_latches_and_only_a_reset_clears_it():
    act, clock, out = actuation(delay=0.004)
    act.command(2.0, stamp=clock.t)
    act.stop_topic(True)
    assert act.schedule.next_due() == math.inf and out.applied[-1][:2] == ("estop", 0.0)
    assert "EMERGENCY STOP (topic): drive 0 until reset" in out.text()
    assert act.state().state == "stopped" and out.statuses == 1
    done, why = act.reset("/pendant")
    assert not done and "still asserted" in why
    assert "reset refused (a client of it: /pendant)" in out.text()
    act.stop_topic(False)  # the request withdrawn: the latch stays
    assert act.state().state == "stopped" and "stays latched until a reset" in out.text()
    clock.t += 0.01
    act.command(2.0, stamp=clock.t)
    clock.t += 0.005
    act.apply_due()
    assert out.applied[-1][:2] == ("estop", 0.0)  # nothing restarts by itself
    before = clock.t
    clock.t += 0.001
    done, answer = act.reset("/pendant")
    assert done and "next fresh command" in answer
    assert (
        "RESET by a client of the reset service (/pendant): cleared the stop from the topic"
        in out.text()
    )
    assert act.state().state == "active"
    act.command(2.0, stamp=before)  # decided before the reset
    clock.t += 0.004
    act.apply_due()
    assert out.applied[-1][:2] == ("before_reset", 0.0)


def test_commands_at_another_rate_than_the_frame_rate_latch_a_stop():
    act, clock, out = actuation(delay=0.0)
    for k in range(12):
        clock.t = 100.0 + k * 0.02  # 50 stamps/s at a frame rate of 100
        act.command(1.0, stamp=clock.t)
    st = act.safety.state()
    assert st.latched and st.source == "frame_rate" and "50 frames/s" in st.why
    assert "EMERGENCY STOP (frame_rate: stamps arrive at 50" in out.text()


def test_a_driver_fault_latches_a_stop():
    act, clock, out = actuation(delay=0.0)
    act.driver = Failing()
    act.command(1.0, stamp=clock.t)
    act.apply_due()
    assert out.applied[-1][:2] == ("driver_error", 0.0)
    assert act.safety.state().source == "driver" and out.states == 1
    assert ("error", "driver: serial write failed: gone: emergency stop latched") in out.logs


def test_the_watchdog_zeroes_the_drive_after_its_window():
    act, clock, out = actuation(delay=0.0)
    act.command(1.0, stamp=clock.t)
    act.apply_due()
    clock.t += 0.029
    act.tick()
    assert out.applied[-1][0] == "ok"
    clock.t += 0.002
    act.tick()
    assert out.applied[-1][:2] == ("watchdog", 0.0)
    assert "watchdog: no command for 3 frame periods: drive 0" in out.text()
    assert act.status()[:2] == ("warn", "watchdog: no commands")


def test_the_timing_thread_applies_held_commands_at_their_instants():
    out = Out()
    act = Actuation(LIM, 0.02, 100.0, time.monotonic, out)
    act.configure("null", NullDriver, [])
    act.activate()
    act.start()
    try:
        sent = time.monotonic()
        act.command(1.0, stamp=sent)
        deadline = sent + 1.0
        while not out.applied and time.monotonic() < deadline:
            time.sleep(0.001)
        assert out.applied and time.monotonic() - sent >= 0.02
        assert act.apply_lag_max < 0.5
    finally:
        act.stop_timing()
    assert not act.timing.is_alive()


def test_the_serial_driver_needs_its_soft_limits_and_a_failed_driver_is_reported():
    act, _, out = actuation()
    why = act.configure("serial", NullDriver, ["position_min"])
    assert why is not None and "set position_min" in why

    def broken() -> Driver:
        raise DriverError("cannot open serial port /dev/none: No such file")

    assert act.configure("serial", broken, []) == "cannot open serial port /dev/none: No such file"
    act.driver = Failing()
    assert act.activate() == "driver: serial write failed: gone: not activated"


def test_deactivation_and_cleanup():
    act, clock, out = actuation(delay=0.004)
    act.command(1.0, stamp=clock.t)
    act.deactivate()
    assert act.schedule.next_due() == math.inf and out.applied[-1][:2] == ("inactive", 0.0)
    assert act.state().message == "inactive: configured, not active"
    act.close_driver()
    assert not act.configured and act.state().why == "unconfigured"


def test_the_status_carries_the_counts_and_the_timing():
    act, clock, out = actuation(delay=0.004)
    act.command(1.0, stamp=clock.t - 0.006)
    level, message, values = act.status()
    assert (level, message) == ("ok", "ok")
    assert values["ok"] == 1 and values["commands_late"] == 1
    assert values["actuation_delay_s"] == "0.004000" and values["latency_run_count"] == "1"
    assert act.closing_line().startswith("actuator stopped; decisions: {'ok': 1}; commands 0 on")


def test_the_watchdog_keeps_its_window_when_the_wall_clock_steps():
    """The stamps' clock (the node's, wall time on the live clock) steps back an hour after a
    command: the watchdog, on the steady clock, still trips after its window (on the wall
    clock it would have waited an hour); a step forward trips it no earlier."""
    for step in (-3600.0, 3600.0):
        wall, steady, out = Clock(1000.0), Clock(5.0), Out()
        act = Actuation(LIM, 0.0, 100.0, wall, out, steady=steady)
        assert act.configure("null", NullDriver, []) is None and act.activate() is None
        act.command(1.0, stamp=wall.t)
        act.apply_due()
        wall.t += step
        steady.t += 0.029
        act.tick()
        assert out.applied[-1][:2] == ("ok", 1.0), step
        steady.t += 0.002
        act.tick()
        assert out.applied[-1][:2] == ("watchdog", 0.0), step


def test_refusals_of_bad_input_are_counted_and_reported_once_per_reason():
    act, clock, out = actuation(delay=0.0)
    for _ in range(50):  # a flood of each kind of bad command
        act.command(math.nan, stamp=clock.t)
        act.command(1.0, stamp=clock.t + 1e6)  # far future: refused at once
        act.encoder(math.inf)
    act.command(1.0, stamp=clock.t)
    act.command(1.0, stamp=clock.t - 0.01)  # before the last one decided: ignored
    act.apply_due()
    counts = act.status()[2]
    assert counts["invalid"] == 50 and counts["future"] == 50
    assert counts["encoder_refused"] == 50 and counts["out_of_order"] == 1
    assert all(u == 0.0 for reason, u, _ in out.applied if reason != "ok")
    # one rate-limit key per reason: the node logs each at most once a second
    assert set(out.keys) == {
        "refused:invalid",
        "refused:future",
        "refused:encoder",
        "refused:out_of_order",
    }
