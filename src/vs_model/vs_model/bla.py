"""The best linear approximation of a multisine record, with its noise and nonlinear distortion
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

from .errors import ModelError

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
                raise ModelError(f"realisation {r + 1} is cut short: record whole periods")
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
    power: np.ndarray  # the output's power at every bin 0 .. N/2 (mean over realisations)
    noise_power: np.ndarray  # the noise's at every bin, of a realisation's period average

    def nonlinearity(self) -> dict[str, object]:
        """The `nonlinearity` block of `compare --json`; `sd_noise_rel` and `sd_total_rel` are
        the BLA's sd relative to |G| over the lines (rms): from the noise alone, and from the
        realisations (noise and the stochastic nonlinear distortion)."""
        gain = np.abs(self.frf)
        return {
            "sd_noise_rel": float(np.sqrt(np.mean((self.sd_noise / gain) ** 2))),
            "sd_total_rel": float(np.sqrt(np.mean((self.sd_total / gain) ** 2))),
            "excited_db": self.level_excited_db,
            "odd_db": self.level_odd_db,
            "even_db": self.level_even_db,
            "noise_odd_db": self.noise_odd_db,
            "noise_even_db": self.noise_even_db,
            "odd_over_noise": self.odd_ratio,
            "even_over_noise": self.even_ratio,
            "verdict": self.verdict,
        }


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
    """The best linear approximation from u to y and y's nonlinear distortion levels; NaN at
    a line where u has no power (a model whose dead zone swallows the input)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return _bla(u, y, layout, fs)


def _bla(u: np.ndarray, y: np.ndarray, layout: Layout, fs: float) -> PathBLA:
    ub, yb = (np.fft.rfft(layout.blocks(x), axis=2) / layout.period for x in (u, y))
    if not (np.all(np.isfinite(ub)) and np.all(np.isfinite(yb))):
        raise ModelError("frames are missing inside the measured periods: record again")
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
        power,
        noise_var,
    )
