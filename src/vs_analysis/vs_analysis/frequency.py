"""Frequency responses from recorded stepped sines, segmented from the data itself.

1. The frame grid: frame k = round(stamp * fs), fs estimated from the stamps; missing frames
   stay missing (NaN; reported as drops, never interpolated).
2. Segments: upward zero crossings (with hysteresis at a third of the local amplitude) of the
   excitation (the /ident/reference when recorded, else the encoder) give one period each;
   consecutive periods of equal length (within 2 %) form a segment of one frequency.
3. Each segment: the first `settle_periods` periods are dropped; on every remaining period the
   input and output phasors at f are fitted (least squares, vs_model.sine), their ratio gives
   one estimate (blocks of whole periods when a segment has more than MAX_BLOCKS); the
   joint fit over the segment is the measurement, the block-to-block scatter its uncertainty.
   Coherence: the share of the output's variance the sinusoid at f explains. Harmonics: the
   output's 2f and 3f amplitudes relative to f (even ones point at asymmetry, odd ones at
   symmetric nonlinearity such as a dead zone or saturation).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, TypeVar

import numpy as np

from vs_model.sine import Basis, factor, fit, phasor

MAX_BLOCKS = 24  # estimates per segment for the scatter (long recordings group periods)


class AnalysisError(ValueError):
    """The data cannot give a frequency response (says what to do)."""


def stamp_rate(stamps: np.ndarray) -> float:
    """The rate (Hz) of a stream: one over the median step between its distinct stamps (NaN
    with fewer than two)."""
    dt = np.diff(np.unique(stamps))
    return 1.0 / float(np.median(dt)) if dt.size else math.nan


@dataclass(frozen=True)
class Grid:
    """Signals on the frame grid (NaN where a frame is missing)."""

    fs: float
    k0: int
    drops: int

    @staticmethod
    def from_stamps(stamps: np.ndarray) -> Grid:
        if stamps.size < 10:
            raise AnalysisError(f"only {stamps.size} samples: record a longer run")
        rate = stamp_rate(stamps)
        if not rate > 0:
            raise AnalysisError("the stamps do not advance: is the clock running?")
        fs = float(f"{rate:.9g}")  # stamps carry ns: 9 digits
        k = np.round(stamps * fs).astype(np.int64)
        drops = int((k.max() - k.min() + 1) - np.unique(k).size)
        return Grid(fs, int(k.min()), drops)

    def place(self, stamps: np.ndarray, values: np.ndarray, n: int) -> np.ndarray:
        """Values at their frames (the last one wins if a frame repeats)."""
        out = np.full(n, np.nan)
        k = np.round(stamps * self.fs).astype(np.int64) - self.k0
        ok = (k >= 0) & (k < n)
        out[k[ok]] = values[ok]
        return out


@dataclass(frozen=True)
class Segment:
    """Samples [start, stop) excited at f_hz, with its whole periods' boundaries."""

    f_hz: float
    crossings: tuple[int, ...]


def segments(
    x: np.ndarray, fs: float, min_periods: int = 4, tolerance: float = 0.02
) -> list[Segment]:
    """Constant-frequency runs of a stepped sine, found from its zero crossings; periods
    within `tolerance` (relative) of a run's first period belong to it."""
    x = np.asarray(x, dtype=float)
    ok = np.isfinite(x)
    if np.count_nonzero(ok) < 10:
        raise AnalysisError("no excitation signal in the bag")
    xf = np.where(ok, x, np.interp(np.arange(x.size), np.flatnonzero(ok), x[ok]))
    win = max(int(fs * 0.05), 5)
    centre = np.median(xf)
    y = xf - centre
    amp = np.sqrt(np.convolve(y**2, np.ones(4 * win) / (4 * win), mode="same")) * math.sqrt(2)
    level = amp / 3.0
    crossings, armed = [], False
    for i in range(1, y.size):
        if y[i] < -level[i]:
            armed = True
        elif armed and y[i - 1] < 0.0 <= y[i]:
            frac = -y[i - 1] / (y[i] - y[i - 1]) if y[i] != y[i - 1] else 0.0
            crossings.append(i - 1 + frac)
            armed = False
    if len(crossings) < min_periods + 1:
        raise AnalysisError(
            "no sinusoidal excitation found: record `vs launch ident` (stepped"
            " sines), or give the excitation topic"
        )
    periods = np.diff(crossings)
    out, run = [], [0]
    for i in range(1, periods.size):
        if abs(periods[i] - periods[run[0]]) <= tolerance * periods[run[0]]:
            run.append(i)
        else:
            if len(run) >= min_periods:
                out.append(run)
            run = [i]
    if len(run) >= min_periods:
        out.append(run)
    result = []
    for r in out:
        cross = [crossings[i] for i in r] + [crossings[r[-1] + 1]]
        f = fs / float(np.median(np.diff(cross)))  # the median period: robust to the ends
        result.append(Segment(float(f), tuple(int(round(c)) for c in cross)))
    if not result:
        raise AnalysisError("no run of at least 4 equal periods: is the excitation a stepped sine?")
    return result


