"""`vs analyze diagnose`: which physical effect is the model missing?

For each effect of the catalogue (vs_model.effects.EFFECTS, user effects included once
registered), the effect is added to the model and its free parameter fitted within the range
the effect itself declares (`fit_bounds`), by weighted least squares on both paths at once:

    chi2 = sum over points of (ln|H_meas / H_model| / s_g)^2 + (arg(H_meas / H_model) / s_p)^2

where s_g, s_p combine the period-to-period scatter, the white-noise sd from the fit residuals
and a floor for the estimator's own resolution (FLOOR_DB, FLOOR_DEG, measured on simulated runs
whose model is exactly known). Unless the gains are fixed, each path's gain scale (K_I, K_M) is a
free nuisance parameter. Candidates are ranked by BIC = chi2 + k ln n (k fitted parameters, n
residuals); a candidate within DELTA_BIC of the best is indistinguishable from it on this data
and is reported with it, with the experiment that would separate them. A model is `explained`
when its chi2 is what measurement noise gives (p > P_EXPLAINED for chi2 with its degrees of
freedom); otherwise the largest remaining misfit is described.

The verdict is calibrated on the recording itself (vs_analysis.noise): a bootstrap of its own
noise, measured with the same estimator and the same sds, gives the chi2 per dof that noise
alone gives on each path (`noise.chi2_per_dof_of_noise`: the sds' floors and their two noise
estimates make it about 0.1 to 0.2, not 1), and a model's chi2 is judged in those units
(`noise_ratio`: how many times what noise gives; `explained` when chi2(dof) gives at least that
with p > P_EXPLAINED). The ranking and BIC keep the sds' own units (generous: fewer spurious
additions). Calibrated, an encoder's lattice is seen (a 2000-count encoder at 0.1 rad: 1.6 to
1.9 times what noise gives with every other effect right), and the search finds
`encoder_quantization` at the counts the readings lie on, as any other missing effect.

Parameter uncertainty: 1 sd from the curvature of chi2 at the optimum, scaled by
sqrt(chi2/dof) when the fit is worse than the noise.

After ranking, the best effect is added and the search repeated (at most MAX_STEPS effects)
while each step lowers the BIC by more than DELTA_BIC. At each step the JOINT_CANDIDATES best
new effects are refitted together with every accepted effect's parameters (bounded Powell from
several starts), so a second effect that needs the first one's parameter to move is found; a
final pass tries removing each accepted effect (the others refitted) and drops it unless the
BIC rises by more than DELTA_BIC. Parameters that trade off on the data (|correlation| above
TRADE_OFF) are reported with the combination that is determined and its sd.

Stand-ins (effects with `stand_in`, `motor_dynamics`): generic shapes for what no named effect
is. One is fitted only on a path the current model leaves unexplained, ranks behind any named
effect within DELTA_BIC of it, is never a named effect's twin, is refitted jointly wherever it
ranks (from a coarse grid over its parameters) unless a named candidate explains its path, and
is said as "no named effect". Camera-path parameters found beside a motor stand-in carry a
caveat: the exposure integrates the motion the motor model predicts within each frame.

A model explained without the encoder's lattice is offered it once more (kept if it lowers
the BIC by more than DELTA_BIC): the bootstrap resamples the lattice's sawtooth as noise.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

import numpy as np
from scipy.optimize import minimize, minimize_scalar
from scipy.stats import chi2 as chi2_dist

from vs_model.effects import EFFECTS, Effect, EncoderQuantization
from vs_model.errors import ModelError
from vs_model.loop import LoopModel

from .compare import Measurement, relative_error
from .frequency import Point
from .noise import NoiseCalibration, calibrate
from .predict import Prediction, has_maps, predict

FLOOR_DB = 0.02  # estimator resolution, dB (see module docstring)
FLOOR_DEG = 0.15  # estimator resolution, deg
FLOOR_HARMONIC = 0.003  # harmonic amplitude resolution, fraction of the fundamental
DELTA_BIC = 10.0  # "very strong" evidence (Kass and Raftery 1995)
P_EXPLAINED = 1e-3
MAX_STEPS = 3
JOINT_CANDIDATES = 3
REVISIT = 4  # an accepted effect is revisited against the effects ranked next to it then
TRADE_OFF = 0.9  # |correlation| of two fitted parameters above which they trade off
# the experiment that tells two effects apart when they trade off (else each effect's own)
SEPARATE_PAIRS = {
    frozenset({"delay", "exposure"}): (
        "excite closer to the Nyquist frequency or record at a higher frame rate: both lag"
        " the phase by the same d + a T/2 (d the delay, a the exposure fraction, T the frame"
        " period), but only the exposure's averaging shapes the gain,"
        " |1 - a/2 + (a/2) exp(-j 2 pi f T)| on the frame-sampled motion, which departs from"
        " eq. (1)'s as f T grows"
    ),
    frozenset({"delay", "motor_lag"}): (
        "a step response: a delay shifts it, a lag rounds it (or the motor path's phase alone:"
        " only the lag is on it)"
    ),
}
GRID = 24  # coarse grid points per parameter before the bounded refinement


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


def _path_fit(
    d: PathData, model_h: np.ndarray, calibrate: bool, harmonics: np.ndarray | None = None
) -> tuple[float, float, np.ndarray]:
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


@dataclass
class Candidate:
    """One effect added to the model and fitted."""

    effect: Effect
    fit: Fit
    k: int
    sd: dict[str, float]
    bic: float
    model: LoopModel
    error_after: dict[str, float] = field(default_factory=dict)
    note: str = ""


class Diagnosis:
    """The data of one recorded identification and the fitting machinery."""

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

    @cached_property
    def lattice_counts(self) -> float | None:
        """The counts per revolution the encoder readings lie on (encoder_counts), once."""
        return encoder_counts(self.m.encoder)

    def predict(self, model: LoopModel) -> Prediction:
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
        pred = self.predict(model)
        out = Fit(0.0, self.n, {}, {}, {}, pred)
        for name, h, harm in (
            ("camera", pred.camera, pred.camera_harmonics),
            ("motor", pred.motor, pred.motor_harmonics),
        ):
            c2, scale, r = _path_fit(self.paths[name], h, self.calibrate, harm)
            out.chi2 += c2
            out.path_chi2[name], out.scale[name], out.residuals[name] = c2, scale, r
        return out

    def dof(self, k: int) -> int:
        return max(self.n - self.nuisance - k, 1)

    def bic(self, fit: Fit, k: int) -> float:
        return fit.chi2 + k * math.log(self.n)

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
        c2 = _path_fit(PathData.of(name, pts), h, self.calibrate, harm)[0]
        return c2, self.path_dof(len(pts))

    def error(self, model: LoopModel, pred: Prediction | None = None) -> dict[str, float]:
        """The compare error figure of both paths (compare.relative_error)."""
        pred = pred or self.predict(model)
        return {
            name: relative_error(self.paths[name].h, h, not self.calibrate)[0]
            for name, h in (("camera", pred.camera), ("motor", pred.motor))
        }

    # Fitting one effect.
    def candidate(self, base: LoopModel, cls: type[Effect]) -> Candidate | None:
        start = base.effect(cls.name)
        proto = start if start is not None else cls()
        if cls is EncoderQuantization:
            counts = self.lattice_counts
            if counts is None:
                return None
            proto = proto.with_values(counts=counts)
        bounds = proto.fit_bounds(self.period, self.command_peak)
        if not bounds:
            model = base.with_effect(proto)
            f = self.fit(model)
            return Candidate(proto, f, 0, {}, self.bic(f, 0), model)
        if len(bounds) > 1:
            return self._candidate_many(base, proto, bounds)
        ((name, (lo, hi)),) = bounds.items()
        param = next(p for p in cls.params if p.name == name)

        def model_at(v: float) -> LoopModel:
            return base.with_effect(proto.with_values(**{name: v}))

        def cost(v: float) -> float:
            try:
                return self.fit(model_at(v)).chi2
            except (ModelError, ValueError, np.linalg.LinAlgError):
                return math.inf

        if param.integer:
            values = np.arange(math.ceil(lo), math.floor(hi) + 1, dtype=float)
            costs = np.array([cost(v) for v in values])
            best = float(values[int(np.argmin(costs))])
            sd = 0.0
        else:
            eps = 1e-6 * (hi - lo)
            lo_ok = lo if (lo > param.low or param.low_inclusive) else lo + eps
            values = np.linspace(lo_ok, hi, GRID)
            costs = np.array([cost(v) for v in values])
            i = int(np.argmin(costs))
            a, b = values[max(i - 1, 0)], values[min(i + 1, GRID - 1)]
            res = minimize_scalar(
                cost, bounds=(a, b), method="bounded", options={"xatol": 1e-6 * (hi - lo)}
            )
            best = float(res.x) if res.fun <= costs[i] else float(values[i])
            sd = self._curvature_sd(cost, best, lo_ok, hi)
        model = model_at(best)
        f = self.fit(model)
        k = 1
        if sd and math.isfinite(sd):
            sd *= math.sqrt(max(1.0, f.chi2 / self.dof(k)))
        return Candidate(_present(model, cls.name), f, k, {name: sd}, self.bic(f, k), model)

    def _candidate_many(
        self, base: LoopModel, proto: Effect, bounds: dict[str, tuple[float, float]]
    ) -> Candidate:
        """Several free parameters: a coarse grid, then bounded Powell; sd from the Hessian."""
        names = list(bounds)
        lo = np.array([bounds[n][0] for n in names])
        hi = np.array([bounds[n][1] for n in names])
        span = hi - lo

        def model_at(x: np.ndarray) -> LoopModel:
            v = lo + np.clip(x, 0.0, 1.0) * span
            return base.with_effect(proto.with_values(**dict(zip(names, map(float, v)))))

        def cost(x: np.ndarray) -> float:
            try:
                return self.fit(model_at(x)).chi2
            except (ModelError, ValueError, np.linalg.LinAlgError):
                return math.inf

        axes = [np.linspace(0.02, 0.98, 6)] * len(names)
        grid = np.array(np.meshgrid(*axes)).reshape(len(names), -1).T
        x0 = min(grid, key=cost)
        res = minimize(
            cost,
            x0,
            method="Powell",
            bounds=[(0.0, 1.0)] * len(names),
            options={"xtol": 1e-5, "ftol": 1e-9},
        )
        x = res.x if res.fun <= cost(x0) else x0
        model = model_at(x)
        f = self.fit(model)
        k = len(names)
        var = np.diag(self.covariance(cost, x, span, f, k))
        sd = {n: float(math.sqrt(v)) if v > 0 else math.inf for n, v in zip(names, var)}
        return Candidate(_present(model, proto.name), f, k, sd, self.bic(f, k), model)

    def covariance(
        self, cost: Callable[[np.ndarray], float], x: np.ndarray, span: np.ndarray, f: Fit, k: int
    ) -> np.ndarray:
        """Covariance of the parameters (in their units) from the Hessian of chi2 at x (x in
        units of `span`), chi2 in noise units (its floors included), inflated by the
        overdispersion."""
        n, h = x.size, 1e-4
        hess = np.zeros((n, n))
        eye = np.eye(n) * h
        with np.errstate(invalid="ignore"):  # a neighbour the model refuses: no covariance
            for i in range(n):
                for j in range(n):
                    ei, ej = eye[i], eye[j]
                    hess[i, j] = (
                        cost(x + ei + ej)
                        - cost(x + ei - ej)
                        - cost(x - ei + ej)
                        + cost(x - ei - ej)
                    ) / (4 * h * h)
        if not np.all(np.isfinite(hess)):
            return np.diag(np.full(n, math.inf))
        try:
            cov = np.linalg.inv(hess / 2.0) * self.overdispersion(f, k)
        except np.linalg.LinAlgError:
            return np.diag(np.full(n, math.inf))
        if not np.all(np.isfinite(cov)):
            return np.diag(np.full(n, math.inf))
        return cov * np.outer(span, span)

    def joint(self, model: LoopModel, names: list[str], k: int, new: str | None = None) -> Joint:
        """Every continuous parameter of the effects `names` in `model` refitted together
        (bounded Powell from the current values and, for the effect `new`, from the middle
        of its range too); k counts all the model's fitted parameters."""
        free = []
        for name in names:
            e = model.effect(name)
            if e is None:
                continue
            for pname, (low, high) in e.fit_bounds(self.period, self.command_peak).items():
                param = next(q for q in type(e).params if q.name == pname)
                if not param.integer and high > low:
                    free.append((name, pname, low, high))
        if not free:
            f = self.fit(model)
            return Joint(model, f, k, [], np.zeros((0, 0)))
        lo = np.array([q[2] for q in free])
        span = np.array([q[3] for q in free]) - lo

        def model_at(x: np.ndarray) -> LoopModel:
            v = lo + np.clip(x, 0.0, 1.0) * span
            out = model
            for (name, pname, _, _), val in zip(free, v):
                e = out.effect(name)
                assert e is not None
                out = out.with_effect(e.with_values(**{pname: float(val)}))
            return out

        def cost(x: np.ndarray) -> float:
            try:
                return self.fit(model_at(x)).chi2
            except (ModelError, ValueError, np.linalg.LinAlgError):
                return math.inf

        now = np.array([_present(model, q[0])[q[1]] for q in free])
        x_now = np.clip((now - lo) / span, 0.0, 1.0)
        starts = [x_now]
        idx = [i for i, q in enumerate(free) if q[0] == new]
        for frac in (0.5,) if new else ():
            x0 = x_now.copy()
            x0[idx] = frac
            starts.append(x0)
        new_effect = model.effect(new) if new else None
        if new_effect is not None and new_effect.stand_in and idx:
            # a generic shape has many local optima beside the others: the best two points of
            # a coarse grid over its own parameters (the others held) start the refit too,
            # and, since what it stands in for was mimicked by the path's other effects before
            # it came, the best two with those effects' parameters at a third of their values
            same_path = [
                i
                for i, q in enumerate(free)
                if q[0] != new and _present(model, q[0]).path == new_effect.path
            ]
            for shrink in (1.0, 1.0 / 3.0) if same_path else (1.0,):
                grid = []
                for point in itertools.product(np.linspace(0.05, 0.95, 5), repeat=len(idx)):
                    x0 = x_now.copy()
                    x0[same_path] *= shrink
                    x0[idx] = point
                    grid.append((cost(x0), x0))
                grid.sort(key=lambda g: g[0])
                starts += [x0 for _, x0 in grid[:2]]
        fev = 40
        if new_effect is not None and new_effect.stand_in:
            fev = 150
        best_x, best_c = x_now, cost(x_now)
        for x0 in starts:
            res = minimize(
                cost,
                x0,
                method="Powell",
                bounds=[(0.0, 1.0)] * len(free),
                options={"xtol": 1e-4, "ftol": 1e-6, "maxfev": fev * len(free)},
            )
            if res.fun < best_c:
                best_x, best_c = np.clip(res.x, 0.0, 1.0), float(res.fun)
        fitted = model_at(best_x)
        f = self.fit(fitted)
        cov = self.covariance(cost, best_x, span, f, k)
        return Joint(fitted, f, k, [(q[0], q[1]) for q in free], cov)

    @staticmethod
    def _curvature_sd(cost: Callable[[float], float], x: float, lo: float, hi: float) -> float:
        h = max(1e-4 * (hi - lo), 1e-12)
        a, b = max(x - h, lo), min(x + h, hi)
        if b - a < 1.5 * h:
            h = (b - a) / 2
            x = (a + b) / 2
        c0, ca, cb = cost(x), cost(x - h), cost(x + h)
        curv = (ca - 2 * c0 + cb) / h**2
        return math.sqrt(2.0 / curv) if curv > 0 else math.inf

    def rank(self, base: LoopModel, only: set[str] | None = None) -> list[Candidate]:
        """Every catalogue effect (or those named in `only`) added to `base` and fitted, best
        first."""
        out: list[Candidate] = []
        base_fit: Fit | None = None
        # named effects first; a stand-in only on a path that the model and every named
        # candidate leave unexplained
        for cls in sorted(EFFECTS.values(), key=lambda cls: cls.stand_in):
            if only is not None and cls.name not in only:
                continue
            if cls.stand_in:
                base_fit = base_fit or self.fit(base)
                fits = [base_fit, *(c.fit for c in out)]
                if any(self.path_explained(f, cls.path) for f in fits):
                    continue
            c = self.candidate(base, cls)
            if c is not None:
                c.error_after = self.error(c.model, c.fit.prediction)
                out.append(c)
        out.sort(key=ranking)
        return out


