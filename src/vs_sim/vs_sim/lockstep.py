"""Lockstep as pure code: when frame 0 comes, which drive steps the sim, and what to do while
a frame waits for its drive.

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

from .run import CONNECT_SETTLE, EPS

RESEND_AFTER = 0.2  # wall s without the frame's command before the frame is resent
LOCKSTEP_SETTLE = 0.3  # wall s from the whole loop connected to frame 0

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