@dataclass(frozen=True)
class Point:
    """One excited frequency: the ratio out/in with its uncertainty and quality."""

    f_hz: float
    h: complex
    gain_sd_db: float
    phase_sd_deg: float
    periods: int
    coherence: float
    harmonic2: float
    harmonic3: float
    input_amplitude: float
    noise_rel: float = 0.0  # relative sd of h from the fits' residuals (white-noise estimate)
    start: int = 0  # first sample of its segment (identifies the segment)
    input_harmonic2: float = 0.0  # the input's |2f| / |f|
    input_harmonic3: float = 0.0

    @property
    def gain_db(self) -> float:
        return 20.0 * math.log10(abs(self.h))

    @property
    def phase_deg(self) -> float:
        return math.degrees(math.atan2(self.h.imag, self.h.real))


def _harmonics(x: np.ndarray, f: float, fs: float, k0: int) -> tuple[complex, float, float]:
    """Fundamental phasor and |2f|, |3f| amplitudes, fitted jointly (no leakage between them)."""
    k = np.arange(x.size) + k0
    ok = np.isfinite(x)
    if np.count_nonzero(ok) < 8:
        raise ValueError("too few samples")
    kk = k[ok]
    names = [n for n in (1, 2, 3) if n * f < fs / 2]

    def basis() -> np.ndarray:
        cols = [np.ones(kk.size), kk - kk.mean()]
        for n in names:
            w = 2 * np.pi * n * f / fs
            cols += [np.cos(w * kk), -np.sin(w * kk)]
        return np.column_stack(cols)

    coef = fit("harmonics", x[ok], kk, f, fs, basis)
    amp = {n: complex(coef[2 + 2 * i], coef[3 + 2 * i]) for i, n in enumerate(names)}
    return amp[1], abs(amp.get(2, 0.0)), abs(amp.get(3, 0.0))


V = TypeVar("V")


class ByIdentity(Generic[V]):
    """Results computed from arrays that are never changed (a recording's measured series),
    kept for the last `size` (array, key) pairs, found by the array's identity: a diagnosis
    predicts hundreds of models from the same measured arrays."""

    def __init__(self, size: int) -> None:
        self.size = size
        self.items: OrderedDict[tuple[object, ...], tuple[np.ndarray, V]] = OrderedDict()

    def get(self, x: np.ndarray, key: tuple[object, ...], compute: Callable[[], V]) -> V:
        k = (id(x), *key)
        hit = self.items.get(k)
        if hit is not None and hit[0] is x:
            self.items.move_to_end(k)
            return hit[1]
        value = compute()
        self.items[k] = (x, value)
        if len(self.items) > self.size:
            self.items.popitem(last=False)
        return value


_INPUTS: ByIdentity[tuple[complex, float, float]] = ByIdentity(4096)


def _input_harmonics(
    x: np.ndarray, a: int, b: int, f: float, fs: float
) -> tuple[complex, float, float]:
    """_harmonics of x[a:b], kept while x is among the last inputs (ByIdentity)."""
    return _INPUTS.get(x, (a, b, f, fs), lambda: _harmonics(x[a:b], f, fs, a))


def _unit_phasors(kk: np.ndarray, f: float, fs: float) -> Basis:
    """The basis exp(j 2 pi f k / fs) at the sample indices kk (made when first needed)."""
    return lambda: np.exp(2j * np.pi * f * kk / fs)


