"""What every node of the loop reports about its timing: gaps in a stream of frame stamps,
latency percentiles over a recent window, and the /diagnostics message that carries them."""

from __future__ import annotations

import math
import statistics
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # ROS is imported where a message is made (this module is also used without)
    from builtin_interfaces.msg import Time
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.node import Node


class StampGaps:
    """Counts frames missing between consecutive stamps of a regular stream.

    The period is `period` (s) when the rate is known, else the median of the last WINDOW
    positive steps (the smallest while fewer than 3 were seen): a stray stamp off the grid
    is one short step, not the period. A step of n periods (n >= 1.5 rounded) means n - 1
    frames are missing. Repeated or older stamps are counted apart (`repeats`); RESYNC of
    them in a row restart the sequence from the last (a stray far-future stamp, or a time base
    that restarted, would otherwise hide every gap after it).
    """

    RESYNC = 8
    WINDOW = 15

    def __init__(self, period: float | None = None) -> None:
        self.last = -math.inf
        self.known = period
        self.period = period or 0.0
        self.steps: deque[float] = deque(maxlen=self.WINDOW)
        self.missing = 0
        self.repeats = 0
        self.behind = 0  # older stamps in a row
        self.jumped = 0  # the frames counted missing at the step up to `last`

    def add(self, stamp: float) -> int:
        """Record a stamp (s); returns how many frames are missing before it."""
        dt = stamp - self.last
        self.last = max(self.last, stamp)
        if not math.isfinite(dt):
            return 0
        if dt <= 0.0:
            self.repeats += 1
            self.behind = self.behind + 1 if dt < 0.0 else 0
            if self.behind >= self.RESYNC:  # the step up to `last` was astray: undone
                self.last, self.behind = stamp, 0
                self.missing -= self.jumped
                self.jumped = 0
            return 0
        self.behind = 0
        if self.known is None:
            self.steps.append(dt)
            if abs(dt - self.period) > 1e-3 * self.period:  # a step of one period: unchanged
                self.period = (
                    statistics.median(self.steps) if len(self.steps) >= 3 else min(self.steps)
                )
        n = round(dt / self.period) - 1 if dt > 1.5 * self.period else 0
        self.missing += n
        self.jumped = n
        return n


class GridSlots:
    """Counts the distinct slots of a regular grid (period `period`, phase set by the first
    instant) that received an instant: a frame's drive counts once however often it comes,
    and an instant off the grid by more than `tolerance` periods (a stop, stamped when decided)
    counts apart; an instant before the first is off the grid too. `span` is the slots from
    the first instant to the last, `holes` the slots in it that got none. One byte per slot."""

    def __init__(self, period: float, tolerance: float = 0.1) -> None:
        self.period = period
        self.tolerance = tolerance
        self.origin: float | None = None
        self.seen = bytearray()
        self.distinct = 0
        self.repeats = 0
        self.off_grid = 0
        self.span = 0

    def add(self, t: float) -> bool:
        """Record an instant (s, any clock); True when it fills a slot not filled before."""
        if not math.isfinite(t):
            self.off_grid += 1
            return False
        if self.origin is None:
            self.origin = t
        x = (t - self.origin) / self.period
        k = round(x)
        if abs(x - k) > self.tolerance or k < 0:
            self.off_grid += 1
            return False
        if k >= len(self.seen):
            self.seen.extend(bytes(max(k + 1 - len(self.seen), len(self.seen))))
        if self.seen[k]:
            self.repeats += 1
            return False
        self.seen[k] = 1
        self.distinct += 1
        self.span = max(self.span, k + 1)
        return True

    @property
    def holes(self) -> int:
        """Slots between the first and the last instant that got none."""
        return self.span - self.distinct


# np.percentile's first call costs about 11 ms (numpy's lazy set-up): made here, at import,
# not in a loop node's first status inside a live run, where it held the node for 5 to 10
# frames at 500 frames/s (measured from the bags: one burst of missed centroids 0.65 to 0.92 s
# after frame 0 in every run, moving with the status period)
np.percentile(np.arange(4.0), [50, 99])

