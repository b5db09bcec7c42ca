"""Deterministic actuation as pure code: each command takes effect at a fixed instant after the
sampling instant of the image that produced it.

A live graph's latency (image -> centroid -> command) varies from frame to frame; the plant the
controller was designed for has one constant delay. The schedule turns the variable latency into
that constant: a command stamped t (its image's sampling instant) is applied at t +
`actuation_delay`. A command that arrives after its instant is *late*: it is applied on arrival
(the closest the rig can come to the designed plant; holding the previous command instead would
err by a whole frame) and counted, with how late it was.
"""

from __future__ import annotations

import heapq
import itertools
import math
from dataclasses import dataclass, field
from typing import Generic, TypeVar

Item = TypeVar("Item")


@dataclass
class ActuationSchedule(Generic[Item]):
    """The apply instant of each command, lateness statistics, and the commands waiting."""

    delay: float  # s, from the image's stamp to the command taking effect
    on_time: int = 0
    late: int = 0
    late_max: float = 0.0  # s, the latest a command arrived after its instant
    _heap: list[tuple[float, int, Item]] = field(default_factory=list)
    _order: itertools.count[int] = field(default_factory=itertools.count)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.delay) and self.delay >= 0.0):
            raise ValueError(f"actuation_delay must be >= 0 s, got {self.delay}")

    def instant(self, stamp: float, now: float) -> tuple[float, bool]:
        """(apply instant, late) of a command stamped `stamp` arriving at `now`; counted."""
        at = stamp + self.delay
        late = now > at
        if late:
            self.late += 1
            self.late_max = max(self.late_max, now - at)
        else:
            self.on_time += 1
        return at, late

    def push(self, at: float, item: Item) -> None:
        """Hold `item` until `at` (s)."""
        heapq.heappush(self._heap, (at, next(self._order), item))

    def next_due(self) -> float:
        """The earliest instant held (inf when nothing waits)."""
        return self._heap[0][0] if self._heap else math.inf

    def due(self, now: float) -> list[tuple[float, Item]]:
        """Remove and return, in time order, every (instant, item) due at `now`."""
        out: list[tuple[float, Item]] = []
        while self._heap and self._heap[0][0] <= now:
            at, _, item = heapq.heappop(self._heap)
            out.append((at, item))
        return out

    def clear(self) -> int:
        """Drop everything waiting (a stop); returns how many were dropped."""
        n = len(self._heap)
        self._heap.clear()
        return n
