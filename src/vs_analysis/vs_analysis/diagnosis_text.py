"""The diagnosis in words: the misfit's shape, the verdict, the search's progress and the table
`vs analyze diagnose` prints. The numbers come from vs_analysis.scoring and vs_analysis.search;
this module only says them."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from vs_model.effects import Effect
from vs_model.loop import LoopModel

from .frequency import Point
from .scoring import Fit, Scoring
from .search import (
    DELTA_BIC,
    Candidate,
    LatticeAdded,
    Revisited,
    SearchEvent,
    Stepped,
    TradeOff,
    present,
)

if TYPE_CHECKING:
    from .diagnose import DiagnosisResult

STAND_IN = "no named effect"
UNEXPLAINED = (
    "no effect of the catalogue accounts for it. Look for a physical effect outside the "
    "catalogue (a structural resonance, friction, backlash, a filter in the driver), add it "
    "(README: Add an effect of your own) and diagnose again"
)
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
CAVEAT_WHY = (
    "the exposure integrates the motion within each frame, which the motor model predicts"
    " (a 3 ms motor lag at 100 frames/s moves the camera path 1.1 dB at 20 Hz)"
)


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


def path_misfit(s: Scoring, fit: Fit, path: str) -> str:
    """A path's misfit under a fit, in words."""
    return describe_misfit(path, s.paths[path].f, fit.residuals[path], s.points(path))


def far_from_noise(s: Scoring, fit: Fit, k: int) -> str:
    """How far a fit is from noise, in words."""
    return (
        f"chi2 {s.noise_ratio(fit, k):.3g} times what this recording's noise gives"
        f" (chi2/dof {s.chi2_per_dof(fit, k):.3g}; noise alone gives "
        + ", ".join(f"{v:.3g} on the {p} path" for p, v in s.noise.scale.items())
        + ")"
    )


def misfit_after(s: Scoring, fit: Fit, k: int) -> str:
    """The worst path's remaining misfit in words, with how far it is from noise."""
    worst = max(fit.path_chi2, key=lambda p: fit.path_chi2[p])
    return f"{path_misfit(s, fit, worst)}; {far_from_noise(s, fit, k)}"


def effect_text(e: Effect, period: float) -> str:
    """An effect in plain words; a stand-in says that it names no physics."""
    return f"{STAND_IN}: {e.explain(period)}" if e.stand_in else e.explain(period)


def baseline_text(s: Scoring, fit: Fit, error: dict[str, float]) -> str:
    """The progress line of the model as given."""
    return (
        f"baseline: chi2/dof {s.chi2_per_dof(fit, 0):.3g}, error camera "
        f"{error['camera']:.4f}, motor {error['motor']:.4f}"
    )


def event_text(event: SearchEvent) -> str:
    """A progress line for a choice the search made."""
    if isinstance(event, Revisited):
        return f"revisited: {event.chosen} fits better than {event.replaced} beside the others"
    if isinstance(event, Stepped):
        return (
            f"step {len(event.accepted)}: {', '.join(event.accepted)} (refitted together); "
            f"chi2/dof {event.chi2_per_dof:.3g}"
        )
    if isinstance(event, LatticeAdded):
        return (
            f"the readings' lattice: {', '.join(event.accepted)}; chi2/dof {event.chi2_per_dof:.3g}"
        )
    return f"dropped {event.effect}: without it the BIC rises by {event.bic_rise:.3g} only"


def nothing_missing(s: Scoring, fit: Fit) -> str:
    """The explanation when the model as given leaves only noise."""
    return (
        "the model already leaves only measurement noise ("
        f"{far_from_noise(s, fit, 0)}): nothing is missing"
    )


