"""Model health while servoing: does the design model still fit the loop, window by window?

A servo run carries a small multisine on its reference (vs_control.excitation: one period
repeated). Over sliding windows of whole periods (`window_s`, moved by `hop_s`, both rounded to
periods) each window is a multisine record: the best linear approximation of the camera path
(encoder -> centroid) and the motor path (command -> encoder) at the excited lines, with the
noise from the period-to-period scatter (vs_analysis.multisine). Its error against the design
model is the diagnosis' own score (vs_analysis.scoring.Scoring): `noise_ratio`, chi2 per dof
in the units of what noise gives, and `fits` = the diagnosis' `explained` (p > P_EXPLAINED).

A window that does not fit is diagnosed (vs_analysis.diagnose) and the best-ranked effect is
named with its parameters (WindowJudge). The search (seconds a window) runs again on a window
that overlaps the last diagnosed one only when the model that diagnosis found does not fit it;
otherwise that diagnosis names the window's effect. A window after the last diagnosed one is
diagnosed afresh: a change is named first from the window that saw it, then from the data
after it. `monitor` replays a whole run; vs_analysis.monitor_live feeds a running one.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.stats import chi2 as chi2_dist

from vs_model.loop import LoopModel

from . import multisine
from .compare import Measurement
from .diagnose import DiagnosisResult, diagnose
from .frequency import AnalysisError, Segment
from .scoring import P_EXPLAINED, Scoring

DEFAULT_WINDOW_S = 3.0
NOT_YET = "it may hold the change: named from the first window after it"
MAX_REFERENCE_GAPS = 0.05  # of the reference's frames
MAX_FILLED = 0.05  # of a window's frames, per role
TRANSIENT_PERIODS = 1  # periods left out at the start: the loop's transient


@dataclass(frozen=True)
class ExcitedLines:
    """The excitation's period (frames), its excited and detection lines (DFT bins of a
    period) and a frame where a period starts (frames from the first)."""

    period: int
    lines: tuple[int, ...]
    detection: tuple[int, ...]
    start: int = 0

    @staticmethod
    def from_metadata(meta: dict[str, object]) -> ExcitedLines:
        """The lines an excitation's metadata states (vs_control.excitation, or a multisine
        plan)."""
        lines = meta["lines"]
        detection = meta.get("detection_lines", ())
        assert isinstance(lines, list | tuple) and isinstance(detection, list | tuple)
        start = meta.get("start_frame", meta.get("transient_frames", 0))
        period = meta["period_frames"]
        assert isinstance(period, int | float) and isinstance(start, int | float)
        return ExcitedLines(
            int(period), tuple(int(k) for k in lines), tuple(int(k) for k in detection), int(start)
        )


def find_lines(reference: np.ndarray) -> ExcitedLines:
    """The excitation in a recorded reference (frames from the first): its period and lines
    from the reference's spectrum (multisine.find_layout: it must repeat exactly over most of
    the record). NaN frames at its ends are skipped; one inside (a frame the loop never saw,
    up to MAX_REFERENCE_GAPS of them) takes the value a period away."""
    x = np.asarray(reference, float)
    finite = np.nonzero(np.isfinite(x))[0]
    if finite.size < 16:
        raise AnalysisError("no reference recorded: give the excitation's lines")
    first, last = int(finite[0]), int(finite[-1]) + 1
    y = x[first:last].copy()
    gaps = np.nonzero(~np.isfinite(y))[0]
    if gaps.size > MAX_REFERENCE_GAPS * y.size:
        raise AnalysisError("the reference has too many gaps: give the excitation's lines")
    if gaps.size:  # frames the loop never saw: the excitation's value a period away
        held = _held(y)
        n = multisine.find_period(held - np.mean(held))
        for k in gaps:
            near = [y[j] for j in (k - n, k + n) if 0 <= j < y.size and np.isfinite(y[j])]
            y[k] = near[0] if near else np.nan
        y = _held(y)
    layout = multisine.find_layout(y)
    return ExcitedLines(layout.period, layout.lines, layout.detection, layout.starts[0] + first)


def _held(x: np.ndarray) -> np.ndarray:
    """NaN frames (after a finite first) take the value of the frame before."""
    idx = np.where(np.isfinite(x), np.arange(x.size), 0)
    return np.asarray(x[np.maximum.accumulate(idx)])


@dataclass(frozen=True)
class ServoSeries:
    """A servo run on the frame grid (NaN where a frame is missing): frame rate (Hz), the
    centroid x (px), the encoder (rad), the command and the reference (px, optional), and
    the stamp of its frame 0 when known."""

    fs: float
    centroid: np.ndarray
    encoder: np.ndarray
    command: np.ndarray
    reference: np.ndarray | None = None
    t0: float = math.nan  # the stamp of frame 0, s (a recording's)

    @property
    def frames(self) -> int:
        return int(self.centroid.size)


@dataclass(frozen=True)
class WindowVerdict:
    """One window [start_s, end_s) (s from the first frame): whether the model fits, its
    noise ratio and the ratio's limit (`threshold`: fits below it), and, when it does not
    fit, the effect the diagnosis names with its parameters (and that diagnosis) or, in
    `note`, why none is named."""

    start_s: float
    end_s: float
    fits: bool
    noise_ratio: float
    threshold: float
    effect: str | None = None
    params: dict[str, float] | None = None
    diagnosis: DiagnosisResult | None = field(default=None, compare=False, repr=False)
    note: str = ""  # why a window that does not fit names no effect
    # the named parameters' 1-sd uncertainty from the diagnosis' fit (None: not identifiable)
    uncertainty: dict[str, float | None] | None = None

    def to_json(self) -> dict[str, object]:
        """{"start_s", "end_s", "fits", "noise_ratio", "effect", "params"}."""
        return {
            "start_s": self.start_s,
            "end_s": self.end_s,
            "fits": self.fits,
            "noise_ratio": self.noise_ratio,
            "effect": self.effect,
            "params": dict(self.params) if self.params is not None else None,
        }


@dataclass(frozen=True)
class MonitorReplay:
    """Every window's verdict over a run, the window and hop (s) and the excited lines."""

    windows: tuple[WindowVerdict, ...]
    window_s: float
    hop_s: float
    lines: ExcitedLines
    fs: float

    def to_json(self) -> dict[str, object]:
        """{"windows": [...]}."""
        return {"windows": [w.to_json() for w in self.windows]}

    def changes(self) -> list[float]:
        """The start (s) of each window whose verdict differs from the window before."""
        w = self.windows
        return [b.start_s for a, b in zip(w, w[1:]) if a.fits != b.fits]


