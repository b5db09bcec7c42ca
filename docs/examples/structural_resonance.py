"""An effect of your own: a structural resonance of the arm (not in the catalogue).

The velocity answers the command through a lightly damped second-order mode,
v = K_M w^2 / (s^2 + 2 zeta w s + w^2) u, in series with the rest of the motor path. One class,
registered: the simulator (`vs simulate`, the sim node's `effects` parameter), model files,
`--add` and `vs analyze diagnose` then all know it as `structural_resonance`. Make it importable
and name it in VS_EFFECT_MODULES:

    PYTHONPATH=docs/examples VS_EFFECT_MODULES=structural_resonance vs analyze diagnose BAG

(or declare it under the entry-point group `vs_model.effects` in your package's setup.py).
"""

from __future__ import annotations

import math

import numpy as np

from vs_model.discretize import ContinuousMotion
from vs_model.effects import Effect, Param, register


@register
class StructuralResonance(Effect):
    """The arm's velocity follows the drive through a mode at f_hz with damping ratio `damping`."""

    name = "structural_resonance"
    path = "motor"
    params = (
        Param("f_hz", "Hz", 30.0, 0.0, 1e5),
        Param("damping", "", 0.2, 0.0, 10.0),
    )
    summary = "a lightly damped mode between the drive and the arm"
    separate = "a velocity step: a resonance rings at f_hz, a lag does not"

    def shape_motion(self, motion: ContinuousMotion) -> ContinuousMotion:
        # the drive reaches the rest of the motor path (K_M, any lag) through the mode
        w, z = 2 * math.pi * self["f_hz"], self["damping"]
        mode = np.array([[0.0, 1.0], [-w * w, -2 * z * w]])
        return motion.driven_through(mode, np.array([0.0, w * w]), np.array([1.0, 0.0]))

    def fit_bounds(self, period: float, command_peak: float) -> dict[str, tuple[float, float]]:
        return {"f_hz": (0.05 / period, 0.6 / period), "damping": (0.02, 1.0)}

    def explain(self, period: float) -> str:
        return (
            f"a structural resonance at {self['f_hz']:.3g} Hz with damping {self['damping']:.2g}: "
            "the gain rises towards it and the phase drops through it"
        )
