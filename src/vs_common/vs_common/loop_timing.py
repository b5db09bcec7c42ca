"""The loop's timing contract between its nodes: the actuation delay's default and a check
that the stamps arrive at the frame rate a node was configured for.

The actuator applies each command `actuation_delay` s after its image's instant and the
controller designs for that delay: both take their default from `default_actuation_delay`, as
does `vs launch` on the live clock (in lockstep it sets 0: time waits for the computation). The
launch files compute the same expression; a test pins them to this function.
"""

from __future__ import annotations

import math
import statistics
from collections import deque
from dataclasses import dataclass

# s: what the graph's image-to-command latency needs at its 99th percentile on a 2-core host
LATENCY_BUDGET = 0.006
# s (steady clock): the actuator republishes its state this often, and a controller that has
# heard none for ACTUATOR_SILENT holds its law (its commands reach no motor: it would wind up
# and drive a restarted actuator with them)
ACTUATOR_HEARTBEAT = 0.1
ACTUATOR_SILENT = 0.5
# s: a stamp further ahead of a node's clock is refused (from the future); one at most this far
# behind the last is out of order (refused), further behind the time base restarted (the
# actuator's own bound is its `max_command_age`, default the same)
STAMP_TOLERANCE = 0.1


def default_actuation_delay(frame_rate: float) -> float:
    """One frame period, and never under LATENCY_BUDGET (s), at `frame_rate` frames/s."""
    return max(1.0 / frame_rate, LATENCY_BUDGET)


@dataclass
class FrameRateCheck:
    """Compares the spacing of consecutive stamps with the configured frame period.

    `add(stamp)` returns None while the median of the last `window` gaps is within `tolerance`
    (relative) of 1/frame_rate, or while fewer gaps were seen; otherwise a one-line reason.
    The median keeps a few dropped frames (gaps of several periods) from counting as a
    mismatch, and a window that holds a gap of one period (within `tolerance`) is never too
    slow: a slower camera has no such gap, a loaded host dropping most frames does. Gaps over
    `max_gap_periods` periods are pauses (the watchdog's business), not a rate; repeated or
    earlier stamps (a resent frame) and non-finite ones are not gaps, and
    `window` stamps in a row more than `max_gap_periods` before the last restart the sequence
    (sim time restarted; a single far-future stamp cannot blind the check).
    """

    frame_rate: float
    window: int = 8
    tolerance: float = 0.2
    max_gap_periods: float = 5.0

    def __post_init__(self) -> None:
        self.last: float | None = None
        self.behind = 0  # consecutive stamps far before `last`
        self.gaps: deque[float] = deque(maxlen=self.window)
        self.measured: float = math.nan  # frames/s, once `window` gaps were seen

    def add(self, stamp: float) -> str | None:
        """Take one stamp (s); the reason for refusing to servo, or None."""
        if not math.isfinite(stamp):
            return None
        last = self.last
        if last is not None and stamp <= last:
            far = (last - stamp) * self.frame_rate > self.max_gap_periods
            self.behind = self.behind + 1 if far else 0
            if self.behind >= self.window:  # the time base restarted, or `last` was astray
                self.last, self.behind = stamp, 0
            return None
        self.behind = 0
        self.last = stamp
        if last is None or (stamp - last) * self.frame_rate > self.max_gap_periods:
            return None
        self.gaps.append(stamp - last)
        if len(self.gaps) < self.window:
            return None
        gap = statistics.median(self.gaps)
        self.measured = 1.0 / gap
        if abs(gap * self.frame_rate - 1.0) <= self.tolerance:
            return None
        if gap * self.frame_rate > 1.0 and any(
            abs(g * self.frame_rate - 1.0) <= self.tolerance for g in self.gaps
        ):
            return None  # frames dropped: the camera runs at frame_rate
        return (
            f"stamps arrive at {self.measured:.4g} frames/s but frame_rate is"
            f" {self.frame_rate:.4g}: give every node the camera's frame rate"
        )
