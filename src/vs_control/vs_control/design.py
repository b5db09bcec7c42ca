"""The `vs design` job as a pure function: a model in, a controller and its JSON contract out."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from vs_model.errors import ModelError
from vs_model.loop import LoopModel

from .synthesis import UNIT_DAMPING, Controller, deadbeat, rst


@dataclass(frozen=True)
class DesignRequest:
    """What the user asked `vs design` for."""

    kind: str
    reference: str = "step"
    natural_period: float | None = 10.0
    natural_frequency: float | None = None
    damping: float = UNIT_DAMPING
    integrator: bool = False
    cancel_radius: float = 0.9


def design(model: LoopModel, request: DesignRequest) -> Controller:
    """Synthesise the requested controller for the model's command-to-centroid plant."""
    plant = model.plant()
    if request.kind == "deadbeat":
        return deadbeat(plant, request.reference, request.cancel_radius)
    if request.kind == "rst":
        return rst(
            plant,
            natural_frequency=request.natural_frequency,
            natural_period=request.natural_period,
            damping=request.damping,
            integrator=request.integrator,
            cancel_radius=request.cancel_radius,
        )
    raise ModelError(f"unknown controller '{request.kind}' (known: deadbeat, rst)")


def poles_json(poles: np.ndarray) -> list[dict[str, float]]:
    """Poles as {re, im, abs}, largest first."""
    order = np.argsort(-np.abs(poles), kind="stable")
    return [
        {"re": float(np.real(p)), "im": float(np.imag(p)), "abs": float(abs(p))}
        for p in poles[order]
    ]


def settling_samples(
    controller: Controller, plant_model: LoopModel, tol: float = 1e-9
) -> int | None:
    """Samples after which the closed-loop step response stays within tol of its final value."""
    if not controller.is_stable(plant_model.plant()):
        return None
    y = controller.closed_loop(plant_model.plant()).step(4000)
    final = y[-1]
    outside = np.flatnonzero(np.abs(y - final) > tol * max(abs(final), 1.0))
    return int(outside[-1]) + 1 if outside.size else 0


def design_json(
    controller: Controller,
    model: LoopModel,
    request: DesignRequest,
    evaluate_on: LoopModel | None = None,
) -> dict[str, Any]:
    """The DESIGN.md contract: S, R, T ascending in z^-1, closed-loop poles, and context (the
    JSON document `vs design --json` writes)."""
    k = model.loop_gain
    poles = controller.poles()
    out: dict[str, Any] = {
        "controller": request.kind,
        "model": model.describe(),
        "fs": model.frame_rate,
        "gain": k,
        "reference": request.reference if request.kind == "deadbeat" else "step",
        "S": controller.s.tolist(),
        "R": controller.r.tolist(),
        "T": controller.t.tolist(),
        "poles": poles_json(poles),
        "stable": controller.is_stable(),
        "integrators": controller.integrators(),
        "settling_samples": settling_samples(controller, model),
        "difference_equation": controller.difference_equation(k),
    }
    if request.kind == "rst":
        wn = request.natural_frequency or 1.0 / ((request.natural_period or 10.0) * model.period)
        out["natural_frequency"] = wn
        out["damping"] = request.damping
    if evaluate_on is not None:
        p = controller.poles(evaluate_on.plant())
        out["evaluated_on"] = {
            "model": evaluate_on.describe(),
            "poles": poles_json(p),
            "stable": controller.is_stable(evaluate_on.plant()),
        }
    return out