def window_measurement(
    s: ServoSeries, lines: ExcitedLines, first: int, periods: int
) -> Measurement:
    """The multisine measurement of `periods` whole periods from frame `first` (a period
    start): both paths' BLA at the lines, missing frames filled (filled_window); with the
    reference recorded, a window where it is not the excitation alone is left out
    (check_periodic)."""
    n = periods * lines.period
    sl = slice(first, first + n)
    if s.reference is not None:
        check_periodic(np.asarray(s.reference[sl], float), lines.period)
    e, c, u = filled_window(*(np.asarray(x[sl], float) for x in (s.encoder, s.centroid, s.command)))
    layout = multisine.Layout(lines.period, lines.lines, lines.detection, periods, (0,))
    camera, motor = multisine.bla(e, c, layout, s.fs), multisine.bla(u, e, layout, s.fs)
    for path in (camera, motor):
        if not np.all(np.isfinite(path.frf)) or not np.all(path.sd_noise > 0):
            raise AnalysisError("a line carries no excitation in this window")
    return Measurement(
        s.fs,
        0,
        multisine.points(camera, layout),
        multisine.points(motor, layout),
        "multisine",
        e,
        c,
        u,
        [Segment(s.fs / lines.period, (0, n))],
        [],
        {"camera": camera.nonlinearity(), "motor": motor.nonlinearity()},
        layout,
        {"camera": camera, "motor": motor},
    )


def check_periodic(reference: np.ndarray, period: int) -> None:
    """AnalysisError unless the reference repeats every `period` frames over the window
    (NaN frames aside): a step of the reference (an operator moving the target) is not the
    excitation, and its response would count as noise."""
    d = reference[period:] - reference[:-period]
    d = d[np.isfinite(d)]
    scale = float(np.nanmax(np.abs(reference - np.nanmean(reference)))) if d.size else 0.0
    if d.size and float(np.max(np.abs(d))) > 1e-6 * max(scale, 1.0):
        raise AnalysisError("the reference stepped in this window (not the excitation alone)")