@dataclass
class Joint:
    """A joint refit: the model, its fit, its fitted-parameter count and the covariance of the
    refitted parameters ((effect, parameter) pairs, in their units)."""

    model: LoopModel
    fit: Fit
    k: int
    params: list[tuple[str, str]]
    cov: np.ndarray

    def trade_offs(self) -> list[dict[str, Any]]:
        """Pairs of parameters whose correlation exceeds TRADE_OFF, with the combination the
        data determines (the best-determined direction) and its sd."""
        out: list[dict[str, Any]] = []
        sd = np.sqrt(np.clip(np.diag(self.cov), 0.0, None))
        for i in range(len(self.params)):
            for j in range(i + 1, len(self.params)):
                if not (sd[i] > 0 and sd[j] > 0 and math.isfinite(sd[i] * sd[j])):
                    continue
                r = float(self.cov[i, j] / (sd[i] * sd[j]))
                if abs(r) < TRADE_OFF:
                    continue
                sub = self.cov[np.ix_([i, j], [i, j])]
                w, v = np.linalg.eigh(sub)
                a, b = v[:, 0] / v[0, 0]  # the combination p_i + (b/a) p_j, best determined
                names = [f"{e}.{p}" for e, p in (self.params[i], self.params[j])]
                values = [_present(self.model, e)[p] for e, p in (self.params[i], self.params[j])]
                out.append(
                    {
                        "parameters": names,
                        "correlation": r,
                        "determined": f"{names[0]} {'+' if b >= 0 else '-'} {abs(b):.4g}"
                        f" x {names[1]}",
                        "value": float(values[0] + b * values[1]),
                        "sd": float(math.sqrt(max(w[0], 0.0)) / abs(v[0, 0])),
                    }
                )
        return out


