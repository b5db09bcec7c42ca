"""The diagnosis' search: which effects, added to a model, fit a recording best.

Each effect of the catalogue (vs_model.effects.EFFECTS, user effects included once registered)
is added to the model and its free parameters fitted within the ranges the effect declares
(`fit_bounds`), by weighted least squares on both paths at once (vs_analysis.scoring).
Candidates are ranked by BIC = chi2 + k ln n (k fitted parameters, n residuals); a candidate
within DELTA_BIC of the best is indistinguishable from it on this data. Parameter uncertainty:
1 sd from the curvature of chi2 at the optimum, scaled by sqrt(chi2/dof) when the fit is worse
than the noise.

After ranking, the best effect is added and the search repeated (at most MAX_STEPS effects)
while each step lowers the BIC by more than DELTA_BIC. At each step the JOINT_CANDIDATES best
new effects are refitted together with every accepted effect's parameters (bounded Powell from
several starts), so a second effect that needs the first one's parameter to move is found; a
final pass tries removing each accepted effect (the others refitted) and drops it unless the
BIC rises by more than DELTA_BIC. Parameters that trade off on the data (|correlation| above
TRADE_OFF) are reported with the combination that is determined and its sd.

Stand-ins (effects with `stand_in`, `motor_dynamics`) are fitted only on a path the current
model leaves unexplained, rank behind any named effect within DELTA_BIC of them, and are
refitted jointly wherever they rank (from a coarse grid over their parameters) unless a named
candidate explains their path. A model explained without the encoder's lattice is offered it
once more (kept if it lowers the BIC by more than DELTA_BIC): the bootstrap resamples the
lattice's sawtooth as noise.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
from scipy.optimize import minimize, minimize_scalar

from vs_model.effects import EFFECTS, Effect, EncoderQuantization
from vs_model.errors import ModelError
from vs_model.loop import LoopModel

from .scoring import Fit, Scoring

DELTA_BIC = 10.0  # "very strong" evidence (Kass and Raftery 1995)
MAX_STEPS = 3
JOINT_CANDIDATES = 3
REVISIT = 4  # an accepted effect is revisited against the effects ranked next to it then
TRADE_OFF = 0.9  # |correlation| of two fitted parameters above which they trade off
GRID = 24  # coarse grid points per parameter before the bounded refinement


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


@dataclass(frozen=True)
class TradeOff:
    """Two fitted parameters whose correlation exceeds TRADE_OFF: the combination the data
    determines (`determined`, its `value` and `sd`) and the experiment that separates them."""

    parameters: tuple[str, str]
    correlation: float
    determined: str
    value: float
    sd: float
    separate: str = ""

    def to_json(self) -> dict[str, object]:
        return {
            "parameters": list(self.parameters),
            "correlation": self.correlation,
            "determined": self.determined,
            "value": self.value,
            "sd": self.sd,
            "separate": self.separate,
        }


@dataclass(frozen=True)
class Revisited:
    """A search event: `chosen` replaced the earlier choice `replaced`."""

    chosen: str
    replaced: str


@dataclass(frozen=True)
class Stepped:
    """A search event: the effects accepted after a step, refitted together."""

    accepted: tuple[str, ...]
    chi2_per_dof: float


@dataclass(frozen=True)
class LatticeAdded:
    """A search event: the readings' lattice added once the model was explained."""

    accepted: tuple[str, ...]
    chi2_per_dof: float


@dataclass(frozen=True)
class Dropped:
    """A search event: an accepted effect removed (the BIC rose by `bic_rise` only)."""

    effect: str
    bic_rise: float


SearchEvent = Revisited | Stepped | LatticeAdded | Dropped


@dataclass(frozen=True)
class Steps:
    """The search's outcome: the model with the accepted effects, its fit and fitted-parameter
    count, the effects accepted (in order) and those the removal pass dropped."""

    model: LoopModel
    fit: Fit
    k: int
    accepted: list[str]
    dropped: list[str]