def best_words(
    s: Scoring, best: Candidate, base_fit: Fit, base_error: dict[str, float], twins: list[Candidate]
) -> tuple[str, str]:
    """What the best single effect explains (the evidence, the physics, the error's fall) and,
    separately, what it cannot be told from (empty without twins)."""
    path = best.effect.path
    evidence = path_misfit(s, base_fit, path)
    said = (
        f"{STAND_IN} accounts for the {path} path ({evidence}); {best.effect.explain(s.period)}"
        if best.effect.stand_in
        else f"{evidence}: {best.effect.explain(s.period)}"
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
    return words + twin_words, twin_words


def verdict_text(
    s: Scoring,
    best: Candidate,
    base_fit: Fit,
    words: str,
    twin_words: str,
    best_explained: bool,
    final: tuple[LoopModel, Fit, int, list[str]],
    final_error: dict[str, float],
) -> str:
    """The explanation: the best effect's words when it explains the data alone (with what the
    final model adds), the combination when that explains it, else what remains."""
    model, fit, k, accepted = final
    if best_explained:
        beside = [n for n in accepted if n != best.effect.name]  # the lattice, re-checked
        if not beside:
            return words
        return (
            words
            + f". The final model also has {', '.join(beside)}: "
            + "; ".join(effect_text(present(model, n), s.period) for n in beside)
            + f" (error camera {final_error['camera']:.3g}, motor {final_error['motor']:.3g})"
        )
    if s.explained(fit, k):
        parts = [effect_text(present(model, n), s.period) for n in accepted]
        return (
            f"a combination of {len(accepted)} effects: "
            + "; ".join(parts)
            + f" (the misfit before any effect: {path_misfit(s, base_fit, best.effect.path)})"
            + (twin_words if best.effect.name in accepted else "")
        )
    return (
        "not explained: "
        + misfit_after(s, fit, k)
        + f" after the best additions ({', '.join(accepted) or 'none helped'}); "
        + UNEXPLAINED
    )


def separate_text(pair: frozenset[str], model: LoopModel) -> str:
    """The experiment that separates two effects whose parameters trade off."""
    return SEPARATE_PAIRS.get(pair) or "; ".join(
        f"{n}: {present(model, n).separate}" for n in sorted(pair)
    )


def trade_off_text(t: TradeOff) -> str:
    """A trade-off in one sentence, for the explanation."""
    return (
        f". {t.parameters[0]} and {t.parameters[1]} trade off on this data"
        f" (correlation {t.correlation:.2f}): only {t.determined} ="
        f" {t.value:.4g} +- {t.sd:.2g} is determined; to separate them, {t.separate}"
    )


def residual_text(s: Scoring, best: Candidate, accepted: list[str], final_explained: bool) -> str:
    """What the best effect alone leaves, and whether the final combination explains it."""
    return misfit_after(s, best.fit, best.k) + (
        f"; the combination in 'final' ({', '.join(accepted)}) explains it"
        if final_explained
        else "; " + UNEXPLAINED
    )


def caveat_text(
    camera_effects: Sequence[str], motor_stand_ins: Sequence[str], motor_explained: bool
) -> str:
    """Why camera-path parameters found beside an unexplained or stood-in motor path are
    conditional (empty when they are not)."""
    if camera_effects and not motor_explained:
        return (
            f"the camera-path parameters ({', '.join(camera_effects)}) are conditional on the"
            f" motor model, which leaves the motor path unexplained: {CAVEAT_WHY}, so a"
            " motor-path misfit biases them; model the motor path first"
        )
    if camera_effects and motor_stand_ins:
        return (
            f"the camera-path parameters ({', '.join(camera_effects)}) are conditional on the"
            f" stand-in for the motor path ({', '.join(motor_stand_ins)}): {CAVEAT_WHY}, and a"
            " stand-in is right only where it was measured; once the physical effect is"
            " modelled, diagnose again"
        )
    return ""


def report_text(r: DiagnosisResult) -> str:
    """What `vs analyze diagnose` prints after the search's progress: the ranking, the verdict
    and the final model."""
    lines = [
        f"model: {r.model}",
        f"baseline error: camera {r.baseline_error['camera']:.4f}, "
        f"motor {r.baseline_error['motor']:.4f}",
    ]
    if r.candidates:
        lines.append(
            " rank  effect                path    fitted                        "
            "err_camera  err_motor    dBIC  x noise"
        )
        for i, c in enumerate(r.candidates):
            params = ", ".join(f"{k}={c.params[k]:.4g}" for k in c.fitted) or "-"
            if any(v is None for v in c.uncertainty.values()):
                params += " (not identifiable)"
            elif c.at_bound:
                params += " (at its bound)"
            twin = "  (indistinguishable)" if c.indistinguishable else ""
            if c.stand_in:
                twin = "  (stand-in: no named effect)"
            both = c.error_after_both
            lines.append(
                f" {i + 1:4d}  {c.effect:20s}  {c.path:6s}  {params:29s} "
                f"{both['camera']:10.4f} {both['motor']:10.4f} "
                f"{max(c.delta_bic, 0.0):7.1f} {c.noise_ratio:8.3g}{twin}"
            )
        lines.append(
            " (err: rms of |H_measured / H_model - 1| over the path's points, 0.1 = 10 % in "
            "gain or 6 deg in phase; dBIC: penalised misfit above the best; x noise: chi2 "
            "over what this recording's noise gives, 1 = noise)"
        )
    lines.append(f"explained by the best effect alone: {str(r.explained).lower()}")
    lines.append(r.explanation)
    if r.residual:
        lines.append(f"remaining after the best effect alone: {r.residual}")
    fin = r.final
    if fin.residual:
        lines.append(f"remaining after the combination: {fin.residual}")
    if fin.effects:
        lines.append(
            f"final model: {fin.model}; error camera {fin.error['camera']:.4f}, "
            f"motor {fin.error['motor']:.4f}, {fin.noise_ratio:.3g} times what noise "
            f"gives, explained {str(fin.explained).lower()}"
        )
    return "\n".join(lines)
