"""A simulated run's bookkeeping without ROS: dropped frames, late drives, the loop closing,
where the run ends, and what it reports."""

from __future__ import annotations

import pytest

from vs_sim.run import SimRun

T = 0.01


def test_a_frame_whose_instant_passed_is_dropped_with_every_instant_already_past():
    run = SimRun(T, 0.0, lockstep=False, frame_deadline=1.0)
    assert run.skip_to(5, elapsed=5 * T + 0.009) == 5  # within a period: made
    assert run.skip_to(5, elapsed=5 * T + 0.0351) == 9  # 3.5 periods late: 5 to 8 dropped
    assert run.dropped == 4
    assert run.status()[:2] == ("warn", "frames dropped or drives late")


def test_a_drive_applies_at_its_stamp_or_on_arrival_when_late_and_the_first_closes_the_loop():
    run = SimRun(T, 1.0, lockstep=False)
    run.begin(start=1000.0, expect_drives=True)
    assert run.duration_origin() is None  # the loop has not closed yet
    at = run.realtime_drive(stamp=1000.012, now=1000.011, k=1)
    assert at == pytest.approx(0.012) and run.closed_k == 1 and run.duration_origin() == 1
    at = run.realtime_drive(stamp=1000.022, now=1000.025, k=2)  # 3 ms late
    assert at == pytest.approx(0.025)
    assert run.late_drives == 1 and run.late_drive_max == pytest.approx(0.003)
    v = run.values()
    assert v["drives"] == 2 and v["drive_instants"] == 2 and v["drive_instants_missing"] == 0
    assert v["frames_before_loop_closed"] == 1 and v["drives_late_max_ms"] == "3.000"


def test_without_a_drive_in_start_timeout_the_duration_counts_from_frame_0():
    run = SimRun(T, 1.0, lockstep=False, start_timeout=0.5)
    run.begin(start=0.0, expect_drives=True)
    assert not run.gave_up_waiting(50)
    assert run.gave_up_waiting(51) and not run.gave_up_waiting(52)  # once
    assert run.duration_origin() == 0


def test_the_run_ends_after_its_duration_or_with_the_announced_last_frame():
    run = SimRun(T, 1.0, lockstep=True)
    assert not run.duration_reached(99) and run.duration_reached(100)
    assert run.end_line(100).startswith("run complete at frame 100 (duration): 0 frames")
    run.last_frame_stamp = 0.5
    assert run.last_frame() == 50 and run.duration_reached(50)
    assert "(the announced last frame)" in run.end_line(50)
    live = SimRun(T, 1.0, lockstep=False)
    live.last_frame_stamp = 1000.3
    assert live.last_frame() is None  # the frame clock has not started
    live.begin(start=1000.0, expect_drives=False)
    assert live.last_frame() == 30 and not live.clock_done(30) and live.clock_done(31)


def test_each_board_watchdog_stop_is_reported_once_in_the_clocks_time():
    run = SimRun(T, 0.0, lockstep=False, board_periods=10)
    run.begin(start=100.0, expect_drives=False)
    assert run.board_stop(0, None) is None
    line = run.board_stop(1, (0.5, 0.6))
    assert line == (
        "motor board watchdog: no drive command for 10 frame periods: drive 0 from"
        " 100.600000 s (last command at 100.500000 s)"
    )
    assert run.board_stop(1, (0.5, 0.6)) is None and run.values()["board_watchdog_stops"] == 1


def test_an_undisturbed_run_is_on_schedule():
    level, message, values = SimRun(T, 0.0, lockstep=True).status()
    assert (level, message) == ("ok", "on schedule") and values["frames_open_loop"] == 0


def test_the_stamps_follow_the_wall_clock_and_a_far_ahead_drive_is_refused():
    run = SimRun(T, 0.0, lockstep=False)
    run.begin(start=1000.0, expect_drives=True)
    assert run.follow_wall(1000.504, 0.5) == 0.0  # within half a frame: no shift
    assert run.follow_wall(1000.51, 0.5) == pytest.approx(0.01)  # NTP's slew, summed up
    assert run.clock_steps == 0
    assert run.follow_wall(-2600.0 + 0.6, 0.6) == pytest.approx(-3600.0 - 0.01)  # a step
    assert run.clock_steps == 1 and run.values()["clock_steps"] == 1
    now = run.start + 0.7
    assert run.realtime_drive(stamp=now + 5.0, now=now, k=70) is None  # held for 5 s: no
    assert run.drives_refused == 1 and run.drives == 0
    assert run.realtime_drive(stamp=now + 0.01, now=now, k=70) == pytest.approx(0.71)


def test_a_schedule_the_host_cannot_keep_is_a_warning_with_its_cause():
    run = SimRun(T, 0.0, lockstep=False)
    run.begin(start=0.0, expect_drives=True)
    run.frames, run.drives = 100, 100  # a second at 100 frames/s, on schedule
    assert run.status()[:2] == ("ok", "on schedule")
    run.frames, run.dropped = 190, 10  # the next 100 instants: 10 dropped
    level, message, values = run.status()
    assert (level, message) == ("warn", "host overloaded: 10.0% of 100 frame instants dropped")
    assert values["host_overloaded"] == "true" and values["overloaded_windows"] == 1
    run.frames += 50  # too few instants to judge again: the verdict holds
    assert run.status()[1].startswith("host overloaded")
    run.frames += 50  # 100 more, none dropped: the host keeps up again
    assert run.status()[:2] == ("warn", "frames dropped or drives late")  # the run's record
    run.frames, run.drives, run.late_drives = 400, 200, 3  # 3 % of the drives late
    assert run.status()[1] == "host overloaded: 3.0% of 100 drives late"
    assert SimRun(T, 0.0, lockstep=True).overload() is None
