"""Lockstep as pure code: when frame 0 comes, which drive steps the sim, what to do while a
frame waits for its drive, and the clock that runs it from its node's timers (LockstepClock).

Frame k+1 is produced as soon as the drive for frame k (stamped at or after frame k's instant,
k T) arrives; repeats (a stamp not after the last accepted) are ignored, except a zero drive (a
stop), applied without a step. Without the drive for RESEND_AFTER s (a message lost, e.g.
while DDS discovery completes) frame k is sent again with its stamp; after `timeout` s the sim
advances without it. Frame 0 comes LOCKSTEP_SETTLE s after the whole loop connected; with no
command source on the graph, CONNECT_SETTLE s after the rest connected, open loop; or at
`start_timeout`. Times are wall-clock seconds (monotonic) unless they are stamps (sim s).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any, Protocol

from .rig import Frame, SimRig
from .run import CONNECT_SETTLE, EPS, SimRun

RESEND_AFTER = 0.2  # wall s without the frame's command before the frame is resent
LOCKSTEP_SETTLE = 0.3  # wall s from the whole loop connected to frame 0
OPEN_LOOP_BURST = 0.01  # open loop: wall s of frames per timer callback
OPEN_LOOP_PERIOD = 0.001  # open loop: s between the timer's callbacks

STEP, STOP, IGNORE = "step", "stop", "ignore"  # what a drive does
WAIT, OPEN_LOOP = "wait", "open_loop"  # frame 0: not yet, or open loop (or STEP)
ADVANCE, RESEND = "advance", "resend"  # a frame waiting: without its drive, or sent again


class Lockstep:
    """The lockstep sim's state between its callbacks."""

    def __init__(self, created: float, start_timeout: float, timeout: float) -> None:
        self.created = created  # wall s, when the node started
        self.start_timeout = start_timeout  # wall s to wait for the loop before frame 0
        self.timeout = timeout  # wall s a frame waits for its drive
        self.inputs_at: float | None = None  # image subscribers and wait_for connected
        self.connected_at: float | None = None  # the whole loop, command source too
        self.last_drive_stamp = -math.inf  # the apply instant accepted last, sim s
        self.waiting_since = math.inf  # wall s, when the current frame was sent
        self.resends = 0  # of the current frame

    def start(self, now: float, inputs: bool, source: bool) -> str:
        """Frame 0 at wall `now`? STEP, OPEN_LOOP or WAIT, from whether the inputs are
        connected and a command source is on the graph."""
        if self.inputs_at is None and inputs:
            self.inputs_at = now
        if self.connected_at is None and inputs and source:
            self.connected_at = now
        if self.connected_at is not None and now - self.connected_at > LOCKSTEP_SETTLE:
            return STEP
        if now - self.created > self.start_timeout:
            return STEP if source else OPEN_LOOP
        if not source and self.inputs_at is not None and now - self.inputs_at > CONNECT_SETTLE:
            return OPEN_LOOP
        return WAIT

    def drive(self, stamp: float, u: float, t_k: float) -> str:
        """A drive `u` stamped `stamp` (sim s) while frame k (at `t_k`) is the current one:
        STEP (accepted: the next frame), STOP (a zero drive after this frame's: applied, no
        step) or IGNORE (for an earlier frame, or a repeat)."""
        if t_k - EPS <= stamp <= self.last_drive_stamp + EPS and u == 0.0:
            return STOP
        if stamp < t_k - EPS or stamp <= self.last_drive_stamp + EPS:
            return IGNORE
        self.last_drive_stamp = stamp
        return STEP

    def sent(self, now: float) -> None:
        """A frame was sent at wall `now` (or begins to wait for its drive then)."""
        self.waiting_since = now
        self.resends = 0

    def waiting(self, now: float, resendable: bool) -> str:
        """The current frame at wall `now`: ADVANCE (waited `timeout`), RESEND (one more
        RESEND_AFTER s without its drive, and there is a frame to resend) or WAIT."""
        waited = now - self.waiting_since
        if waited > self.timeout:
            return ADVANCE
        if waited > RESEND_AFTER * (self.resends + 1) and resendable:
            self.resends += 1
            return RESEND
        return WAIT


class Sim(Protocol):
    """What the lockstep clock needs of its node."""

    @property
    def finished(self) -> bool:
        """The run has ended."""

    def publish_frame(self, frame: Frame) -> None:
        """Publish a new frame (the clock, the loop's inputs, the truth)."""

    def publish_loop(self, frame: Frame) -> object:
        """Publish the frame's image and encoder again (stamped as before)."""

    def end(self, line: str) -> None:
        """The run is complete: log `line`, end the node's run."""

    def inputs_connected(self) -> bool:
        """The awaited subscribers are on the graph."""

    def has_source(self) -> bool:
        """A command source is on the graph."""

    def report(self, level: str, text: str, period: float = 1.0, key: str | None = None) -> None:
        """Log `text` at most once per `period` s for each `key` (0: every time)."""

    def create_timer(self, period: float, callback: Callable[[], None], /) -> Any:
        """A timer calling `callback` every `period` s."""

    def destroy_timer(self, timer: Any, /) -> object:
        """Cancel a timer `create_timer` made."""


