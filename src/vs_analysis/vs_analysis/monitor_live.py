"""The model-health monitor on a running loop: samples in as they arrive, a verdict per window.

Frames are numbered from the excitation's first frame (its stamp, `start_stamp`, from the
controller's control/excitation): k = round((stamp - start_stamp) fs). Windows are those of
vs_analysis.monitor.monitor on that grid: `periods` whole periods, one period apart, the first
after TRANSIENT_PERIODS. A window is due once every role has a sample `MARGIN_FRAMES` past
its end (the command of a frame arrives after its centroid). A frame the loop lost (a
best-effort message, a frame the host could not make) is filled in when the window is judged
(vs_analysis.monitor.filled_window); a window that cannot be is left out (AnalysisError).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vs_model.loop import LoopModel

from .frequency import AnalysisError
from .monitor import (
    TRANSIENT_PERIODS,
    ExcitedLines,
    ServoSeries,
    WindowJudge,
    WindowVerdict,
    window_measurement,
    window_periods,
)

ROLES = ("centroid", "encoder", "command")
MARGIN_FRAMES = 2
MAX_AHEAD_S = 2.0  # a sample stamped further ahead of the latest is refused (a bad stamp)


@dataclass(frozen=True)
class DueWindow:
    """A window ready to be judged: its first frame (from the excitation's), the series over
    it and how many of its frames were filled in."""

    first: int
    series: ServoSeries
    filled: int


class LiveMonitor:
    """Samples of a running servo in, the verdict of each window out (`judge_due`)."""

    def __init__(self, fs: float, lines: ExcitedLines, start_stamp: float, window_s: float) -> None:
        self.fs = fs
        self.lines = lines
        self.start_stamp = start_stamp
        self.periods = window_periods(window_s, fs, lines)
        self.frames = self.periods * lines.period
        self.next_first = lines.start + TRANSIENT_PERIODS * lines.period
        self.samples: dict[str, dict[int, float]] = {r: {} for r in (*ROLES, "reference")}
        self.latest = dict.fromkeys(ROLES, -1)
        self.skipped = 0  # due windows passed over (a judge busy, a window with gaps)
        self.refused = 0  # samples stamped far ahead of the loop's latest

    @property
    def window_s(self) -> float:
        return self.frames / self.fs

    def frame(self, stamp: float) -> int:
        """The frame number of a stamp (s)."""
        return round((stamp - self.start_stamp) * self.fs)

    def add(self, role: str, stamp: float, value: float) -> None:
        """A sample of `role` (centroid px, encoder rad, command; the reference px, optional)
        stamped `stamp` s."""
        k = self.frame(stamp)
        if k < 0 or not math.isfinite(value):
            return
        latest = max(self.latest.values())
        if latest >= 0 and k > latest + MAX_AHEAD_S * self.fs:  # a stamp from the future
            self.refused += 1
            return
        self.samples[role][k] = float(value)
        if role in self.latest and k > self.latest[role]:
            self.latest[role] = k

    def restart_after(self, stamp: float) -> None:
        """Judge only windows that start a TRANSIENT_PERIODS after `stamp` (a new law)."""
        n = self.lines.period
        k = self.frame(stamp) + TRANSIENT_PERIODS * n
        start = self.lines.start
        self.next_first = max(self.next_first, start + math.ceil((k - start) / n) * n)

    def due(self) -> DueWindow | None:
        """The latest complete window not yet taken (earlier ones skipped and counted), or
        None; samples before it are forgotten."""
        n = self.lines.period
        ready = min(self.latest.values()) - MARGIN_FRAMES
        last_first = self.next_first + ((ready - self.frames - self.next_first) // n) * n
        if ready < self.next_first + self.frames:
            return None
        self.skipped += (last_first - self.next_first) // n
        first = last_first
        self.next_first = first + n
        window = self._series(first)
        self._forget(self.next_first)
        return window

    def _series(self, first: int) -> DueWindow:
        ks = range(first, first + self.frames)
        cols = {r: np.array([self.samples[r].get(k, math.nan) for k in ks]) for r in ROLES}
        filled = max(int(np.count_nonzero(~np.isfinite(x))) for x in cols.values())
        got = self.samples["reference"]
        reference = np.array([got.get(k, math.nan) for k in ks]) if got else None
        series = ServoSeries(self.fs, cols["centroid"], cols["encoder"], cols["command"], reference)
        return DueWindow(first, series, filled)

    def _forget(self, before: int) -> None:
        for got in self.samples.values():
            for k in [k for k in got if k < before]:
                del got[k]


def judge_window(judge: WindowJudge, w: DueWindow, lines: ExcitedLines) -> WindowVerdict:
    """The verdict on a due window (AnalysisError when a line carries no excitation); times
    in s from the excitation's first frame."""
    periods = w.series.frames // lines.period
    m = window_measurement(w.series, lines, 0, periods)
    return judge.verdict(m, w.first, periods * lines.period)


def new_judge(model: LoopModel, fs: float) -> WindowJudge:
    """A judge of windows against `model` at the loop's frame rate."""
    return WindowJudge(model.with_frame_rate(fs))


__all__ = ["AnalysisError", "DueWindow", "LiveMonitor", "judge_window", "new_judge"]