def encoder_counts(encoder: np.ndarray) -> float | None:
    """Counts per revolution if the encoder readings lie on a lattice, else None.

    A quantised encoder reads only multiples of q = 2 pi / counts: the gaps between its distinct
    readings are whole multiples of the smallest one.
    """
    e = np.unique(encoder[np.isfinite(encoder)])
    if e.size < 3:
        return None
    gaps = np.diff(e)
    q = float(np.min(gaps))
    if q <= 0 or np.max(np.abs(gaps / q - np.round(gaps / q))) > 0.02:
        return None
    counts = 2 * math.pi / q
    return float(round(counts)) if abs(counts - round(counts)) < 0.02 * counts else None


def describe_misfit(path: str, f: np.ndarray, r: np.ndarray, points: list[Point]) -> str:
    """The shape of a path's misfit in words (r: complex ln(H_meas / H_model) per point)."""
    ok = np.isfinite(r)
    if not ok.any():
        return f"{path} path: no usable points"
    f, r = f[ok], r[ok]
    g, p = r.real * 20 / math.log(10), np.degrees(r.imag)
    parts = []
    i = int(np.argmax(np.abs(p)))
    if abs(p[i]) >= 1.0:
        slope = float(np.sum(p * f) / np.sum(f * f))
        lin = 1 - float(np.sum((p - slope * f) ** 2) / max(np.sum(p**2), 1e-30))
        kind = "lag" if p[i] < 0 else "lead"
        shape = "growing linearly with frequency" if lin > 0.95 else "varying with frequency"
        parts.append(f"phase {kind} {shape} ({p[i]:+.1f} deg at {f[i]:.3g} Hz)")
    j = int(np.argmax(np.abs(g)))
    if abs(g[j]) >= 0.2:
        parts.append(
            f"gain {'falling' if g[j] < 0 else 'rising'} by up to {abs(g[j]):.2f} dB "
            f"(at {f[j]:.3g} Hz)"
        )
    elif parts:
        parts.append(f"at the same gain (within {abs(g[j]):.2f} dB)")
    amps = [pt.input_amplitude for pt, o in zip(points, ok) if o]
    by_f: dict[float, list[tuple[float, float]]] = {}
    for fi, gi, a in zip(f, g, amps):
        by_f.setdefault(round(fi, 2), []).append((a, gi))
    spread = [(k, v) for k, v in by_f.items() if len(v) > 1]
    if spread:
        k, v = max(spread, key=lambda kv: max(x[1] for x in kv[1]) - min(x[1] for x in kv[1]))
        (a1, g1), (a2, g2) = min(v), max(v)
        if abs(g2 - g1) >= 0.1:
            parts.append(
                f"the gain at {k:g} Hz changes by {g2 - g1:+.2f} dB from input "
                f"amplitude {a1:.3g} to {a2:.3g}"
            )
    h3 = float(np.median([pt.harmonic3 for pt in points]))
    h2 = float(np.median([pt.harmonic2 for pt in points]))
    if max(h2, h3) >= 0.01:
        parts.append(f"harmonics in the output (2f {100 * h2:.1f} %, 3f {100 * h3:.1f} % of f)")
    if not parts:
        return f"{path} path: within 0.2 dB and 1 deg at every point"
    return f"{path} path: " + ", ".join(parts)


