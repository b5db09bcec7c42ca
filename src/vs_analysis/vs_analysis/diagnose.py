"""`vs analyze diagnose`: which physical effect is the model missing?

For each effect of the catalogue the effect is added to the model and its free parameters
fitted (vs_analysis.search), each fit scored by chi2 on both paths at once in the units of the
recording's own noise (vs_analysis.scoring, vs_analysis.noise); the best is added and the
search repeated while the evidence is strong. `diagnose` returns a `DiagnosisResult`: the
ranking, the steps, the final model and its verdict as objects, with `to_json()` giving the
JSON of `vs analyze diagnose --json` (docs/architecture.md) and `text()` what the command
prints; the words come from vs_analysis.diagnosis_text.

The verdict is calibrated on the recording itself: a bootstrap of its own noise, measured with
the same estimator and the same sds, gives the chi2 per dof that noise alone gives on each path
(`noise.chi2_per_dof_of_noise`: the sds' floors and their two noise estimates make it about 0.1
to 0.2, not 1), and a model's chi2 is judged in those units (`noise_ratio`: how many times what
noise gives; `explained` when chi2(dof) gives at least that with p > P_EXPLAINED). The ranking
and BIC keep the sds' own units (generous: fewer spurious additions). Calibrated, an encoder's
lattice is seen (a 2000-count encoder at 0.1 rad: 1.6 to 1.9 times what noise gives with every
other effect right), and the search finds `encoder_quantization` at the counts the readings
lie on, as any other missing effect.

Camera-path parameters found beside a motor stand-in carry a caveat: the exposure integrates
the motion the motor model predicts within each frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TypedDict

import numpy as np

from vs_model.effects import Effect
from vs_model.loop import LoopModel

from . import diagnosis_text as words
from .compare import Measurement
from .noise import NoiseCalibration
from .scoring import FLOOR_DB, FLOOR_DEG, Fit, Scoring
from .search import (
    DELTA_BIC,
    Candidate,
    Joint,
    Search,
    Steps,
    TradeOff,
    at_bound,
    present,
    search_steps,
)

__all__ = [
    "DiagnosisResult",
    "Final",
    "Joint",
    "RankedCandidate",
    "Step",
    "TradeOff",
    "diagnose",
]


@dataclass(frozen=True)
class RankedCandidate:
    """One effect of the ranking, added alone to the model and fitted: its parameters (those
    `fitted` with their 1-sd `uncertainty`, None where not identifiable), the error of both
    paths after it, chi2/dof, `noise_ratio` (chi2 over what noise gives), BIC and `delta_bic`
    (quasi-BIC above the best), whether it is `indistinguishable` from the best."""

    effect: str
    path: str
    params: dict[str, float]
    fitted: tuple[str, ...]
    uncertainty: dict[str, float | None]
    error_after: float | None
    error_after_both: dict[str, float]
    chi2_per_dof: float
    noise_ratio: float
    bic: float
    at_bound: bool
    stand_in: bool
    delta_bic: float
    indistinguishable: bool
    explanation: str

    def to_json(self) -> dict[str, object]:
        return {
            "effect": self.effect,
            "path": self.path,
            "params": dict(self.params),
            "fitted": list(self.fitted),
            "uncertainty": dict(self.uncertainty),
            "error_after": self.error_after,
            "error_after_both": dict(self.error_after_both),
            "chi2_per_dof": self.chi2_per_dof,
            "noise_ratio": self.noise_ratio,
            "bic": self.bic,
            "at_bound": self.at_bound,
            "stand_in": self.stand_in,
            "delta_bic": self.delta_bic,
            "indistinguishable": self.indistinguishable,
            "explanation": self.explanation,
        }


@dataclass(frozen=True)
class Step:
    """An effect of the final model: its parameters, their sds from the final joint refit."""

    effect: str
    params: dict[str, float]
    sd: dict[str, float]
    explanation: str

    def to_json(self) -> dict[str, object]:
        return {
            "effect": self.effect,
            "params": dict(self.params),
            "sd": dict(self.sd),
            "explanation": self.explanation,
        }


@dataclass(frozen=True)
class Final:
    """The model with every accepted effect, its errors and verdict; `dropped`, `trade_offs`
    and `stand_ins` are None when nothing was searched (the model already explained)."""

    model: str
    effects: tuple[str, ...]
    error: dict[str, float]
    chi2_per_dof: float
    noise_ratio: float
    explained: bool
    dropped: tuple[str, ...] | None = None
    trade_offs: tuple[TradeOff, ...] | None = None
    stand_ins: tuple[str, ...] | None = None
    residual: str | None = None
    caveats: tuple[str, ...] | None = None

    def to_json(self) -> dict[str, object]:
        out: dict[str, object] = {
            "model": self.model,
            "effects": list(self.effects),
            "error": dict(self.error),
            "chi2_per_dof": self.chi2_per_dof,
            "noise_ratio": self.noise_ratio,
            "explained": self.explained,
        }
        if self.dropped is not None:
            out["dropped"] = list(self.dropped)
        if self.trade_offs is not None:
            out["trade_offs"] = [t.to_json() for t in self.trade_offs]
        if self.stand_ins is not None:
            out["stand_ins"] = list(self.stand_ins)
        if self.residual is not None:
            out["residual"] = self.residual
        if self.caveats is not None:
            out["caveats"] = list(self.caveats)
        return out


@dataclass(frozen=True)
class DiagnosisResult:
    """A diagnosis: the model as given and its errors, the ranking, the steps, the final model
    (`improved`: the input model with every accepted effect and the gains the data calibrated,
    `calibrated`) and the verdict in words (`explanation`, `residual`)."""

    model: str
    fs: float
    frame_drops: int
    baseline_error: dict[str, float]
    baseline_chi2_per_dof: float
    baseline_noise_ratio: float
    noise: NoiseCalibration
    candidates: tuple[RankedCandidate, ...]
    indistinguishable: tuple[str, ...]
    explained: bool
    explanation: str
    steps: tuple[Step, ...]
    final: Final
    improved: LoopModel
    residual: str | None = None
    calibrated: dict[str, float] | None = None

    def to_json(self) -> dict[str, object]:
        """The JSON of `vs analyze diagnose --json` (keys: docs/architecture.md)."""
        out: dict[str, object] = {
            "model": self.model,
            "fs": self.fs,
            "frame_drops": self.frame_drops,
            "baseline_error": dict(self.baseline_error),
            "baseline_chi2_per_dof": self.baseline_chi2_per_dof,
            "baseline_noise_ratio": self.baseline_noise_ratio,
            "noise_floor": {"gain_db": FLOOR_DB, "phase_deg": FLOOR_DEG},
            "noise": self.noise.to_json(),
            "candidates": [c.to_json() for c in self.candidates],
            "indistinguishable": list(self.indistinguishable),
            "explained": self.explained,
            "explanation": self.explanation,
            "steps": [s.to_json() for s in self.steps],
            "final": self.final.to_json(),
        }
        if self.residual is not None:
            out["residual"] = self.residual
        if self.calibrated is not None:
            out["calibrated"] = dict(self.calibrated)
        return out

    def text(self) -> str:
        """What `vs analyze diagnose` prints after the search's progress."""
        return words.report_text(self)


