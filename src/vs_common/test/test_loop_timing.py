"""The loop's timing contract: the actuation delay's default and the frame-rate check."""

from __future__ import annotations

import math

import pytest

from vs_common.loop_timing import LATENCY_BUDGET, FrameRateCheck, default_actuation_delay


@pytest.mark.parametrize(
    ("fs", "delay"), [(50.0, 0.02), (100.0, 0.01), (200.0, 0.006), (500.0, 0.006), (1e3, 0.006)]
)
def test_the_default_actuation_delay_is_a_frame_but_never_under_the_latency_budget(fs, delay):
    assert LATENCY_BUDGET == 0.006
    assert default_actuation_delay(fs) == pytest.approx(delay)


def feed(check: FrameRateCheck, stamps) -> list[str | None]:
    return [check.add(float(t)) for t in stamps]


def test_stamps_at_the_configured_rate_pass_with_dropped_and_resent_frames():
    """100 frames/s with every fifth frame dropped and one frame resent: no mismatch."""
    stamps = [k * 0.01 for k in range(200) if k % 5 != 3]
    stamps.insert(40, stamps[39])  # a resent frame (the same stamp)
    check = FrameRateCheck(100.0)
    assert not any(feed(check, stamps))
    assert check.measured == pytest.approx(100.0)


def test_a_loaded_host_dropping_most_frames_is_no_rate_mismatch():
    """1000 frames/s where the tracker keeps one frame in two or three for a while (a host
    that cannot keep up): most gaps are 2 or 3 periods, but a window that holds a gap of one
    period is never a slower camera (the old median-only check latched a refusal here)."""
    frames = [0, 1, 3, 5, 7, 9, 12, 14, 16, 17, 19, 21, 24, 26, 28, 30, 31, 33, 35, 37]
    check = FrameRateCheck(1000.0)
    assert not any(feed(check, [k / 1000.0 for k in frames]))
    assert check.measured == pytest.approx(500.0)  # what it saw, for the status line
    steady = FrameRateCheck(1000.0)  # every other frame, for good: as a 500 frames/s camera
    assert feed(steady, [k / 500.0 for k in range(9)])[-1] is not None


@pytest.mark.parametrize("camera", [500.0, 200.0, 50.0, 30.0])
def test_a_camera_at_another_rate_is_refused_within_a_window_with_one_line(camera):
    """The integrator's case (a sim at 500 frames/s, controller and actuator at 100) and
    slower cameras: a reason once `window` gaps were seen, naming both rates."""
    check = FrameRateCheck(100.0)
    out = feed(check, [k / camera for k in range(check.window + 1)])
    assert not any(out[:-1])
    assert out[-1] == (
        f"stamps arrive at {camera:.4g} frames/s but frame_rate is 100: give every node the"
        " camera's frame rate"
    )


def test_a_rate_within_the_tolerance_passes_and_beyond_it_is_refused():
    inside, outside = FrameRateCheck(100.0), FrameRateCheck(100.0)
    assert not any(feed(inside, [k / 118.0 for k in range(30)]))  # 18 % fast
    assert feed(outside, [k / 130.0 for k in range(30)])[-1]  # 30 % fast


def test_bad_stamps_are_not_gaps():
    """NaN and Inf stamps, stamps going back: ignored (no gap, no mismatch)."""
    check = FrameRateCheck(100.0)
    stamps = []
    for k in range(40):
        stamps += [k * 0.01, math.nan, math.inf if k == 3 else -1.0]
    assert not any(feed(check, stamps))
    assert check.measured == pytest.approx(100.0)


def test_pauses_longer_than_the_watchdog_window_are_no_rate():
    """Commands a stack sends now and then (0.3 s apart at a configured 100 frames/s) are the
    watchdog's business: no mismatch; a 30 frames/s camera (3.3 periods a gap) is one."""
    sporadic, slow = FrameRateCheck(100.0), FrameRateCheck(100.0)
    assert not any(feed(sporadic, [k * 0.3 for k in range(30)]))
    assert feed(slow, [k / 30.0 for k in range(30)])[-1]


def test_a_single_far_future_stamp_does_not_blind_the_check():
    """Was: the far-future stamp became `last`, every later stamp was 'earlier' and ignored:
    a camera at 50 frames/s then passed a check configured for 100."""
    check = FrameRateCheck(100.0)
    check.add(1.0)
    check.add(1e9)  # a stray stamp
    reasons = [check.add(1.0 + 0.02 * k) for k in range(1, 30)]  # 50 frames/s
    assert reasons[-1] is not None and "50 frames/s" in reasons[-1]


def test_a_restarted_time_base_restarts_the_sequence():
    check = FrameRateCheck(100.0)
    for k in range(20):
        assert check.add(500.0 + 0.01 * k) is None
    assert all(check.add(0.01 * k) is None for k in range(20))  # sim time from 0 again
    assert check.measured == pytest.approx(100.0)