def _effect_json(c: Candidate, d: Diagnosis) -> dict[str, Any]:
    e = c.effect
    free = list(c.sd)
    return {
        "effect": e.name,
        "path": e.path,
        "params": dict(e.values),
        "fitted": free,
        "uncertainty": {k: (v if math.isfinite(v) else None) for k, v in c.sd.items()},
        "error_after": c.error_after.get(e.path),
        "error_after_both": c.error_after,
        "chi2_per_dof": c.fit.chi2 / d.dof(c.k),
        "noise_ratio": d.noise_ratio(c.fit, c.k),
        "bic": c.bic,
        "at_bound": _at_bound(c, d),
        "stand_in": e.stand_in,
    }


def describe_misfit_after(d: Diagnosis, fit: Fit, k: int) -> str:
    """The worst path's remaining misfit in words, with how far it is from noise."""
    worst = max(fit.path_chi2, key=lambda p: fit.path_chi2[p])
    pts = d.m.camera if worst == "camera" else d.m.motor
    text = describe_misfit(worst, d.paths[worst].f, fit.residuals[worst], pts)
    return f"{text}; {far_from_noise(d, fit, k)}"


def far_from_noise(d: Diagnosis, fit: Fit, k: int) -> str:
    """How far a fit is from noise, in words."""
    return (
        f"chi2 {d.noise_ratio(fit, k):.3g} times what this recording's noise gives"
        f" (chi2/dof {fit.chi2 / d.dof(k):.3g}; noise alone gives "
        + ", ".join(f"{s:.3g} on the {p} path" for p, s in d.noise.scale.items())
        + ")"
    )