class _Baseline(TypedDict):
    """The result's fields that describe the model as given."""

    model: str
    fs: float
    frame_drops: int
    baseline_error: dict[str, float]
    baseline_chi2_per_dof: float
    baseline_noise_ratio: float
    noise: NoiseCalibration


def diagnose(
    m: Measurement,
    model: LoopModel,
    fixed_gains: bool = False,
    progress: Callable[[str], None] | None = None,
) -> DiagnosisResult:
    """The diagnosis of a recorded identification against `model`; `progress` hears the
    search's choices as they are made, in words."""
    model = model.with_frame_rate(m.fs)
    s = Search(Scoring(m, fixed_gains))
    score = s.score
    say = progress or (lambda text: None)
    base_fit, base_error = score.fit(model), score.error(model)
    say(words.baseline_text(score, base_fit, base_error))
    head = _Baseline(
        model=model.describe(),
        fs=m.fs,
        frame_drops=m.drops,
        baseline_error=base_error,
        baseline_chi2_per_dof=score.chi2_per_dof(base_fit, 0),
        baseline_noise_ratio=score.noise_ratio(base_fit, 0),
        noise=score.noise,
    )
    if score.explained(base_fit, 0):
        return _nothing_missing(score, model, head, base_fit)
    ranked = s.rank(model)
    best = ranked[0]
    twins = _twins(score, ranked, score.bic(base_fit, 0))
    said, twin_words = words.best_words(score, best, base_fit, base_error, twins)
    rows = _ranking(score, ranked, twins, said)
    best_explained = score.explained(best.fit, best.k)
    steps = search_steps(s, model, ranked, lambda e: say(words.event_text(e)))
    steps, joint = _final_refit(s, steps)
    final_explained = score.explained(steps.fit, steps.k)
    final_error = score.error(steps.model)
    trade = _trade_offs(joint, steps.model)
    explanation = words.verdict_text(
        score,
        best,
        base_fit,
        said,
        twin_words,
        best_explained,
        (steps.model, steps.fit, steps.k, steps.accepted),
        final_error,
    ) + "".join(words.trade_off_text(t) for t in trade)
    found = {n: present(steps.model, n) for n in steps.accepted}
    caveat = words.caveat_text(
        [n for n, e in found.items() if e.path == "camera"],
        [n for n, e in found.items() if e.stand_in and e.path == "motor"],
        score.path_explained(steps.fit, "motor"),
    )
    if caveat:
        explanation = f"{explanation}. Caveat: {caveat}"
    final = _final(score, steps, final_error, found, trade, caveat)
    improved, calibrated = _improved(score, model, steps)
    return DiagnosisResult(
        **head,
        candidates=tuple(rows),
        indistinguishable=tuple(t.effect.name for t in twins),
        explained=bool(best_explained),
        explanation=explanation,
        steps=_steps(score, steps, joint),
        final=final,
        improved=improved,
        residual=None
        if best_explained
        else words.residual_text(score, best, steps.accepted, final_explained),
        calibrated=calibrated,
    )


