"""Lockstep without ROS: frame 0's start, which drive steps the sim, a waiting frame resent
and then advanced without its drive."""

from __future__ import annotations

from vs_sim.lockstep import (
    ADVANCE,
    IGNORE,
    LOCKSTEP_SETTLE,
    OPEN_LOOP,
    RESEND,
    RESEND_AFTER,
    STEP,
    STOP,
    WAIT,
    Lockstep,
)
from vs_sim.run import CONNECT_SETTLE


def test_frame_0_comes_once_the_whole_loop_settled():
    ls = Lockstep(created=0.0, start_timeout=10.0, timeout=0.5)
    assert ls.start(1.0, inputs=False, source=True) == WAIT
    assert ls.start(2.0, inputs=True, source=True) == WAIT
    assert ls.start(2.0 + LOCKSTEP_SETTLE + 0.01, inputs=True, source=True) == STEP


def test_without_a_command_source_it_runs_open_loop():
    ls = Lockstep(created=0.0, start_timeout=10.0, timeout=0.5)
    assert ls.start(1.0, inputs=True, source=False) == WAIT
    assert ls.start(1.0 + CONNECT_SETTLE + 0.01, inputs=True, source=False) == OPEN_LOOP
    late = Lockstep(created=0.0, start_timeout=10.0, timeout=0.5)
    assert late.start(10.1, inputs=False, source=False) == OPEN_LOOP  # the start timeout
    assert late.start(10.2, inputs=False, source=True) == STEP


def test_the_first_drive_at_or_after_the_frame_steps_repeats_are_ignored_stops_applied():
    ls = Lockstep(created=0.0, start_timeout=10.0, timeout=0.5)
    assert ls.drive(0.0, 1.0, t_k=0.01) == IGNORE  # for an earlier frame
    assert ls.drive(0.01, 1.0, t_k=0.01) == STEP
    assert ls.drive(0.01, 1.0, t_k=0.01) == IGNORE  # a repeat
    assert ls.drive(0.01, 0.0, t_k=0.01) == STOP  # a stop: applied, no step
    assert ls.drive(0.02, 1.0, t_k=0.02) == STEP


def test_a_waiting_frame_is_resent_then_advanced_without_its_drive():
    ls = Lockstep(created=0.0, start_timeout=10.0, timeout=0.5)
    ls.sent(100.0)
    assert ls.waiting(100.1, resendable=True) == WAIT
    assert ls.waiting(100.0 + RESEND_AFTER + 0.01, resendable=True) == RESEND
    assert ls.waiting(100.0 + RESEND_AFTER + 0.02, resendable=True) == WAIT  # once per 0.2 s
    assert ls.waiting(100.0 + 2 * RESEND_AFTER + 0.01, resendable=False) == WAIT
    assert ls.waiting(100.51, resendable=True) == ADVANCE
    ls.sent(101.0)
    assert ls.resends == 0 and ls.waiting(101.1, resendable=True) == WAIT