STAND_IN = "no named effect"


def _present(model: LoopModel, name: str) -> Effect:
    """The effect `name` of a model known to have it (KeyError otherwise)."""
    e = model.effect(name)
    if e is None:
        raise KeyError(f"{model.name} has no effect '{name}'")
    return e


def _explain(e: Effect, d: Diagnosis) -> str:
    """An effect in plain words; a stand-in says that it names no physics."""
    return f"{STAND_IN}: {e.explain(d.period)}" if e.stand_in else e.explain(d.period)


UNEXPLAINED = (
    "no effect of the catalogue accounts for it. Look for a physical effect outside the "
    "catalogue (a structural resonance, friction, backlash, a filter in the driver), add it "
    "(README: Add an effect of your own) and diagnose again"
)


def _at_bound(c: Candidate, d: Diagnosis) -> bool:
    """A fitted parameter pinned at the end of its search range: the effect is being stretched
    to mimic something else."""
    bounds = c.effect.fit_bounds(d.period, d.command_peak)
    for name in c.sd:
        lo, hi = bounds[name]
        v, tol = c.effect[name], 1e-3 * (hi - lo)
        # a lower bound of zero is "no effect", not a stretch
        if hi - v < tol or (lo > 0 and v - lo < tol):
            return True
    return False


def _joint_candidates(
    d: Diagnosis, ranked: list[Candidate], accepted: list[str], k: int
) -> list[Candidate]:
    """The JOINT_CANDIDATES best of `ranked` refitted with the accepted effects' parameters
    (the joint fit kept when it is better), best first."""
    out: list[Candidate] = []
    # a stand-in fitted with the others held is often far from what it can do beside them
    # refitted (a 13 ms compute delay mimicking a driver's filter leaves it no room): it is
    # refitted jointly wherever it ranks, after the named effects, unless one of them already
    # explains its path
    named = [c for c in ranked[:JOINT_CANDIDATES] if not c.effect.stand_in]
    pool = named + [c for c in ranked if c.effect.stand_in]
    for cand in pool:
        if cand.effect.stand_in and any(d.path_explained(c.fit, cand.effect.path) for c in out):
            continue
        if accepted:
            names = [*accepted, cand.effect.name]
            j = d.joint(cand.model, names, k + cand.k, new=cand.effect.name)
            if j.fit.chi2 < cand.fit.chi2:
                e = j.model.effect(cand.effect.name)
                assert e is not None
                cand = replace(cand, effect=e, fit=j.fit, model=j.model, bic=d.bic(j.fit, j.k))
        out.append(cand)
    out.sort(key=ranking)
    return out