def _nothing_missing(
    score: Scoring, model: LoopModel, head: _Baseline, fit: Fit
) -> DiagnosisResult:
    """The result when the model as given leaves only noise: nothing searched."""
    final = Final(
        model.describe(),
        (),
        head["baseline_error"],
        score.chi2_per_dof(fit, 0),
        score.noise_ratio(fit, 0),
        True,
    )
    return DiagnosisResult(
        **head,
        candidates=(),
        indistinguishable=(),
        explained=True,
        explanation=words.nothing_missing(score, fit),
        steps=(),
        final=final,
        improved=model,
    )


def _final(
    score: Scoring,
    steps: Steps,
    error: dict[str, float],
    found: dict[str, Effect],
    trade: list[TradeOff],
    caveat: str,
) -> Final:
    """The final model's verdict: its errors, how far from noise, what remains."""
    explained = score.explained(steps.fit, steps.k)
    return Final(
        steps.model.describe(),
        tuple(steps.accepted),
        error,
        score.chi2_per_dof(steps.fit, steps.k),
        score.noise_ratio(steps.fit, steps.k),
        bool(explained),
        tuple(steps.dropped),
        tuple(trade),
        tuple(n for n, e in found.items() if e.stand_in),
        None if explained else words.misfit_after(score, steps.fit, steps.k),
        (caveat,) if caveat else None,
    )


def _twins(score: Scoring, ranked: list[Candidate], base_bic: float) -> list[Candidate]:
    """The named candidates within DELTA_BIC of the best (in quasi-BIC) that themselves
    improve on the model as given by more than DELTA_BIC: indistinguishable on this data."""
    best = ranked[0]
    c_hat = score.overdispersion(best.fit, best.k)
    return [
        c
        for c in ranked[1:]
        if not c.effect.stand_in  # a generic shape is no physical alternative
        and (c.bic - best.bic) / c_hat < DELTA_BIC
        and (base_bic - c.bic) / c_hat > DELTA_BIC
    ]