def filled_window(
    encoder: np.ndarray, centroid: np.ndarray, command: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A window's frames with those the loop lost filled in: the centroid and the encoder by
    a cubic spline through the others, the command held where the centroid is missing too
    (the frame never reached the controller: the actuator held its command). AnalysisError
    when more than MAX_FILLED of a role's frames are missing, a role's first or last frame
    is, or a command is missing whose centroid came (it was sent, and what the actuator
    applied is unknown)."""
    seen = np.isfinite(centroid)
    out = []
    for role, x in (("encoder", encoder), ("centroid", centroid), ("command", command)):
        gaps = ~np.isfinite(x)
        if not gaps.any():
            out.append(x)
            continue
        if gaps.sum() > MAX_FILLED * x.size or gaps[0] or gaps[-1]:
            raise AnalysisError(f"too many {role} frames missing in this window")
        idx = np.arange(x.size)
        if role != "command":
            out.append(np.asarray(CubicSpline(idx[~gaps], x[~gaps])(idx)))
        elif np.any(gaps & seen):
            raise AnalysisError(
                "a command missing whose centroid came: what was applied is unknown"
            )
        else:
            out.append(_held(x))
    return out[0], out[1], out[2]


def judge(m: Measurement, model: LoopModel) -> tuple[bool, float, float]:
    """(fits, noise_ratio, threshold) of the model on a measurement, as the diagnosis scores
    the model as given (no fitted parameter; K_I and K_M calibrated)."""
    score = Scoring(m)
    fit = score.fit(model.with_frame_rate(m.fs))
    dof = score.dof(0)
    threshold = float(chi2_dist.isf(P_EXPLAINED, dof)) / dof
    return bool(score.explained(fit, 0)), float(score.noise_ratio(fit, 0)), threshold


class WindowJudge:
    """The verdict on successive windows of a run against one model, naming the effect of a
    window that does not fit. After windows that fitted, the first that does not (F) holds
    the change or follows it: the change is before F's end, so a window starting before it
    may hold the physics before the change and is flagged, not diagnosed (its effect None);
    the first window from F's end on names it. (The first window after the last fitting one
    is not enough: with windows left out or skipped, it can still hold the change.) When no
    window has fitted yet, the model never fitted and every window is diagnosed. The search
    (seconds a window) runs again on a window that overlaps the last diagnosed one only when
    the model that diagnosis found does not fit it."""

    def __init__(self, model: LoopModel, name_effects: bool = True) -> None:
        self.model = model
        self.name_effects = name_effects
        self.last: DiagnosisResult | None = None
        self.last_end = 0  # the frame after the last diagnosed window
        self.fitted = False  # a window has fitted
        self.change_by: int | None = None  # the end of F, while the windows do not fit

    def _change_by(self, end: int) -> int:
        """The frame by which the change happened: the end of the first window not fitting."""
        if self.change_by is None:
            self.change_by = end
        return self.change_by

    def verdict(self, m: Measurement, first: int, frames: int) -> WindowVerdict:
        """The verdict on measurement `m` of frames [first, first + frames) at m.fs."""
        fits, ratio, threshold = judge(m, self.model)
        effect, params, note = None, None, ""
        uncertainty: dict[str, float | None] | None = None
        if fits:
            self.fitted, self.change_by = True, None
        elif self.fitted and first < self._change_by(first + frames):
            note = NOT_YET
        elif self.name_effects:
            last = self.last
            if last is None or first >= self.last_end or not judge(m, last.improved)[0]:
                self.last, self.last_end = diagnose(m, self.model), first + frames
            assert self.last is not None
            if self.last.candidates:
                best = self.last.candidates[0]
                effect, params = best.effect, dict(best.params)
                uncertainty = dict(best.uncertainty)
            else:
                note = "no effect of the catalogue explains it"
        return WindowVerdict(
            first / m.fs,
            (first + frames) / m.fs,
            fits,
            ratio,
            threshold,
            effect,
            params,
            self.last if effect is not None else None,
            note,
            uncertainty,
        )


def window_periods(window_s: float, fs: float, lines: ExcitedLines) -> int:
    """Whole periods in a window of `window_s` (AnalysisError below 2)."""
    periods = int(math.floor(window_s * fs / lines.period + 0.01))  # fs measured: 2e-5 off
    if periods < 2:
        raise AnalysisError(
            f"a window of {window_s:g} s holds fewer than 2 periods of {lines.period / fs:g} s"
        )
    return periods


def monitor(
    s: ServoSeries,
    model: LoopModel,
    window_s: float = DEFAULT_WINDOW_S,
    hop_s: float | None = None,
    lines: ExcitedLines | None = None,
    name_effects: bool = True,
    progress: Callable[[WindowVerdict], None] | None = None,
) -> MonitorReplay:
    """The verdict of every window of `window_s` (at least 2 periods) moved by `hop_s`
    (default one period) over the run, after TRANSIENT_PERIODS periods; the lines found from
    the reference when not given. Frames the loop lost are filled in (filled_window), windows
    with too many left out; with
    `name_effects` False no window is diagnosed."""
    if lines is None:
        if s.reference is None:
            raise AnalysisError("no reference recorded: give the excitation's lines")
        lines = find_lines(s.reference)
    n = lines.period
    periods = window_periods(window_s, s.fs, lines)
    hop = max(1, int(round((hop_s if hop_s is not None else n / s.fs) * s.fs / n)))
    judge_ = WindowJudge(model.with_frame_rate(s.fs), name_effects)
    out = []
    first = lines.start + TRANSIENT_PERIODS * n  # the loop's response becomes periodic
    while first + periods * n <= s.frames:
        try:
            m = window_measurement(s, lines, first, periods)
        except AnalysisError:
            first += hop * n
            continue
        verdict = judge_.verdict(m, first, periods * n)
        out.append(verdict)
        if progress is not None:
            progress(verdict)
        first += hop * n
    return MonitorReplay(tuple(out), periods * n / s.fs, hop * n / s.fs, lines, s.fs)
