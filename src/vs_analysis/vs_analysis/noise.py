"""What measurement noise alone does to the diagnosis' chi2: a bootstrap of the recording.

The per-point sds of the frequency responses (block-to-block scatter, white-noise estimate and
the estimator's floors, vs_analysis.scoring.PathData) are a noise *model*; how generous it is
depends on the recording (its noise colour, the number of periods, the floors against the
noise). The bootstrap measures it: each path's output is split, segment by segment, into its
fitted deterministic part (mean, trend, the fundamental and the harmonics the estimator fits)
and the residual noise; a replicate adds back a moving-block resampling of the residual (blocks
of a quarter period from random places of the segment, random signs: the noise's colour within
a block kept), and is measured with the same estimator and the same sds. A deterministic
residual (an encoder lattice's sawtooth, harmonics above the third) is resampled as if it were
noise, so the calibration can only overstate the noise: a model it calls unexplained is
unexplained; one it calls explained may still leave a misfit as large as that residual makes.

The chi2 of each replicate against the noise-free measurement of the deterministic part is what
noise alone gives; `scale` = its mean per degree of freedom, for each path (1.0 when the sds are
exact, 0.25 when they are twice the true scatter). A model's chi2, each path's divided by its
`scale`, follows chi2(dof) when the model leaves only noise.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from vs_model.sine import fit

from .frequency import AnalysisError, Point, Segment, response

REPLICATES = 12  # chi2 per dof of REPLICATES runs: scatter sqrt(2 / (dof REPLICATES)), ~4 %
SEED = 20261217  # a diagnosis is repeatable: the same bag gives the same verdict


@dataclass(frozen=True)
class NoiseCalibration:
    """chi2 per degree of freedom that the recording's own noise gives on each path (`scale`),
    from `replicates` bootstrap replicates (`per_replicate`)."""

    scale: dict[str, float]
    replicates: int
    per_replicate: dict[str, tuple[float, ...]]

    def sd(self, path: str) -> float:
        """The scatter of a path's `scale` (the replicates' mean)."""
        r = np.asarray(self.per_replicate[path])
        return float(np.std(r, ddof=1) / math.sqrt(r.size)) if r.size > 1 else math.inf

    def to_json(self) -> dict[str, object]:
        return {
            "chi2_per_dof_of_noise": dict(self.scale),
            "sd": {p: self.sd(p) for p in self.scale},
            "replicates": self.replicates,
        }


def deterministic_part(x: np.ndarray, segs: list[Segment], f_fs: float) -> np.ndarray:
    """x's fitted mean, trend, fundamental and harmonics below Nyquist, segment by segment
    (NaN outside the segments and where x is missing)."""
    out = np.full(x.size, np.nan)
    for s in segs:
        a, b = s.crossings[0], min(s.crossings[-1], x.size)
        kk = np.arange(a, b)
        ok = np.isfinite(x[a:b])
        if np.count_nonzero(ok) < 10:
            continue
        k = kk[ok]
        names = [n for n in range(1, 4) if n * s.f_hz < f_fs / 2]

        def basis(k: np.ndarray = k, f: float = s.f_hz, names: list[int] = names) -> np.ndarray:
            cols = [np.ones(k.size), k - k.mean()]
            for n in names:
                w = 2 * np.pi * n * f / f_fs
                cols += [np.cos(w * k), -np.sin(w * k)]
            return np.column_stack(cols)

        coef = fit("harmonics", x[a:b][ok], k, s.f_hz, f_fs, basis)
        seg = np.full(b - a, np.nan)
        seg[ok] = basis() @ coef
        out[a:b] = seg
    return out


def replicate(
    clean: np.ndarray, resid: np.ndarray, segs: list[Segment], fs: float, rng: np.random.Generator
) -> np.ndarray:
    """clean plus, in each segment, a moving-block resampling of its residual: blocks of a
    quarter period (at least one sample) from random places of the same segment, each with a
    random sign (missing samples stay missing, and are the only ones)."""
    out = clean.copy()
    for s in segs:
        a, b = s.crossings[0], min(s.crossings[-1], clean.size)
        r = np.nan_to_num(resid[a:b])
        n = r.size
        if n < 2:
            continue
        size = min(max(1, round(fs / s.f_hz / 4)), n)
        blocks = -(-n // size)
        starts = rng.integers(0, n - size + 1, blocks)
        signs = rng.choice((-1.0, 1.0), blocks)
        idx = (starts[:, None] + np.arange(size)[None, :]).ravel()[:n]
        out[a:b] = clean[a:b] + np.repeat(signs, size)[:n] * r[idx]
    return out


def calibrate(
    fs: float,
    paths: dict[str, tuple[np.ndarray, np.ndarray]],
    segs: list[Segment],
    chi2: Callable[[str, list[Point], list[Point]], tuple[float, int]],
    replicates: int = REPLICATES,
    seed: int = SEED,
) -> NoiseCalibration:
    """The chi2 per dof that noise gives on each path. `paths` = {name: (input, output)} on the
    frame grid; `chi2(name, measured, truth)` = (chi2, dof) of a replicate's points against the
    noise-free ones, computed as the diagnosis computes it."""
    rng = np.random.default_rng(seed)
    values: dict[str, list[float]] = {name: [] for name in paths}
    for name, (inp, out) in paths.items():
        clean = deterministic_part(out, segs, fs)
        resid = out - clean
        try:
            truth = response(inp, clean, segs, fs)
        except AnalysisError:
            continue  # nothing to calibrate on: the sds' own units (below)
        for _ in range(replicates):
            try:
                measured = response(inp, replicate(clean, resid, segs, fs, rng), segs, fs)
            except AnalysisError:
                continue
            c2, dof = chi2(name, measured, truth)
            if dof > 0:
                values[name].append(c2 / dof)
    return NoiseCalibration(
        # a path no replicate could measure keeps the sds' nominal units (1 per dof)
        {n: float(np.mean(v)) if v else 1.0 for n, v in values.items()},
        replicates,
        {n: tuple(v) for n, v in values.items()},
    )
