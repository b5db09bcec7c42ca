"""The monitor's verdict as a /diagnostics status, and the model it offers (no ROS here)."""

from __future__ import annotations

from vs_analysis.monitor import WindowVerdict
from vs_model.loop import LoopModel
from vs_model.modelfile import dumps, loads


def verdict_status(
    verdict: WindowVerdict | None, window_s: float, waiting: str
) -> tuple[str, str, dict[str, object]]:
    """(level, message, values) of the last verdict: `fits` ('true'/'false'), `noise_ratio`
    (chi2 per dof in the units of what noise gives), its `threshold`, `window_s` and the
    window's start and end (s from the excitation's first frame); once the model no longer
    fits, `effect` and each of its parameters as `param.<name>` (its 1-sd uncertainty
    `sd.<name>` where the fit gives one). Before a verdict: ok and
    `waiting` as the message."""
    if verdict is None:
        return "ok", waiting, {"window_s": f"{window_s:.6g}"}
    values: dict[str, object] = {
        "fits": "true" if verdict.fits else "false",
        "noise_ratio": f"{verdict.noise_ratio:.4g}",
        "threshold": f"{verdict.threshold:.4g}",
        "window_s": f"{window_s:.6g}",
        "window_start_s": f"{verdict.start_s:.6g}",
        "window_end_s": f"{verdict.end_s:.6g}",
    }
    if verdict.fits:
        return "ok", f"the design model fits ({verdict.noise_ratio:.3g} of noise)", values
    if verdict.effect is None:
        return (
            "warn",
            f"the design model no longer fits ({verdict.noise_ratio:.3g} of noise)",
            values,
        )
    params = verdict.params or {}
    values["effect"] = verdict.effect
    values.update({f"param.{k}": f"{v:.6g}" for k, v in params.items()})
    sds = verdict.uncertainty or {}
    values.update({f"sd.{k}": f"{v:.3g}" for k, v in sds.items() if v is not None})
    named = ", ".join(f"{k}={v:.3g}" for k, v in params.items())
    message = f"the design model no longer fits: {verdict.effect} {named}".rstrip()
    return "warn", message, values


def model_yaml(model: LoopModel) -> str:
    """A model as model-file YAML (what `vs analyze diagnose --write-model` writes)."""
    return dumps(model)


def model_of_yaml(text: str, name: str) -> LoopModel:
    """The model of model-file YAML text (ModelError if it is not one)."""
    return loads(text, name)
