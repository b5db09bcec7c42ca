"""One row of the claims table, and the parameters a row names (what the paper does not give)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from vs_control.servo import ServoSettings
from vs_model.loop import LoopModel

from ..offline import sim_model
from .rigs import DEAD_ZONE, FIG10, HOLD, LIMIT_CYCLE_DEAD_ZONE, STEPS, rotational


@dataclass(frozen=True)
class Claim:
    """A claim of the paper, what the project computes for it, and the verdict; the fields are
    the keys of claims.json."""

    id: str
    statement: str
    paper: str
    project: str
    agrees: bool
    why: str
    parameters: Mapping[str, str] = field(default_factory=dict)

    def as_dict(self) -> dict[str, object]:
        """The claims.json row."""
        return {
            "id": self.id,
            "statement": self.statement,
            "paper": self.paper,
            "project": self.project,
            "agrees": bool(self.agrees),
            "why": self.why,
            "parameters": dict(self.parameters),
        }


def design(s: ServoSettings, unit: str = "rad") -> dict[str, str]:
    """K_M and K_I of the settings (per `unit`: rad or mm)."""
    return {
        "K_M": f"{s.motor_velocity_gain:g} {unit}/s per unit",
        "K_I": f"{s.interaction_gain:g} px/{unit}",
    }


def rotational_rig(rig: LoopModel, s: ServoSettings) -> dict[str, str]:
    """The design gains and the rotational rig's dead zone, encoder and marker."""
    counts = rig.effect("encoder_quantization")["counts"]  # type: ignore[index]
    return {
        **design(s),
        "dead zone": f"{rig.effect('dead_zone')['width']:g} units",  # type: ignore[index]
        "encoder": f"{counts:g} counts ({counts / 4:g} pulses x4)",
        "marker and noise": "the sim's defaults (blur, read noise)",
    }


def steps(steps: list[float]) -> dict[str, str]:
    """The reference steps [t0, offset, t1, 0]: out and back."""
    t0, a, t1, _ = steps
    return {"steps": f"{a:+g} px at {t0:g} s, back at {t1:g} s"}


def linear_rig(rig: LoopModel, s: ServoSettings, reference: list[float]) -> dict[str, str]:
    """The design gains (per mm), the stage's direction-dependent gain and the steps."""
    forward = rig.effect("motor_gain")["factor"]  # type: ignore[index]
    return {
        **design(s, "mm"),
        "direction-dependent gain": f"forward {forward:g} x design, backward the design gain",
        **steps(reference),
    }


def rotational_parameters(extra: dict[str, str] | None = None) -> dict[str, str]:
    """The rotational rig, the design gains and the two steps, then the row's own choices."""
    return {**rotational_rig(rotational(100.0), FIG10), **steps(STEPS), **(extra or {})}


def hunt_parameters(extra: dict[str, str]) -> dict[str, str]:
    """The limit-cycle rows: the rig with LIMIT_CYCLE_DEAD_ZONE and the held step, then the
    row's own choices."""
    rig = sim_model(100.0, [f"dead_zone:width={LIMIT_CYCLE_DEAD_ZONE}"])
    width = rig.effect("dead_zone")["width"]  # type: ignore[index]
    return {
        **rotational_rig(rig, FIG10),
        "dead zone": f"{width:g} units (the rig's {DEAD_ZONE:g} is masked by tracker noise)",
        "step": f"+10 px held {HOLD[0]:g} s, the last {HOLD[1]:g} s watched",
        **extra,
    }


def numbers(values: np.ndarray) -> str:
    """Numbers, comma-separated, to 4 significant digits (-0 written 0)."""
    return ", ".join(f"{v:.4g}" for v in np.round(values, 6) + 0.0)