class LockstepClock:
    """The lockstep sim's frames, driven by `tick` (its node's timer) and `drive` (its drive
    subscription): frame 0, each next frame on its drive, resends and timeouts, open loop while
    no command source is on the graph. `topic` names the drive topic in the log."""

    def __init__(
        self,
        rig: SimRig,
        run: SimRun,
        sim: Sim,
        start_timeout: float,
        timeout: float,
        topic: str = "/sim/drive",
    ) -> None:
        self.rig = rig
        self.run = run
        self.sim = sim
        self.state = Lockstep(time.monotonic(), start_timeout, timeout)
        self.topic = topic
        self.current: Frame | None = None  # the frame waiting for its drive
        self.open_timer: Any = None  # open loop: the timer that steps the frames

    def step(self) -> None:
        """The next frame, published; it waits for its drive from now."""
        frame = self.rig.advance()
        line = self.run.board_stop(self.rig.board_stops, self.rig.last_board_stop)
        if line is not None:
            self.sim.report("warn", line, period=0.0)
        self.sim.publish_frame(frame)
        self.current = frame
        self.state.sent(time.monotonic())

    def step_or_end(self) -> None:
        """The next frame, or the end of the run after its last."""
        if self.run.duration_reached(self.rig.k):
            self.sim.end(self.run.end_line(self.rig.k))
        else:
            self.step()

    def drive(self, u: float, stamp: float, lag: float) -> None:
        """A drive `u` stamped `stamp` (sim s), applied `lag` s after it (the rig's own
        compute_delay): the next frame when it is this frame's; a later stop applied without
        a step; one for an earlier frame, or a repeat, ignored."""
        if self.sim.finished:
            return
        if self.open_timer is not None:  # a command source, before the graph showed it
            self.lock_to_source()
        t_k = self.rig.k * self.run.period
        verdict = self.state.drive(stamp, u, t_k)
        if verdict == STOP:
            self.rig.command(u, stamp + lag)  # a stop after this frame's drive: no step
        elif verdict == IGNORE:
            self.sim.report(
                "warn",
                f"lockstep: ignoring a drive for an earlier frame (stamped {stamp:.6f} s,"
                f" frame {self.rig.k} is at {t_k:.6f} s)",
                period=5.0,
            )
        else:
            self.run.drives += 1
            self.rig.command(u, stamp + lag)
            self.step_or_end()

    def tick(self) -> None:
        """Frame 0 when the loop is there; then a frame waiting too long resent, or advanced
        without its drive."""
        now = time.monotonic()
        if self.sim.finished or self.open_timer is not None:
            return
        if self.run.frames == 0:
            verdict = self.state.start(now, self.sim.inputs_connected(), self.sim.has_source())
            if verdict == STEP:
                self.step()
            elif verdict == OPEN_LOOP:
                self.start_open_loop()
            return
        verdict = self.state.waiting(now, self.current is not None)
        if verdict == ADVANCE:
            self.run.late_frames += 1
            self.sim.report(
                "warn",
                f"lockstep: no command for frame {self.rig.k} after {self.state.timeout:g} s:"
                " advancing without it (the run is no longer deterministic)",
            )
            self.step_or_end()
        elif verdict == RESEND and self.current is not None:
            # a message of the loop was lost (DDS discovery is asymmetric at start-up): send
            # the frame again, stamped as before; the nodes answer a repeated stamp again
            self.sim.report(
                "warn",
                f"lockstep: frame {self.rig.k} resent: no command"
                f" {now - self.state.waiting_since:.2f} s after it",
                period=0.0,
            )
            self.sim.publish_loop(self.current)

    # Open loop.
    def start_open_loop(self) -> None:
        """No command source: frames at full speed, the drive held (the board's watchdog as
        set), until a source appears."""
        self.sim.report(
            "info",
            f"lockstep: no command source on {self.topic}: running open loop at full speed;"
            " a source that appears locks each later frame to its drive",
            period=0.0,
        )
        self.open_timer = self.sim.create_timer(OPEN_LOOP_PERIOD, self.open_loop)

    def open_loop(self) -> None:
        """Frames for OPEN_LOOP_BURST s, unless a command source appeared."""
        if self.sim.finished or self.open_timer is None:
            return
        if self.sim.has_source():
            self.lock_to_source()
            return
        until = time.monotonic() + OPEN_LOOP_BURST
        while time.monotonic() < until:
            if self.run.duration_reached(self.rig.k):
                self.stop_open_loop()
                self.sim.end(self.run.end_line(self.rig.k))
                return
            self.step()
            self.run.open_loop_frames += 1

    def stop_open_loop(self) -> None:
        if self.open_timer is not None:
            self.sim.destroy_timer(self.open_timer)
            self.open_timer = None

    def lock_to_source(self) -> None:
        """A command source appeared: the frame just produced waits for its drive, and so does
        every later one."""
        self.stop_open_loop()
        self.sim.report(
            "info",
            f"lockstep: a command source is on {self.topic}: from frame {max(self.rig.k, 0)}"
            " each frame waits for its drive",
            period=0.0,
        )
        self.state.sent(time.monotonic())