def _ranking(
    score: Scoring, ranked: list[Candidate], twins: list[Candidate], best_words: str
) -> list[RankedCandidate]:
    """The ranking's rows; the best's explanation is what it explains (`best_words`)."""
    best = ranked[0]
    c_hat = score.overdispersion(best.fit, best.k)
    rows = []
    for c in ranked:
        e = c.effect
        rows.append(
            RankedCandidate(
                effect=e.name,
                path=e.path,
                params=dict(e.values),
                fitted=tuple(c.sd),
                uncertainty={k: (v if math.isfinite(v) else None) for k, v in c.sd.items()},
                error_after=c.error_after.get(e.path),
                error_after_both=c.error_after,
                chi2_per_dof=score.chi2_per_dof(c.fit, c.k),
                noise_ratio=score.noise_ratio(c.fit, c.k),
                bic=c.bic,
                at_bound=at_bound(c, score.period, score.command_peak),
                stand_in=e.stand_in,
                delta_bic=(c.bic - best.bic) / c_hat,
                indistinguishable=any(c is t for t in twins),
                explanation=best_words if c is best else words.effect_text(e, score.period),
            )
        )
    return rows


def _final_refit(s: Search, steps: Steps) -> tuple[Steps, Joint | None]:
    """The accepted effects refitted together once more (kept when better), and that refit."""
    if not steps.accepted:
        return steps, None
    joint = s.joint(steps.model, steps.accepted, steps.k)
    if joint.fit.chi2 < steps.fit.chi2:
        steps = replace(steps, model=joint.model, fit=joint.fit)
    return steps, joint


def _trade_offs(joint: Joint | None, model: LoopModel) -> list[TradeOff]:
    """The final refit's trade-offs, each with the experiment that separates its pair."""
    out = []
    for t in joint.trade_offs() if joint is not None else []:
        pair = frozenset(x.split(".")[0] for x in t.parameters)
        out.append(replace(t, separate=words.separate_text(pair, model)))
    return out


def _steps(score: Scoring, steps: Steps, joint: Joint | None) -> tuple[Step, ...]:
    """The final model's effects with their sds from the final joint refit."""
    sds = (
        {f"{e}.{q}": math.sqrt(max(v, 0.0)) for (e, q), v in zip(joint.params, np.diag(joint.cov))}
        if joint is not None
        else {}
    )
    out = []
    for name in steps.accepted:
        e = present(steps.model, name)
        sd = {q: sds[f"{name}.{q}"] for q in e.values if f"{name}.{q}" in sds}
        out.append(Step(name, dict(e.values), sd, words.effect_text(e, score.period)))
    return tuple(out)


def _improved(
    score: Scoring, model: LoopModel, steps: Steps
) -> tuple[LoopModel, dict[str, float] | None]:
    """The input model with the accepted effects, named after them, and (unless the gains are
    fixed) the gains the data calibrated, which travel with it."""
    accepted, current, fit = steps.accepted, steps.model, steps.fit
    improved = replace(current, name=f"{model.name}+{'+'.join(accepted)}") if accepted else current
    if not score.calibrate:
        return improved, None
    # the camera path's scale is the measured pixels per rad (LoopModel.camera is divided by
    # the small-signal interaction): K_I in the model's proportion to it
    k_i = improved.interaction_gain / improved.small_signal_interaction()
    gains = {"interaction_gain": k_i * fit.scale["camera"]}
    # K_M too, unless a static map was fitted at the nominal K_M (its parameters and the
    # motion it predicts belong to that gain)
    if not improved.has_maps("map_command", "map_encoder"):
        gains["motor_velocity_gain"] = improved.motor_velocity_gain * fit.scale["motor"]
    improved = replace(
        improved,
        interaction_gain=gains["interaction_gain"],
        motor_velocity_gain=gains.get("motor_velocity_gain", improved.motor_velocity_gain),
    )
    return improved, gains