class Search:
    """Fitting effects to one recording (its `score`) and ranking them."""

    def __init__(self, score: Scoring) -> None:
        self.score = score

    @cached_property
    def lattice_counts(self) -> float | None:
        """The counts per revolution the encoder readings lie on (encoder_counts), once."""
        return encoder_counts(self.score.m.encoder)

    # Fitting one effect.
    def candidate(self, base: LoopModel, cls: type[Effect]) -> Candidate | None:
        start = base.effect(cls.name)
        proto = start if start is not None else cls()
        if cls is EncoderQuantization:
            counts = self.lattice_counts
            if counts is None:
                return None
            proto = proto.with_values(counts=counts)
        bounds = proto.fit_bounds(self.score.period, self.score.command_peak)
        if not bounds:
            model = base.with_effect(proto)
            f = self.score.fit(model)
            return Candidate(proto, f, 0, {}, self.score.bic(f, 0), model)
        if len(bounds) > 1:
            return self._candidate_many(base, proto, bounds)
        ((name, (lo, hi)),) = bounds.items()
        param = next(p for p in cls.params if p.name == name)

        def model_at(v: float) -> LoopModel:
            return base.with_effect(proto.with_values(**{name: v}))

        def cost(v: float) -> float:
            try:
                return self.score.fit(model_at(v)).chi2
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
        f = self.score.fit(model)
        k = 1
        if sd and math.isfinite(sd):
            sd *= math.sqrt(max(1.0, f.chi2 / self.score.dof(k)))
        return Candidate(present(model, cls.name), f, k, {name: sd}, self.score.bic(f, k), model)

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
                return self.score.fit(model_at(x)).chi2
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
        f = self.score.fit(model)
        k = len(names)
        var = np.diag(self.covariance(cost, x, span, f, k))
        sd = {n: float(math.sqrt(v)) if v > 0 else math.inf for n, v in zip(names, var)}
        return Candidate(present(model, proto.name), f, k, sd, self.score.bic(f, k), model)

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
            cov = np.linalg.inv(hess / 2.0) * self.score.overdispersion(f, k)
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
            for pname, (low, high) in e.fit_bounds(
                self.score.period, self.score.command_peak
            ).items():
                param = next(q for q in type(e).params if q.name == pname)
                if not param.integer and high > low:
                    free.append((name, pname, low, high))
        if not free:
            f = self.score.fit(model)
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
                return self.score.fit(model_at(x)).chi2
            except (ModelError, ValueError, np.linalg.LinAlgError):
                return math.inf

        now = np.array([present(model, q[0])[q[1]] for q in free])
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
                if q[0] != new and present(model, q[0]).path == new_effect.path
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
        f = self.score.fit(fitted)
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
                base_fit = base_fit or self.score.fit(base)
                fits = [base_fit, *(c.fit for c in out)]
                if any(self.score.path_explained(f, cls.path) for f in fits):
                    continue
            c = self.candidate(base, cls)
            if c is not None:
                c.error_after = self.score.error(c.model, c.fit.prediction)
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

    def trade_offs(self) -> list[TradeOff]:
        """Pairs of parameters whose correlation exceeds TRADE_OFF, with the combination the
        data determines (the best-determined direction) and its sd (`separate` left empty)."""
        out: list[TradeOff] = []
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
                (e0, p0), (e1, p1) = self.params[i], self.params[j]
                names = (f"{e0}.{p0}", f"{e1}.{p1}")
                values = (present(self.model, e0)[p0], present(self.model, e1)[p1])
                out.append(
                    TradeOff(
                        names,
                        r,
                        f"{names[0]} {'+' if b >= 0 else '-'} {abs(b):.4g} x {names[1]}",
                        float(values[0] + b * values[1]),
                        float(math.sqrt(max(w[0], 0.0)) / abs(v[0, 0])),
                    )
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


def present(model: LoopModel, name: str) -> Effect:
    """The effect `name` of a model known to have it (KeyError otherwise)."""
    e = model.effect(name)
    if e is None:
        raise KeyError(f"{model.name} has no effect '{name}'")
    return e


def at_bound(c: Candidate, period: float, command_peak: float) -> bool:
    """A fitted parameter pinned at the end of its search range: the effect is being stretched
    to mimic something else."""
    bounds = c.effect.fit_bounds(period, command_peak)
    for name in c.sd:
        lo, hi = bounds[name]
        v, tol = c.effect[name], 1e-3 * (hi - lo)
        # a lower bound of zero is "no effect", not a stretch
        if hi - v < tol or (lo > 0 and v - lo < tol):
            return True
    return False


def _joint_candidates(
    s: Search, ranked: list[Candidate], accepted: list[str], k: int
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
        if cand.effect.stand_in and any(
            s.score.path_explained(c.fit, cand.effect.path) for c in out
        ):
            continue
        if accepted:
            names = [*accepted, cand.effect.name]
            j = s.joint(cand.model, names, k + cand.k, new=cand.effect.name)
            if j.fit.chi2 < cand.fit.chi2:
                e = j.model.effect(cand.effect.name)
                assert e is not None
                cand = replace(
                    cand, effect=e, fit=j.fit, model=j.model, bic=s.score.bic(j.fit, j.k)
                )
        out.append(cand)
    out.sort(key=ranking)
    return out


def ranking(c: Candidate) -> tuple[float, int]:
    """Sort key: BIC, a stand-in behind every named effect within DELTA_BIC of it, ties
    (effects this data cannot tell apart) in catalogue order."""
    handicap = DELTA_BIC if c.effect.stand_in else 0.0
    return round(c.bic + handicap, 2), list(EFFECTS).index(c.effect.name)


def search_steps(
    s: Search, model: LoopModel, first: list[Candidate], tell: Callable[[SearchEvent], None]
) -> Steps:
    """Add the best effect (refitted jointly with the accepted ones) while it lowers the
    (quasi-)BIC by more than DELTA_BIC and the model is not yet explained, revisiting the
    earlier choices after each addition; then try removing each accepted effect. `tell`
    hears each choice as it is made."""
    current, fit, k = model, s.score.fit(model), 0
    accepted: list[str] = []
    counts: dict[str, int] = {}
    rivals: dict[str, set[str]] = {}  # the effects that ranked near each one when it was chosen
    ranked = first
    for _ in range(MAX_STEPS):
        if s.score.explained(fit, k) or not ranked:
            break
        pool = [c for c in ranked if c.effect.name not in accepted]
        ranked = _joint_candidates(s, pool, accepted, k)
        if not ranked:
            break
        cand = ranked[0]
        c_hat = s.score.overdispersion(cand.fit, k + cand.k)
        gain = (s.score.bic(fit, k) - cand.bic) / c_hat
        if gain <= DELTA_BIC or at_bound(cand, s.score.period, s.score.command_peak):
            break
        current, fit, k = cand.model, cand.fit, k + cand.k
        accepted.append(cand.effect.name)
        counts[cand.effect.name] = cand.k
        rivals[cand.effect.name] = {c.effect.name for c in pool[: REVISIT + 1]}
        for name in accepted[:-1]:  # two effects can mimic each other: revisit
            alt = s.rank(current.without_effect(name), rivals[name])[0]
            if alt.bic < s.score.bic(fit, k) - 1e-9 and alt.effect.name not in accepted:
                tell(Revisited(alt.effect.name, name))
                accepted[accepted.index(name)] = alt.effect.name
                rivals[alt.effect.name] = rivals.pop(name)
                k += alt.k - counts.pop(name)
                counts[alt.effect.name] = alt.k
                current, fit = alt.model, alt.fit
        tell(Stepped(tuple(accepted), s.score.chi2_per_dof(fit, k)))
        ranked = s.rank(current) if not s.score.explained(fit, k) else []
    lattice = _lattice_after_explained(s, current, fit, k, accepted)
    if lattice is not None:
        current, fit = lattice.model, lattice.fit
        accepted.append(lattice.effect.name)
        counts[lattice.effect.name] = 0
        tell(LatticeAdded(tuple(accepted), s.score.chi2_per_dof(fit, k)))
    dropped: list[str] = []
    for name in list(accepted) if len(accepted) > 1 else []:
        rest = [n for n in accepted if n != name]
        base = model.effect(name)  # an effect of the model itself goes back to its value
        without = current.with_effect(base) if base is not None else current.without_effect(name)
        j = s.joint(without, rest, k - counts[name])
        worse = (s.score.bic(j.fit, j.k) - s.score.bic(fit, k)) / s.score.overdispersion(fit, k)
        if worse < DELTA_BIC:
            tell(Dropped(name, worse))
            current, fit, k = j.model, j.fit, j.k
            accepted.remove(name)
            dropped.append(name)
    return Steps(current, fit, k, accepted, dropped)


def _lattice_after_explained(
    s: Search, current: LoopModel, fit: Fit, k: int, accepted: list[str]
) -> Candidate | None:
    """The encoder's lattice, once the model is explained without it, if it lowers the BIC by
    more than DELTA_BIC (the others refitted beside it). The bootstrap resamples the lattice's
    sawtooth as if it were noise, so the calibrated verdict can pass a model that misses a
    lattice the readings plainly lie on; it costs no fitted parameter (its counts are read off
    the readings), and the camera path, which sees the true motion, needs it: beside a motor
    stand-in a 2000-count lattice left the camera error 1.45 times the true model's."""
    name = EncoderQuantization.name
    if not s.score.explained(fit, k) or name in accepted or current.effect(name) is not None:
        return None
    found = _joint_candidates(s, s.rank(current, only={name}), accepted, k)
    if not found:
        return None
    gain = (s.score.bic(fit, k) - found[0].bic) / s.score.overdispersion(found[0].fit, k)
    return found[0] if gain > DELTA_BIC else None
