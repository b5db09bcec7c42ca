"""How well a model fits one recorded identification: chi2, its degrees of freedom, and the
verdict in the units of the recording's own noise (the diagnosis' scoring; vs_analysis.search
is the search over effects built on it).

    chi2 = sum over points of (ln|H_meas / H_model| / s_g)^2 + (arg(H_meas / H_model) / s_p)^2

where s_g, s_p combine the period-to-period scatter, the white-noise sd from the fit residuals
and a floor for the estimator's own resolution (FLOOR_DB, FLOOR_DEG, measured on simulated runs
whose model is exactly known). Unless the gains are fixed, each path's gain scale (K_I, K_M) is a
free nuisance parameter. A model is `explained` when chi2, in the units of what the
recording's noise gives (vs_analysis.noise), is what chi2(dof) gives with p > P_EXPLAINED.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.stats import chi2 as chi2_dist

from vs_model.loop import LoopModel

from .compare import Measurement, relative_error
from .frequency import Point
from .noise import NoiseCalibration, calibrate
from .predict import Prediction, predict

FLOOR_DB = 0.02  # estimator resolution, dB (see module docstring)
FLOOR_DEG = 0.15  # estimator resolution, deg
FLOOR_HARMONIC = 0.003  # harmonic amplitude resolution, fraction of the fundamental
P_EXPLAINED = 1e-3


@dataclass(frozen=True)
class PathData:
    """One path's measurement: frequencies, complex responses and their sds (ln gain, rad)."""

    name: str
    f: np.ndarray
    h: np.ndarray
    sd_gain: np.ndarray
    sd_phase: np.ndarray
    amplitude: np.ndarray
    harmonics: np.ndarray  # measured |2f|, |3f| of the output relative to f, (points, 2)
    sd_harmonic: np.ndarray

    @staticmethod
    def of(name: str, points: list[Point]) -> PathData:
        g = np.array([p.gain_sd_db for p in points]) / (20 / math.log(10))
        ph = np.radians([p.phase_sd_deg for p in points])
        nz = np.array([p.noise_rel for p in points])
        fg, fp = FLOOR_DB / (20 / math.log(10)), math.radians(FLOOR_DEG)
        clean: Callable[[np.ndarray], np.ndarray] = lambda a: np.where(np.isfinite(a), a, 0.0)  # noqa: E731
        return PathData(
            name,
            np.array([p.f_hz for p in points]),
            np.array([p.h for p in points]),
            np.sqrt(clean(g) ** 2 + clean(nz) ** 2 + fg**2),
            np.sqrt(clean(ph) ** 2 + clean(nz) ** 2 + fp**2),
            np.array([p.input_amplitude for p in points]),
            np.array([(p.harmonic2, p.harmonic3) for p in points]).reshape(-1, 2),
            np.sqrt(clean(nz) ** 2 + FLOOR_HARMONIC**2),
        )


@dataclass
class Fit:
    """A model's misfit: chi2, residual count, per-path chi2 and the gain scales used."""

    chi2: float
    n: int
    path_chi2: dict[str, float]
    scale: dict[str, float]
    residuals: dict[str, np.ndarray]  # complex ln(H_meas / (scale H_model)) per point
    prediction: Prediction | None = None


def path_fit(
    d: PathData, model_h: np.ndarray, calibrate: bool, harmonics: np.ndarray | None = None
) -> tuple[float, float, np.ndarray]:
    """One path's chi2, its gain scale (1 unless `calibrate`) and its complex residuals."""
    ok = np.isfinite(model_h) & (np.abs(model_h) > 0)
    r = np.full(d.h.size, np.nan + 0j)
    r[ok] = np.log(d.h[ok] / model_h[ok])
    r = np.where(ok, r.real + 1j * np.angle(np.exp(1j * r.imag)), r)
    w = 1.0 / d.sd_gain**2
    shift = float(np.sum(w[ok] * r.real[ok]) / np.sum(w[ok])) if calibrate and ok.any() else 0.0
    r = r - shift
    c2 = float(np.sum((r.real[ok] / d.sd_gain[ok]) ** 2 + (r.imag[ok] / d.sd_phase[ok]) ** 2))
    c2 += 1e6 * np.count_nonzero(~ok)  # a model that cannot predict a point is rejected
    if harmonics is not None:  # the harmonics' amplitudes: each |.|^2 / sd^2 counts 2 dof
        dh = np.nan_to_num(d.harmonics - harmonics, nan=1.0)
        c2 += float(np.sum((dh / d.sd_harmonic[:, None]) ** 2))
    return c2, math.exp(shift), r