def ranking(c: Candidate) -> tuple[float, int]:
    """Sort key: BIC, a stand-in behind every named effect within DELTA_BIC of it, ties
    (effects this data cannot tell apart) in catalogue order."""
    handicap = DELTA_BIC if c.effect.stand_in else 0.0
    return round(c.bic + handicap, 2), list(EFFECTS).index(c.effect.name)


def _steps(
    d: Diagnosis, model: LoopModel, first: list[Candidate], say: Callable[[str], None]
) -> tuple[LoopModel, Fit, int, list[str], list[str]]:
    """Add the best effect (refitted jointly with the accepted ones) while it lowers the
    (quasi-)BIC by more than DELTA_BIC and the model is not yet explained, revisiting the
    earlier choices after each addition; then try removing each accepted effect. Returns the
    model, its fit, k, the accepted and the dropped effects."""
    current, fit, k = model, d.fit(model), 0
    accepted: list[str] = []
    counts: dict[str, int] = {}
    rivals: dict[str, set[str]] = {}  # the effects that ranked near each one when it was chosen
    ranked = first
    for _ in range(MAX_STEPS):
        if d.explained(fit, k) or not ranked:
            break
        pool = [c for c in ranked if c.effect.name not in accepted]
        ranked = _joint_candidates(d, pool, accepted, k)
        if not ranked:
            break
        cand = ranked[0]
        c_hat = d.overdispersion(cand.fit, k + cand.k)
        gain = (d.bic(fit, k) - cand.bic) / c_hat
        if gain <= DELTA_BIC or _at_bound(cand, d):
            break
        current, fit, k = cand.model, cand.fit, k + cand.k
        accepted.append(cand.effect.name)
        counts[cand.effect.name] = cand.k
        rivals[cand.effect.name] = {c.effect.name for c in pool[: REVISIT + 1]}
        for name in accepted[:-1]:  # two effects can mimic each other: revisit
            alt = d.rank(current.without_effect(name), rivals[name])[0]
            if alt.bic < d.bic(fit, k) - 1e-9 and alt.effect.name not in accepted:
                say(f"revisited: {alt.effect.name} fits better than {name} beside the others")
                accepted[accepted.index(name)] = alt.effect.name
                rivals[alt.effect.name] = rivals.pop(name)
                k += alt.k - counts.pop(name)
                counts[alt.effect.name] = alt.k
                current, fit = alt.model, alt.fit
        say(
            f"step {len(accepted)}: {', '.join(accepted)} (refitted together); "
            f"chi2/dof {fit.chi2 / d.dof(k):.3g}"
        )
        ranked = d.rank(current) if not d.explained(fit, k) else []
    lattice = _lattice_after_explained(d, current, fit, k, accepted)
    if lattice is not None:
        current, fit = lattice.model, lattice.fit
        accepted.append(lattice.effect.name)
        counts[lattice.effect.name] = 0
        say(f"the readings' lattice: {', '.join(accepted)}; chi2/dof {fit.chi2 / d.dof(k):.3g}")
    dropped: list[str] = []
    for name in list(accepted) if len(accepted) > 1 else []:
        rest = [n for n in accepted if n != name]
        base = model.effect(name)  # an effect of the model itself goes back to its value
        without = current.with_effect(base) if base is not None else current.without_effect(name)
        j = d.joint(without, rest, k - counts[name])
        worse = (d.bic(j.fit, j.k) - d.bic(fit, k)) / d.overdispersion(fit, k)
        if worse < DELTA_BIC:
            say(f"dropped {name}: without it the BIC rises by {worse:.3g} only")
            current, fit, k = j.model, j.fit, j.k
            accepted.remove(name)
            dropped.append(name)
    return current, fit, k, accepted, dropped


