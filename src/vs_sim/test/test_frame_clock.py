"""The live frame clock without ROS: frames at their wall-clock instants, the run's start set
once the loop is connected, the end after the duration."""

from __future__ import annotations

import threading
import time

from vs_sim.frame_clock import FrameClock
from vs_sim.run import SimRun


def test_frames_come_at_their_instants_and_the_clock_ends_after_the_duration(monkeypatch):
    monkeypatch.setattr("vs_sim.frame_clock.CONNECT_SETTLE", 0.0)
    run = SimRun(0.01, 0.1, lockstep=False)
    made: list[tuple[int, float]] = []

    def make(k: int) -> bool:
        made.append((k, time.time()))
        return True

    clock = FrameClock(run, threading.Lock(), make, lambda: True, lambda: False, print, 5.0)
    clock.start()
    clock.thread.join(timeout=5.0)
    assert not clock.thread.is_alive() and run.running and not run.expect_drives
    ks = [k for k, _ in made]
    # every instant up to the last made or dropped, once; the last the duration's (frame 10),
    # or one past it when a late thread skipped over the end (seen on a loaded CI host: 13)
    assert ks[0] == 0 and len(ks) + run.dropped == ks[-1] + 1
    assert ks[-1] == 10 or (run.dropped > 0 and ks[-1] <= 10 + run.dropped)
    for k, t in made:
        assert t >= run.start + k * 0.01 - 1e-6  # never before its instant


def test_a_failed_frame_stops_the_clock():
    run = SimRun(0.01, 0.0, lockstep=False)
    clock = FrameClock(
        run, threading.Lock(), lambda k: False, lambda: True, lambda: True, print, 0.0
    )
    clock.start()
    clock.thread.join(timeout=5.0)
    assert not clock.thread.is_alive() and run.expect_drives


def test_a_step_of_the_wall_clock_moves_the_stamps_not_the_schedule(monkeypatch):
    """The wall clock steps back an hour after frame 5: frames keep coming a period apart
    (on the wall clock the thread would sleep an hour), their stamps follow the wall clock."""
    monkeypatch.setattr("vs_sim.frame_clock.CONNECT_SETTLE", 0.0)
    run = SimRun(0.01, 0.2, lockstep=False)
    offset = [0.0]
    made: list[tuple[int, float, float]] = []  # k, monotonic s, stamp

    def make(k: int) -> bool:
        made.append((k, time.monotonic(), run.start + k * run.period))
        if k == 5:
            offset[0] = -3600.0
        return True

    clock = FrameClock(
        run,
        threading.Lock(),
        make,
        lambda: True,
        lambda: False,
        lambda level, text: made.append((-1, 0.0, 0.0)) if "stepped" in text else None,
        5.0,
        wall=lambda: time.time() + offset[0],
    )
    clock.start()
    clock.thread.join(timeout=5.0)
    assert not clock.thread.is_alive()
    frames = [(k, m, s) for k, m, s in made if k >= 0]
    assert frames[-1][0] == 20 and frames[-1][1] - frames[0][1] < 1.0  # on schedule
    stamps = {k: s for k, _, s in frames}
    assert 3599.9 < stamps[5] - stamps[7] + 0.02 < 3600.1  # the stamps stepped back with it
    assert run.clock_steps == 1 and any(k == -1 for k, _, _ in made)  # reported once


def test_a_late_frame_or_a_split_clock_read_leaves_the_stamps_on_their_grid(monkeypatch):
    """Frames made late (the thread held 3 ms at 200 frames/s) and a read of the wall clock
    that a preemption delays by 3 ms (more than half a frame) are no step: every stamp stays
    start + k T. Read apart from the monotonic clock, such a read moved the stamps by 3 ms,
    and the recorder then counted every later frame as one missing (3323 of 8149)."""
    monkeypatch.setattr("vs_sim.frame_clock.CONNECT_SETTLE", 0.0)
    run = SimRun(0.005, 0.1, lockstep=False)
    start: list[float] = []
    reads = [0]
    stamps: list[float] = []

    def wall() -> float:  # now and then preempted for 3 ms before it reads
        reads[0] += 1
        if reads[0] % 7 == 0:
            time.sleep(0.003)
        return time.time()

    def make(k: int) -> bool:
        if not start:
            start.append(run.start)
        stamps.append(run.start + k * run.period - start[0] - k * run.period)
        time.sleep(0.003 if k % 5 == 0 else 0.0)  # late now and then
        return True

    clock = FrameClock(
        run, threading.Lock(), make, lambda: True, lambda: False, lambda *a: None, 5.0, wall=wall
    )
    clock.start()
    clock.thread.join(timeout=5.0)
    assert stamps and max(abs(s) for s in stamps) < 1e-6 and run.clock_steps == 0
