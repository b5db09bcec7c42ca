"""Multisine recordings: the best linear approximation with its noise and nonlinear distortion
(Pintelon and Schoukens, "System Identification: A Frequency Domain Approach", ch. 3 and 4;
FdiTools' `time2bla` / `time2nld`).

A recording is M realisations, each a transient then P periods of N frames. Per realisation
and period the DFT gives U(k), Y(k); averaged over the periods, their period-to-period scatter
is the noise; the ratio Y/U per realisation, averaged over the realisations, is the best
linear approximation G_BLA, and its realisation-to-realisation scatter holds the noise and
the stochastic nonlinear distortion together. At the lines nothing excites, the output's
level beyond the noise is nonlinear distortion: odd lines left out for it (detection lines)
show odd distortion, even lines even distortion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats

from .frequency import AnalysisError, Point

SIGNIFICANCE = 1e-3  # a detection-line level above noise at this false-alarm rate is distortion
NEGLIGIBLE_DB = -40.0  # distortion this far below the excited lines' level is not reported


@dataclass(frozen=True)
class Layout:
    """Where the periods lie: realisation r's measured periods start at starts[r] and are
    `periods` times `period` frames long; `lines` excited, `detection` odd lines left out."""

    period: int
    lines: tuple[int, ...]
    detection: tuple[int, ...]
    periods: int
    starts: tuple[int, ...]

    @staticmethod
    def from_metadata(meta: dict[str, Any]) -> Layout:
        """The layout a recording of this project states (vs_control.multisine metadata)."""
        n, p, t = int(meta["period_frames"]), int(meta["periods"]), int(meta["transient_frames"])
        starts = tuple(r * (t + p * n) + t for r in range(int(meta["realisations"])))
        return Layout(n, tuple(meta["lines"]), tuple(meta["detection_lines"]), p, starts)

    @property
    def even(self) -> tuple[int, ...]:
        """The even lines up to the highest excited one."""
        return tuple(range(2, max(self.lines) + 1, 2))

    def blocks(self, x: np.ndarray) -> np.ndarray:
        """x cut into [realisation, period, frame]."""
        out = np.empty((len(self.starts), self.periods, self.period))
        for r, s in enumerate(self.starts):
            seg = x[s : s + self.periods * self.period]
            if seg.size < self.periods * self.period:
                raise AnalysisError(f"realisation {r + 1} is cut short: record whole periods")
            out[r] = seg.reshape(self.periods, self.period)
        return out


@dataclass(frozen=True)
class PathBLA:
    """One path's best linear approximation at the excited lines, its standard deviations
    (noise; noise and nonlinear distortion), and the output's levels (dB) at the excited,
    odd detection and even lines, with the noise level at each."""

    f_hz: np.ndarray
    frf: np.ndarray
    sd_noise: np.ndarray
    sd_total: np.ndarray
    level_excited_db: float
    level_odd_db: float
    level_even_db: float
    noise_odd_db: float
    noise_even_db: float
    odd_ratio: float  # mean power at the odd detection lines over the noise's there
    even_ratio: float
    verdict: str  # linear, odd, even, odd and even

    def nonlinearity(self) -> dict[str, object]:
        """The `nonlinearity` block of `compare --json`."""
        return {
            "excited_db": self.level_excited_db,
            "odd_db": self.level_odd_db,
            "even_db": self.level_even_db,
            "noise_odd_db": self.noise_odd_db,
            "noise_even_db": self.noise_even_db,
            "odd_over_noise": self.odd_ratio,
            "even_over_noise": self.even_ratio,
            "verdict": self.verdict,
        }


def points(path: PathBLA, layout: Layout) -> list[Point]:
    """The BLA at each excited line as the frequency module's points (sd: the noise and the
    nonlinear distortion together, from the realisations)."""
    out = []
    for f, h, sd, noise in zip(path.f_hz, path.frf, path.sd_total, path.sd_noise):
        rel = float(sd / abs(h))
        out.append(
            Point(
                float(f),
                complex(h),
                20.0 * math.log10(1.0 + rel),
                math.degrees(rel),
                layout.periods * len(layout.starts),
                1.0,
                0.0,
                0.0,
                math.nan,
                float(noise / abs(h)),
            )
        )
    return out


def _db(power: float) -> float:
    return 10.0 * math.log10(power) if power > 0 else -math.inf


def _distorted(
    power: np.ndarray, noise_var: np.ndarray, m: int, p: int, excited: float
) -> tuple[float, bool]:
    """Mean power over the mean noise variance at some lines, and whether it is distortion:
    above what noise alone gives at SIGNIFICANCE (an F test: the power from M realisations,
    2 M dof a line; the noise from their period-to-period scatter, 2 M (P - 1) dof a line)
    and not NEGLIGIBLE_DB below the excited lines' power (a deterministic residue such as an
    encoder's counts repeats exactly from period to period, so it passes any noise test)."""
    if power.size == 0 or not np.all(np.isfinite(power)):
        return math.nan, False
    level = float(np.mean(power))
    noise = float(np.mean(noise_var))
    ratio = level / noise if noise > 0 else math.inf
    limit = stats.f.ppf(1.0 - SIGNIFICANCE, 2 * m * power.size, 2 * m * (p - 1) * power.size)
    return ratio, bool(ratio > limit and _db(level) > _db(excited) + NEGLIGIBLE_DB)


