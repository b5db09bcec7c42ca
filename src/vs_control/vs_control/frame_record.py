"""What an encoder-loop experiment records, in arrays sized by its plan: the memory of a run is
fixed at its start, however long it lasts (a 10-minute identification at 500 frames/s holds
300 000 frames in 7 MiB instead of growing by about 170 B a frame in lists and dicts)."""

from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np

RECENT_FRAMES = 4096  # centroids kept by frame before the experiment's first frame is known


class FrameSeries:
    """One value per frame number (the tracker's centroids, the encoder by stamp).

    Before `start` a bounded window of the latest RECENT_FRAMES frames is kept (what the wait
    for the camera asks about); from `start(first)` every frame in [first, first + length) has
    its slot, and frames outside that span only move `latest`. A frame received twice keeps
    its last value.
    """

    def __init__(self, length: int) -> None:
        if length < 1:
            raise ValueError(f"a record needs at least one frame, got {length}")
        self.values = np.full(length, math.nan)
        self.first: int | None = None
        self.recent: OrderedDict[int, float] = OrderedDict()
        self.latest: int | None = None  # the highest frame received
        self.received = 0

    def add(self, frame: int, x: float) -> None:
        self.received += 1
        self.latest = frame if self.latest is None else max(self.latest, frame)
        if self.first is None:
            self.recent[frame] = x
            self.recent.move_to_end(frame)
            while len(self.recent) > RECENT_FRAMES:
                self.recent.popitem(last=False)
            return
        i = frame - self.first
        if 0 <= i < self.values.size:
            self.values[i] = x

    def start(self, first: int) -> None:
        """Fix the experiment's first frame; centroids already in for its span are kept."""
        self.first = first
        for frame, x in self.recent.items():
            i = frame - first
            if 0 <= i < self.values.size:
                self.values[i] = x
        self.recent.clear()

    def has(self, frame: int) -> bool:
        if self.first is None:
            return frame in self.recent
        i = frame - self.first
        return 0 <= i < self.values.size and not math.isnan(self.values[i])

    def get(self, frame: int) -> float:
        """The value of `frame`, NaN if none came (or it is outside the record)."""
        if self.first is None:
            return self.recent.get(frame, math.nan)
        i = frame - self.first
        return float(self.values[i]) if 0 <= i < self.values.size else math.nan

    def at(self, frames: np.ndarray) -> np.ndarray:
        """The values of `frames` (integers), NaN where none came or outside the record."""
        out = np.full(frames.shape, math.nan)
        if self.first is None:
            return out
        i = frames - self.first
        inside = (i >= 0) & (i < self.values.size)
        out[inside] = self.values[i[inside]]
        return out

    def __bool__(self) -> bool:
        return self.received > 0


class SampleRecord:
    """Columns of float samples, one row per experiment frame answered, preallocated."""

    def __init__(self, length: int, columns: int) -> None:
        self.rows = np.full((length, columns), math.nan)
        self.n = 0

    def append(self, *row: float) -> None:
        """Add a row; rows past the planned length are refused (ValueError)."""
        if self.n >= self.rows.shape[0]:
            raise ValueError(f"the record holds {self.rows.shape[0]} frames, all taken")
        self.rows[self.n] = row
        self.n += 1

    def column(self, j: int) -> np.ndarray:
        """Column `j` of the rows recorded so far (a view)."""
        return self.rows[: self.n, j]
