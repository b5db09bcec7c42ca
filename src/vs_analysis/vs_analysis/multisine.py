"""Multisine recordings: their layout found from the data, and the best linear approximation
(vs_model.bla) as the frequency module's points."""

from __future__ import annotations

import math

import numpy as np

from vs_model.bla import NEGLIGIBLE_DB, SIGNIFICANCE, Layout, PathBLA
from vs_model.bla import bla as estimate
from vs_model.errors import ModelError

from .frequency import AnalysisError, Point

__all__ = ["NEGLIGIBLE_DB", "SIGNIFICANCE", "Layout", "PathBLA", "bla", "find_layout", "points"]


def bla(u: np.ndarray, y: np.ndarray, layout: Layout, fs: float) -> PathBLA:
    """vs_model.bla.bla, its refusals as AnalysisError."""
    try:
        return estimate(u, y, layout, fs)
    except ModelError as exc:
        raise AnalysisError(str(exc)) from None


def points(path: PathBLA, layout: Layout) -> list[Point]:
    """The BLA at each excited line as the frequency module's points: the sd relative to |H|
    is the noise's (the period-to-period scatter), pooled over the lines, the same at every
    line; `start` is the line's bin. Not the realisations' scatter: a model is measured on
    the same realisations' inputs (vs_analysis.predict), so a model with the rig's
    nonlinearity reproduces their distortion, and one without it is told apart from it (the
    distortion's level is the path's `nonlinearity`)."""
    # pooled over the lines: each line's own sd has few degrees of freedom
    with np.errstate(divide="ignore", invalid="ignore"):  # a model with no response: NaN
        noise_rel = float(np.sqrt(np.mean((path.sd_noise / np.abs(path.frf)) ** 2)))
    out = []
    for k, f, h in zip(layout.lines, path.f_hz, path.frf):
        out.append(
            Point(
                float(f),
                complex(h),
                20.0 * math.log10(1.0 + noise_rel),
                math.degrees(noise_rel),
                layout.periods * len(layout.starts),
                1.0,
                0.0,
                0.0,
                math.nan,
                noise_rel,
                start=int(k),  # identifies the point, as a stepped sine's segment start does
            )
        )
    return out


def find_layout(x: np.ndarray, min_period: int = 8) -> Layout:
    """The layout of a multisine reference recorded without its metadata: the period from the
    autocorrelation, the realisations where the periodicity breaks, the lines from the
    spectrum of a period (excited: above 1e-4 of the strongest line's power; detection: the
    odd lines between them left out). A multisine repeats over most of its record (at least
    70 %), every realisation on the same lines, two or more of them, all odd."""
    x = np.asarray(x, float)
    x = x - np.mean(x)
    n = _period(x, min_period)
    # a frame belongs to a periodic stretch when it repeats one period later
    scale = np.max(np.abs(x))
    same = np.abs(x[n:] - x[:-n]) <= 1e-3 * scale
    starts, periods = _stretches(same, n)
    if periods * n * len(starts) < 0.7 * x.size:
        raise AnalysisError("the excitation repeats over too little of the record: no multisine")
    excited = {_lines(x[s : s + n]) for s in starts}
    if len(excited) > 1:
        raise AnalysisError("the realisations excite different lines: not one multisine")
    lines = excited.pop()
    if len(lines) < 2 or any(k % 2 == 0 for k in lines):
        raise AnalysisError("the excitation is not an odd multisine (even lines excited)")
    detection = tuple(k for k in range(min(lines), max(lines), 2) if k not in lines)
    return Layout(n, lines, detection, periods, starts)


def find_period(x: np.ndarray, min_period: int = 8) -> int:
    """The period (frames) of a zero-mean periodic record, from its autocorrelation."""
    return _period(np.asarray(x, float), min_period)


def _lines(period: np.ndarray) -> tuple[int, ...]:
    """The bins of one period's spectrum above 1e-4 of its strongest line's power."""
    power = np.abs(np.fft.rfft(period)) ** 2
    return tuple(int(k) for k in np.nonzero(power > 1e-4 * power.max())[0] if k > 0)


def _period(x: np.ndarray, min_period: int, tolerance: float = 1e-6) -> int:
    """The shortest lag L >= min_period at which x repeats for at least a quarter of the
    record (realisations change the signal, their transients do not repeat): |x[n + L] -
    x[n]| at most `tolerance` times the peak at the 25th percentile. Lags are tried in
    increasing order among those where the (unbiased) autocorrelation exceeds a tenth of the
    mean square, each first on a sample of positions."""
    size = 1 << int(np.ceil(np.log2(2 * x.size)))
    ac = np.fft.irfft(np.abs(np.fft.rfft(x, size)) ** 2, size)[: x.size // 2 + 1]
    ac /= x.size - np.arange(ac.size)  # a mean over each lag's overlap
    scale = float(np.max(np.abs(x))) if x.size else 0.0
    sample = np.linspace(0, x.size - 1, 512).astype(int)
    for lag in np.nonzero(ac[: ac.size - 1] > 0.1 * ac[0])[0]:
        if lag < min_period:
            continue
        at = sample[sample < x.size - lag]
        if np.quantile(np.abs(x[at + lag] - x[at]), 0.25) > tolerance * scale:
            continue
        if np.quantile(np.abs(x[lag:] - x[:-lag]), 0.25) <= tolerance * scale:
            return int(lag)
    raise AnalysisError("no periodic excitation: record at least two equal periods")


def _stretches(same: np.ndarray, n: int) -> tuple[tuple[int, ...], int]:
    """The start of the measured periods of each periodic stretch (a realisation each: its
    last whole periods) and how many every stretch holds (at least 2)."""
    edges = np.diff(np.r_[0, same.astype(np.int8), 0])
    begins, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
    # frames [b, e + n) repeat: (e + n - b) // n whole periods, the last ones measured
    runs = [(e + n, (e + n - b) // n) for b, e in zip(begins, ends) if e - b >= n]
    if not runs:
        raise AnalysisError("no two consecutive equal periods: is it a multisine?")
    periods = min(p for _, p in runs)
    if periods < 2:
        raise AnalysisError("fewer than two equal periods per realisation: record more")
    return tuple(int(end - periods * n) for end, _ in runs), int(periods)
