"""The live clock's frame thread, ROS-free: it sleeps to absolute instants start + k T on the
monotonic clock (a timer drifts: each period counts from the previous callback; the wall
clock can step), stamps them on the wall clock (SimRun.follow_wall) and, like a real camera,
never falls behind: a frame whose instant passed by more than the deadline is dropped and
counted (vs_sim.run.SimRun), the motion goes on. Frame 0 comes CONNECT_SETTLE s after the loop
looks connected (the others' side of discovery may lag ours), or after `connect_timeout` s."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from .run import CLOCK_STEP, CONNECT_SETTLE, SimRun


class FrameClock:
    """Calls `make(k)` at each frame's instant (False: stop) on a thread of its own; the run's
    start is set under `lock` (the drives are stamped against it)."""

    def __init__(
        self,
        run: SimRun,
        lock: threading.Lock,
        make: Callable[[int], bool],
        connected: Callable[[], bool],
        source: Callable[[], bool],
        report: Callable[[str, str], None],
        connect_timeout: float,
        wall: Callable[[], float] = time.time,
        mono: Callable[[], float] = time.monotonic,
    ) -> None:
        self.wall, self.mono = wall, mono  # the stamps' clock, the schedule's
        self.run = run
        self.lock = lock
        self.make = make
        self.connected = connected  # the loop's inputs are on the graph
        self.source = source  # a command source is on the graph
        self.report = report
        self.connect_timeout = connect_timeout
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self.loop, daemon=True)

    def start(self) -> None:
        self.thread.start()

    def close(self, timeout: float = 2.0) -> None:
        """Stop the thread (waits up to `timeout` s)."""
        self.stop.set()
        self.thread.join(timeout=timeout)

    def wait_for_loop(self) -> bool:
        """Wait for the loop to connect, CONNECT_SETTLE s more, at most `connect_timeout` s;
        False when shut down meanwhile."""
        created = time.monotonic()
        connected = None
        while not self.stop.is_set() and time.monotonic() - created < self.connect_timeout:
            try:
                if connected is None and self.connected():
                    connected = time.monotonic()
            except Exception:  # noqa: BLE001 - shut down while waiting
                return False
            # the others' side of discovery may lag ours (slow under load): a second more
            if connected is not None and time.monotonic() - connected > CONNECT_SETTLE:
                break
            time.sleep(0.01)
        return True

    def loop(self) -> None:
        if not self.wait_for_loop():
            return
        run = self.run
        with self.lock:  # drives stamped against the start from here on
            run.begin(self.wall(), self.source())
            origin = self.mono()
        period = run.period
        k = 0
        while not self.stop.is_set():
            delay = origin + k * period - self.mono()
            if delay > 0 and self.stop.wait(delay):
                return
            elapsed = self.mono() - origin
            with self.lock:
                shift = self._wall_shift(origin)
            if abs(shift) > CLOCK_STEP:
                self.report(
                    "warn",
                    f"the wall clock stepped by {shift:+.3f} s: the frames' stamps follow it,"
                    " their schedule does not",
                )
            made = run.skip_to(k, elapsed)
            if made != k:  # cannot make this instant: dropped with every instant already past
                k = made
                continue
            if not self.make(k):
                return
            k += 1
            if run.gave_up_waiting(k):
                self.report(
                    "warn",
                    f"no drive in {run.start_timeout:g} s of frames: the duration counts from"
                    " frame 0",
                )
            if run.clock_done(k):
                return

    def _wall_shift(self, origin: float) -> float:
        """The wall clock's shift from the frames' base (SimRun.follow_wall), read with the
        monotonic clock back to back: a read pair that a preemption split by more than a
        tenth of a frame is no reading (0), or the split would pass for a step."""
        before = self.wall()
        mono = self.mono()
        after = self.wall()
        if after - before > 0.1 * self.run.period:
            return 0.0
        return self.run.follow_wall(0.5 * (before + after), mono - origin)