RUN_BIN = 1e-5  # s: the whole-run latency histogram's bin (10 us)
RUN_BINS = 100_000  # up to 1 s; a longer latency counts in the last bin


class LatencyWindow:
    """The last `size` latencies (s) and their p50, p99 and max; the all-time max, and the
    whole run's p50 and p99 from a histogram of 10 us bins (an increment per latency)."""

    def __init__(self, size: int = 1000) -> None:
        self.values: deque[float] = deque(maxlen=size)
        self.worst = 0.0
        self.count = 0
        self.run = np.zeros(RUN_BINS + 1, dtype=np.int64)
        self.top = 0  # the highest bin used: the percentiles sum only up to it

    def add(self, latency: float) -> None:
        """Record one latency, s."""
        self.values.append(latency)
        self.worst = max(self.worst, latency)
        self.count += 1
        b = min(max(int(latency / RUN_BIN), 0), RUN_BINS)
        self.run[b] += 1
        self.top = max(self.top, b)

    def run_percentiles(self, qs: tuple[float, ...] = (50.0, 99.0)) -> list[float]:
        """The whole run's percentiles, s (each the upper edge of its bin, at most 10 us
        high, and never above the run's max); NaN before the first latency."""
        if not self.count:
            return [math.nan for _ in qs]
        cum = np.cumsum(self.run[: self.top + 1])
        return [
            min(
                (int(np.searchsorted(cum, q / 100.0 * self.count, side="left")) + 1) * RUN_BIN,
                max(self.worst, 0.0),
            )
            for q in qs
        ]

    def summary(self) -> dict[str, str]:
        """p50/p99/max of the window, the all-time max and the whole run's p50/p99, in ms, as
        diagnostic values."""
        if not self.values:
            return {}
        v = np.asarray(self.values) * 1e3
        p50, p99 = np.percentile(v, [50, 99])
        r50, r99 = self.run_percentiles()
        return {
            "latency_p50_ms": f"{p50:.3f}",
            "latency_p99_ms": f"{p99:.3f}",
            "latency_max_ms": f"{v.max():.3f}",
            "latency_max_ever_ms": f"{self.worst * 1e3:.3f}",
            "latency_run_p50_ms": f"{r50 * 1e3:.3f}",
            "latency_run_p99_ms": f"{r99 * 1e3:.3f}",
            "latency_run_count": str(self.count),
        }


def diagnostic_array(
    name: str,
    message: str,
    values: dict[str, object],
    level: str = "ok",
    stamp: Time | None = None,
) -> DiagnosticArray:
    """A DiagnosticArray with one status `name` (the node's fully qualified name)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    st = DiagnosticStatus()
    st.name = name
    st.level = {"ok": DiagnosticStatus.OK, "warn": DiagnosticStatus.WARN}.get(
        level, DiagnosticStatus.ERROR
    )
    st.message = message
    st.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
    arr = DiagnosticArray()
    if stamp is not None:
        arr.header.stamp = stamp
    arr.status = [st]
    return arr


class StatusPublisher:
    """A node's status on /diagnostics every `period` s (and on `publish()`), named by its
    fully qualified name: `status()` returns (level 'ok'/'warn'/'error', message, values);
    `hardware_id()`, when given, names the hardware."""

    def __init__(
        self,
        node: Node,
        status: Callable[[], tuple[str, str, dict[str, object]]],
        period: float = 1.0,
        hardware_id: Callable[[], str] | None = None,
    ) -> None:
        from diagnostic_msgs.msg import DiagnosticArray

        from .topics import DIAGNOSTICS

        self.node = node
        self.status = status
        self.hardware_id = hardware_id
        self.pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)
        from .node import timer_clock

        node.create_timer(period, self.publish, clock=timer_clock(node))

    def publish(self) -> None:
        level, message, values = self.status()
        node = self.node
        arr = diagnostic_array(
            node.get_fully_qualified_name(),
            message,
            values,
            level=level,
            stamp=node.get_clock().now().to_msg(),
        )
        if self.hardware_id is not None:
            arr.status[0].hardware_id = self.hardware_id()
        self.pub.publish(arr)