def bla(u: np.ndarray, y: np.ndarray, layout: Layout, fs: float) -> PathBLA:
    """The best linear approximation from u to y and y's nonlinear distortion levels."""
    ub, yb = (np.fft.rfft(layout.blocks(x), axis=2) / layout.period for x in (u, y))
    if not (np.all(np.isfinite(ub)) and np.all(np.isfinite(yb))):
        raise AnalysisError("frames are missing inside the measured periods: record again")
    m, p = ub.shape[0], ub.shape[1]
    lines = np.asarray(layout.lines)
    u_mean, y_mean = ub.mean(axis=1), yb.mean(axis=1)  # [realisation, bin]
    # noise variance of one period's spectrum, pooled over realisations (M (P - 1) dof)
    y_var = np.sum(np.abs(yb - y_mean[:, None, :]) ** 2, axis=(0, 1)) / (m * (p - 1))
    g = y_mean[:, lines] / u_mean[:, lines]
    frf = g.mean(axis=0)
    # noise on each realisation's G: the output's noise over the periods, through U
    g_noise_var = y_var[lines] / p / np.mean(np.abs(u_mean[:, lines]) ** 2, axis=0)
    sd_noise = np.sqrt(g_noise_var / m)
    sd_total = (
        np.sqrt(np.sum(np.abs(g - frf) ** 2, axis=0) / (m * (m - 1))) if m > 1 else sd_noise
    )
    power = np.mean(np.abs(y_mean) ** 2, axis=0)  # the output's level a line
    noise_var = y_var / p  # of a realisation's period average
    odd, even = np.asarray(layout.detection, int), np.asarray(layout.even, int)
    excited = float(np.mean(power[lines]))
    odd_ratio, odd_found = _distorted(power[odd], noise_var[odd], m, p, excited)
    even_ratio, even_found = _distorted(power[even], noise_var[even], m, p, excited)
    verdict = {
        (False, False): "linear",
        (True, False): "odd",
        (False, True): "even",
        (True, True): "odd and even",
    }[(odd_found, even_found)]
    return PathBLA(
        lines * fs / layout.period,
        frf,
        sd_noise,
        sd_total,
        _db(excited),
        _db(float(np.mean(power[odd]))) if odd.size else math.nan,
        _db(float(np.mean(power[even]))) if even.size else math.nan,
        _db(float(np.mean(noise_var[odd]))) if odd.size else math.nan,
        _db(float(np.mean(noise_var[even]))) if even.size else math.nan,
        odd_ratio,
        even_ratio,
        verdict,
    )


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