def _lattice_after_explained(
    d: Diagnosis, current: LoopModel, fit: Fit, k: int, accepted: list[str]
) -> Candidate | None:
    """The encoder's lattice, once the model is explained without it, if it lowers the BIC by
    more than DELTA_BIC (the others refitted beside it). The bootstrap resamples the lattice's
    sawtooth as if it were noise, so the calibrated verdict can pass a model that misses a
    lattice the readings plainly lie on; it costs no fitted parameter (its counts are read off
    the readings), and the camera path, which sees the true motion, needs it: beside a motor
    stand-in a 2000-count lattice left the camera error 1.45 times the true model's."""
    name = EncoderQuantization.name
    if not d.explained(fit, k) or name in accepted or current.effect(name) is not None:
        return None
    found = _joint_candidates(d, d.rank(current, only={name}), accepted, k)
    if not found:
        return None
    gain = (d.bic(fit, k) - found[0].bic) / d.overdispersion(found[0].fit, k)
    return found[0] if gain > DELTA_BIC else None


def diagnose(
    m: Measurement,
    model: LoopModel,
    fixed_gains: bool = False,
    progress: Callable[[str], None] | None = None,
) -> tuple[dict[str, Any], LoopModel]:
    """The DESIGN.md diagnosis JSON, and the model with every accepted effect added."""
    model = model.with_frame_rate(m.fs)
    d = Diagnosis(m, fixed_gains)
    say = progress or (lambda text: None)
    base_fit, base_error = d.fit(model), d.error(model)
    say(
        f"baseline: chi2/dof {base_fit.chi2 / d.dof(0):.3g}, error camera "
        f"{base_error['camera']:.4f}, motor {base_error['motor']:.4f}"
    )
    explained_before = d.explained(base_fit, 0)
    ranked = [] if explained_before else d.rank(model)
    result: dict[str, Any] = {
        "model": model.describe(),
        "fs": m.fs,
        "frame_drops": m.drops,
        "baseline_error": base_error,
        "baseline_chi2_per_dof": base_fit.chi2 / d.dof(0),
        "baseline_noise_ratio": d.noise_ratio(base_fit, 0),
        "noise_floor": {"gain_db": FLOOR_DB, "phase_deg": FLOOR_DEG},
        "noise": d.noise.to_json(),
        "candidates": [],
        "indistinguishable": [],
    }
    if explained_before:
        result.update(
            explained=True,
            explanation="the model already leaves only measurement noise ("
            f"{far_from_noise(d, base_fit, 0)}): nothing is missing",
            steps=[],
            final={
                "model": model.describe(),
                "effects": [],
                "error": base_error,
                "chi2_per_dof": base_fit.chi2 / d.dof(0),
                "noise_ratio": d.noise_ratio(base_fit, 0),
                "explained": True,
            },
        )
        return result, model
    best = ranked[0]
    c_hat = d.overdispersion(best.fit, best.k)
    base_bic = d.bic(base_fit, 0)
    rows, twins = [], []
    for c in ranked:
        row = _effect_json(c, d)
        row["delta_bic"] = (c.bic - best.bic) / c_hat
        row["indistinguishable"] = bool(
            c is not best
            and not c.effect.stand_in  # a generic shape is no physical alternative
            and row["delta_bic"] < DELTA_BIC
            and (base_bic - c.bic) / c_hat > DELTA_BIC
        )
        row["explanation"] = _explain(c.effect, d)
        if row["indistinguishable"]:
            twins.append(c)
        rows.append(row)
    best_explained = d.explained(best.fit, best.k)
    current, fit, k, accepted, dropped = _steps(d, model, ranked, say)
    final_joint = d.joint(current, accepted, k) if accepted else None
    if final_joint is not None and final_joint.fit.chi2 < fit.chi2:
        current, fit = final_joint.model, final_joint.fit
    final_explained = d.explained(fit, k)

    path = best.effect.path
    pts = m.camera if path == "camera" else m.motor
    evidence = describe_misfit(path, d.paths[path].f, base_fit.residuals[path], pts)
    said = (
        f"{STAND_IN} accounts for the {path} path ({evidence}); {best.effect.explain(d.period)}"
        if best.effect.stand_in
        else f"{evidence}: {best.effect.explain(d.period)}"
    )
    words = (
        f"{said}; error on the {path} path {base_error[path]:.3g} -> {best.error_after[path]:.3g}"
    )
    twin_words = ""
    if twins:
        names = ", ".join(t.effect.name for t in twins)
        twin_words = (
            f". {best.effect.name} is indistinguishable on this data from {names} (BIC within"
            f" {DELTA_BIC:g}): to separate them, {twins[0].effect.separate or best.effect.separate}"
        )
        words += twin_words
    if best_explained:
        explanation = words
        beside = [n for n in accepted if n != best.effect.name]  # the lattice, re-checked
        if beside:
            err = d.error(current)
            explanation += (
                f". The final model also has {', '.join(beside)}: "
                + "; ".join(_explain(_present(current, n), d) for n in beside)
                + f" (error camera {err['camera']:.3g}, motor {err['motor']:.3g})"
            )
    elif final_explained:
        parts = [_explain(_present(current, n), d) for n in accepted]
        explanation = (
            f"a combination of {len(accepted)} effects: "
            + "; ".join(parts)
            + f" (the misfit before any effect: {evidence})"
            + (twin_words if best.effect.name in accepted else "")
        )
    else:
        explanation = (
            "not explained: "
            + describe_misfit_after(d, fit, k)
            + f" after the best additions ({', '.join(accepted) or 'none helped'}); "
            + UNEXPLAINED
        )
    rows[0]["explanation"] = words
    sds = (
        {
            f"{e}.{q}": math.sqrt(max(v, 0.0))
            for (e, q), v in zip(final_joint.params, np.diag(final_joint.cov))
        }
        if final_joint is not None
        else {}
    )
    steps = []
    for name in accepted:
        e = _present(current, name)
        sd = {q: sds[f"{name}.{q}"] for q in e.values if f"{name}.{q}" in sds}
        steps.append(
            {"effect": name, "params": dict(e.values), "sd": sd, "explanation": _explain(e, d)}
        )
    trade = final_joint.trade_offs() if final_joint is not None else []
    for t in trade:
        pair = frozenset(str(x).split(".")[0] for x in t["parameters"])
        t["separate"] = SEPARATE_PAIRS.get(pair) or "; ".join(
            f"{n}: {_present(current, n).separate}" for n in sorted(pair)
        )
        explanation += (
            f". {t['parameters'][0]} and {t['parameters'][1]} trade off on this data"
            f" (correlation {t['correlation']:.2f}): only {t['determined']} ="
            f" {t['value']:.4g} +- {t['sd']:.2g} is determined; to separate them, {t['separate']}"
        )
    result.update(
        candidates=rows,
        indistinguishable=[t.effect.name for t in twins],
        explained=bool(best_explained),
        explanation=explanation,
        steps=steps,
        final={
            "model": current.describe(),
            "effects": accepted,
            "error": d.error(current),
            "chi2_per_dof": fit.chi2 / d.dof(k),
            "noise_ratio": d.noise_ratio(fit, k),
            "explained": bool(final_explained),
            "dropped": dropped,
            "trade_offs": trade,
            "stand_ins": [n for n in accepted if _present(current, n).stand_in],
        },
    )
    if not best_explained:
        result["residual"] = describe_misfit_after(d, best.fit, best.k) + (
            f"; the combination in 'final' ({', '.join(accepted)}) explains it"
            if final_explained
            else "; " + UNEXPLAINED
        )
    if not final_explained:
        result["final"]["residual"] = describe_misfit_after(d, fit, k)
    found = {n: _present(current, n) for n in accepted}
    camera_effects = [n for n, e in found.items() if e.path == "camera"]
    motor_stand_ins = [n for n, e in found.items() if e.stand_in and e.path == "motor"]
    why = (
        "the exposure integrates the motion within each frame, which the motor model predicts"
        " (a 3 ms motor lag at 100 frames/s moves the camera path 1.1 dB at 20 Hz)"
    )
    caveat = ""
    if camera_effects and not d.path_explained(fit, "motor"):
        caveat = (
            f"the camera-path parameters ({', '.join(camera_effects)}) are conditional on the"
            f" motor model, which leaves the motor path unexplained: {why}, so a motor-path"
            " misfit biases them; model the motor path first"
        )
    elif camera_effects and motor_stand_ins:
        caveat = (
            f"the camera-path parameters ({', '.join(camera_effects)}) are conditional on the"
            f" stand-in for the motor path ({', '.join(motor_stand_ins)}): {why}, and a"
            " stand-in is right only where it was measured; once the physical effect is"
            " modelled, diagnose again"
        )
    if caveat:
        result["final"]["caveats"] = [caveat]
        result["explanation"] = f"{result['explanation']}. Caveat: {caveat}"
    improved = replace(current, name=f"{model.name}+{'+'.join(accepted)}") if accepted else current
    if d.calibrate:  # the gains the data calibrated travel with the improved model
        gains = {"interaction_gain": improved.interaction_gain * fit.scale["camera"]}
        # K_M too, unless a static map was fitted at the nominal K_M (its parameters and the
        # motion it predicts belong to that gain)
        if not has_maps(improved, ("map_command", "map_encoder")):
            gains["motor_velocity_gain"] = improved.motor_velocity_gain * fit.scale["motor"]
        improved = replace(
            improved,
            interaction_gain=gains["interaction_gain"],
            motor_velocity_gain=gains.get("motor_velocity_gain", improved.motor_velocity_gain),
        )
        result["calibrated"] = gains
    return result, improved