class Scoring:
    """The data of one recorded identification and how well a model fits it."""

    def __init__(self, m: Measurement, fixed_gains: bool = False) -> None:
        self.m = m
        self.calibrate = not fixed_gains
        self.paths = {
            "camera": PathData.of("camera", m.camera),
            "motor": PathData.of("motor", m.motor),
        }
        self.period = 1.0 / m.fs
        cmd = m.command[np.isfinite(m.command)]
        self.command_peak = float(np.max(np.abs(cmd))) if cmd.size else 1.0
        self.n = 6 * sum(p.f.size for p in self.paths.values())  # gain, phase, 2 x 2 harmonics
        self.nuisance = 2 if self.calibrate else 0

    def points(self, path: str) -> list[Point]:
        """The measured points of a path."""
        return self.m.camera if path == "camera" else self.m.motor

    def predict(self, model: LoopModel) -> Prediction:
        """The model's responses at the measured points."""
        m = self.m
        return predict(
            model,
            m.fs,
            m.camera,
            m.motor,
            (m.encoder, m.centroid, m.command, m.segments),
            m.layout,
        )

    def fit(self, model: LoopModel) -> Fit:
        """The model's misfit on both paths."""
        pred = self.predict(model)
        out = Fit(0.0, self.n, {}, {}, {}, pred)
        for name, h, harm in (
            ("camera", pred.camera, pred.camera_harmonics),
            ("motor", pred.motor, pred.motor_harmonics),
        ):
            c2, scale, r = path_fit(self.paths[name], h, self.calibrate, harm)
            out.chi2 += c2
            out.path_chi2[name], out.scale[name], out.residuals[name] = c2, scale, r
        return out

    def dof(self, k: int) -> int:
        """Degrees of freedom with k fitted parameters (and the gain scales)."""
        return max(self.n - self.nuisance - k, 1)

    def bic(self, fit: Fit, k: int) -> float:
        """BIC = chi2 + k ln n."""
        return fit.chi2 + k * math.log(self.n)

    def chi2_per_dof(self, fit: Fit, k: int) -> float:
        """chi2 / dof in the sds' own units."""
        return fit.chi2 / self.dof(k)

    def overdispersion(self, fit: Fit, k: int) -> float:
        """c = max(1, chi2 / dof): how much worse than noise the fit is. BIC differences are
        divided by it (quasi-likelihood), so a misfit model does not make small
        improvements look significant."""
        return max(1.0, fit.chi2 / self.dof(k))

    def explained(self, fit: Fit, k: int) -> bool:
        """Whether the misfit is what the recording's noise gives (p > P_EXPLAINED)."""
        return self.p_value(fit, k) > P_EXPLAINED

    def p_value(self, fit: Fit, k: int) -> float:
        """P(chi2 >= the fit's chi2) for noise alone, in the bootstrap's units."""
        return float(chi2_dist.sf(self.calibrated_chi2(fit), self.dof(k)))

    def noise_ratio(self, fit: Fit, k: int) -> float:
        """The fit's chi2 per dof over what the recording's noise gives (1: noise)."""
        return self.calibrated_chi2(fit) / self.dof(k)

    def path_dof(self, points: int) -> int:
        """Degrees of freedom of one path's chi2 over `points` points (its gain scale fitted
        unless the gains are fixed)."""
        return max(6 * points - (1 if self.calibrate else 0), 1)

    def path_explained(self, fit: Fit, path: str) -> bool:
        """Whether one path's misfit is what the recording's noise gives there."""
        c2 = fit.path_chi2[path] / self.noise_scale(path)
        return float(chi2_dist.sf(c2, self.path_dof(self.paths[path].f.size))) > P_EXPLAINED

    def noise_scale(self, path: str) -> float:
        """chi2 per dof that noise gives on a path (noise-free data: any misfit is not noise)."""
        return max(self.noise.scale[path], 1e-9)

    def calibrated_chi2(self, fit: Fit) -> float:
        """chi2 in the units of the recording's noise: each path's over its bootstrap scale."""
        return sum(c2 / self.noise_scale(p) for p, c2 in fit.path_chi2.items())

    @cached_property
    def noise(self) -> NoiseCalibration:
        """The bootstrap of the recording's own noise (computed once)."""
        m = self.m
        if m.layout is not None:  # the sds are the realisations' scatter: noise and distortion
            return NoiseCalibration({"camera": 1.0, "motor": 1.0}, 0, {"camera": (), "motor": ()})
        paths = {"camera": (m.encoder, m.centroid), "motor": (m.command, m.encoder)}
        return calibrate(m.fs, paths, m.segments, self._noise_chi2)

    def _noise_chi2(
        self, name: str, measured: list[Point], truth: list[Point]
    ) -> tuple[float, int]:
        """chi2 and dof of a path's replicate points against the noise-free ones, as `fit`
        computes them (same sds, same gain calibration, the harmonics included)."""
        by = {p.start: p for p in truth}
        pts = [p for p in measured if p.start in by]
        if not pts:
            return 0.0, 0
        h = np.array([by[p.start].h for p in pts])
        harm = np.array([(by[p.start].harmonic2, by[p.start].harmonic3) for p in pts])
        c2 = path_fit(PathData.of(name, pts), h, self.calibrate, harm)[0]
        return c2, self.path_dof(len(pts))

    def error(self, model: LoopModel, pred: Prediction | None = None) -> dict[str, float]:
        """The compare error figure of both paths (compare.relative_error)."""
        pred = pred or self.predict(model)
        return {
            name: relative_error(self.paths[name].h, h, not self.calibrate)[0]
            for name, h in (("camera", pred.camera), ("motor", pred.motor))
        }
