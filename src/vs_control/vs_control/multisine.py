"""Random-phase odd multisines for the closed-loop identification (Pintelon and Schoukens,
"System Identification: A Frequency Domain Approach", ch. 3; FdiTools' conventions).

One period holds N = fs / f0 frames. The excited lines are odd multiples k f0 in the band; in
each group of `group` consecutive odd lines one, chosen at random, is left out (a detection
line: odd nonlinear distortion shows there); even lines are never excited (even distortion
shows there). Each realisation has new random phases, its crest factor lowered by clipping
iterations, and is scaled to its peak `amplitude` (the loop's units: rad for the encoder loop's
reference). A realisation is `transient` frames (the period's tail, so the record is periodic
from its start) followed by `periods` measured periods. Everything follows from `seed`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from vs_model.errors import ModelError

CLIP_ITERATIONS = 60
CLIP_LEVEL = 0.85  # clip at this fraction of the peak at each iteration


@dataclass(frozen=True)
class Multisine:
    """The plan of a multisine experiment: period, lines, amplitude, periods, realisations."""

    fs: float
    period: int  # N, frames per period
    lines: tuple[int, ...]  # excited DFT bins (odd), f = k fs / N
    detection: tuple[int, ...]  # odd bins in the band left out
    amplitude: float  # peak of each realisation, loop units
    periods: int  # measured periods per realisation
    realisations: int
    transient: int  # frames before the measured periods of each realisation
    seed: int = 0

    def __post_init__(self) -> None:
        if self.period < 8 or not self.lines:
            raise ModelError("a multisine needs a period of at least 8 frames and a line")
        if any(k % 2 == 0 or not 0 < k < self.period // 2 for k in self.lines):
            raise ModelError("multisine lines must be odd bins below the Nyquist frequency")
        if self.periods < 2 or self.realisations < 1 or self.transient < 0:
            raise ModelError("a multisine needs at least 2 periods and a realisation")
        if not self.amplitude > 0:
            raise ModelError("the multisine amplitude must be > 0")

    @property
    def f0(self) -> float:
        """The frequency resolution, Hz."""
        return self.fs / self.period

    @property
    def f_hz(self) -> np.ndarray:
        """The excited frequencies, Hz."""
        return np.asarray(self.lines) * self.f0

    @property
    def realisation_frames(self) -> int:
        return self.transient + self.periods * self.period

    @property
    def frames(self) -> int:
        """Frames of the whole experiment."""
        return self.realisations * self.realisation_frames

    @cached_property
    def one_periods(self) -> tuple[np.ndarray, ...]:
        """One period of each realisation."""
        rng = np.random.default_rng(self.seed)
        return tuple(self._period(rng) for _ in range(self.realisations))

    def _period(self, rng: np.random.Generator) -> np.ndarray:
        """One period with random phases, its crest factor lowered by clipping, scaled."""
        lines = np.asarray(self.lines)
        phases = rng.uniform(0.0, 2.0 * math.pi, lines.size)
        best, best_crest = None, math.inf
        for _ in range(CLIP_ITERATIONS):
            spectrum = np.zeros(self.period // 2 + 1, complex)
            spectrum[lines] = np.exp(1j * phases)
            x = np.fft.irfft(spectrum, self.period)
            crest = float(np.max(np.abs(x)) / np.sqrt(np.mean(x**2)))
            if crest < best_crest:
                best, best_crest = x, crest
            peak = CLIP_LEVEL * np.max(np.abs(x))
            phases = np.angle(np.fft.rfft(np.clip(x, -peak, peak))[lines])
        assert best is not None
        return best * (self.amplitude / np.max(np.abs(best)))

    def crest_factors(self) -> list[float]:
        """Peak over rms of each realisation."""
        return [float(np.max(np.abs(x)) / np.sqrt(np.mean(x**2))) for x in self.one_periods]

    def reference(self) -> np.ndarray:
        """The whole excitation: each realisation's transient, then its measured periods."""
        parts = []
        for x in self.one_periods:
            parts.append(x[self.period - self.transient :] if self.transient else x[:0])
            parts.append(np.tile(x, self.periods))
        return np.concatenate(parts)

    def metadata(self) -> dict[str, object]:
        """What a bag records so the analysis need not guess (JSON-able)."""
        return {
            "signal": "multisine",
            "frame_rate": self.fs,
            "period_frames": self.period,
            "lines": list(self.lines),
            "detection_lines": list(self.detection),
            "periods": self.periods,
            "realisations": self.realisations,
            "transient_frames": self.transient,
            "amplitude": self.amplitude,
        }


def odd_multisine(
    fs: float,
    f_min: float,
    f_max: float,
    amplitude: float,
    periods: int = 2,
    realisations: int = 2,
    transient: int | None = None,
    group: int = 4,
    seed: int = 0,
) -> Multisine:
    """A random-phase odd multisine on [f_min, f_max] Hz: resolution f0 = f_min (one period
    of N = round(fs / f_min) frames), odd lines k f0 in the band with one in each `group`
    left out at random (never the first line; none when group is 0), `transient` frames
    (default N // 5) before each realisation's `periods` measured periods."""
    if not 0 < f_min <= f_max < fs / 2:
        raise ModelError(f"the band must lie in (0, fs/2): got {f_min:g} to {f_max:g} Hz")
    period = int(round(fs / f_min))
    odd = [k for k in range(1, period // 2, 2) if k * fs / period <= f_max * (1 + 1e-9)]
    rng = np.random.default_rng(seed + 7919)  # the detection lines: their own stream
    detection = []
    if group > 1:
        for start in range(0, len(odd), group):
            chunk = odd[start : start + group]
            if len(chunk) == group:  # a line of each full group, never the band's first
                first = 1 if start == 0 else 0
                detection.append(chunk[first + int(rng.integers(group - first))])
    lines = tuple(k for k in odd if k not in detection)
    return Multisine(
        fs,
        period,
        lines,
        tuple(detection),
        amplitude,
        periods,
        realisations,
        period // 5 if transient is None else transient,
        seed,
    )