def _phasor_noise(x: np.ndarray, p: complex, f: float, fs: float, k0: int) -> float:
    """Relative sd of the phasor p fitted to x, from the residual after the sinusoid, mean
    and trend (each phasor component has variance 2 sigma^2 / N for white noise)."""
    k = np.arange(x.size) + k0
    ok = np.isfinite(x)
    if np.count_nonzero(ok) < 8 or abs(p) == 0.0:
        return math.inf
    w = 2 * np.pi * f / fs
    kk = k[ok]

    def basis() -> np.ndarray:
        return np.column_stack([np.ones(kk.size), kk, np.cos(w * kk), np.sin(w * kk)])

    q = factor("noise", kk, f, fs, basis, lambda b: np.linalg.qr(b)[0])  # orthonormal
    xo = x[ok]
    resid = xo - q @ (xo @ q)
    dof = max(resid.size - 4, 1)
    sigma = math.sqrt(float(resid @ resid) / dof)
    return sigma * math.sqrt(2.0 / resid.size) / abs(p)


def response(
    inp: np.ndarray,
    out: np.ndarray,
    segs: list[Segment],
    fs: float,
    settle_periods: int = 2,
    uncertainty: bool = True,
) -> list[Point]:
    """out/in at each segment's frequency (see the module docstring). Without `uncertainty`
    (a model's prediction, measured as the data are) the per-block scatter, the coherence and
    the noise estimate are not computed (NaN): the response and harmonics are the same."""
    points = []
    for s in segs:
        c = s.crossings[settle_periods:]
        if len(c) < 3:
            continue
        if len(c) - 1 > MAX_BLOCKS:  # long segments: blocks of whole periods, not each period
            step = math.ceil((len(c) - 1) / MAX_BLOCKS)
            c = c[::step] if (len(c) - 1) % step == 0 else (*c[::step], c[-1])
        ratios = []
        for a, b in zip(c[:-1], c[1:]) if uncertainty else ():
            try:
                ratio = phasor(out[a:b], s.f_hz, fs, a) / phasor(inp[a:b], s.f_hz, fs, a)
            except (ValueError, ZeroDivisionError):
                continue
            if ratio != 0 and np.isfinite(ratio):
                ratios.append(ratio)
        if uncertainty and len(ratios) < 2:
            continue
        a, b = c[0], c[-1]
        try:
            pi, i2, i3 = _input_harmonics(inp, a, b, s.f_hz, fs)
            po, h2, h3 = _harmonics(out[a:b], s.f_hz, fs, a)
        except ValueError:
            continue
        if po == 0 or pi == 0:
            continue  # no motion at f in this segment (e.g. below one encoder count)
        h = complex(po / pi)
        if not uncertainty:
            nan = math.nan
            points.append(
                Point(
                    s.f_hz, h, nan, nan, len(c) - 1, nan, h2 / abs(po), h3 / abs(po), abs(pi),
                    nan, s.crossings[0], i2 / abs(pi), i3 / abs(pi),
                )
            )  # fmt: skip
            continue
        r = np.array(ratios)
        seg = out[a:b]
        kk = np.arange(a, b)
        unit = factor("unit", kk, s.f_hz, fs, _unit_phasors(kk, s.f_hz, fs), lambda e: e)
        fit = np.real(po * unit)
        dev = seg - np.nanmean(seg)
        ok = np.isfinite(dev)
        resid = dev[ok] - (fit[ok] - np.mean(fit[ok]))
        coh = 1.0 - float(np.var(resid) / np.var(dev[ok])) if np.var(dev[ok]) > 0 else 0.0
        noise = math.hypot(
            _phasor_noise(out[a:b], po, s.f_hz, fs, a), _phasor_noise(inp[a:b], pi, s.f_hz, fs, a)
        )
        gains = 20 * np.log10(np.abs(r))
        phases = np.degrees(np.angle(r / h))
        n = r.size
        points.append(
            Point(
                s.f_hz,
                h,
                float(np.std(gains, ddof=1) / math.sqrt(n)),
                float(np.std(phases, ddof=1) / math.sqrt(n)),
                n,
                coh,
                h2 / abs(po),
                h3 / abs(po),
                abs(pi),
                noise,
                s.crossings[0],
                i2 / abs(pi),
                i3 / abs(pi),
            )
        )
    if not points:
        raise AnalysisError("no segment had enough whole periods after settling")
    return points
