"""Pure discrete-time loop models: polynomials in z^-1, camera and motor effects, composition,
frequency response and model files."""

from .discretize import ContinuousMotion, exposure_averaged, hat_fir, sampled
from .effects import EFFECTS, Effect, ExposureWindow, MotorParameters, make_effect, parse_effect
from .errors import ModelError
from .loop import LoopModel
from .modelfile import builtin, load, save
from .transfer import DiscreteTransfer

__all__ = [
    "EFFECTS",
    "ContinuousMotion",
    "DiscreteTransfer",
    "Effect",
    "ExposureWindow",
    "LoopModel",
    "ModelError",
    "MotorParameters",
    "builtin",
    "exposure_averaged",
    "hat_fir",
    "load",
    "make_effect",
    "parse_effect",
    "sampled",
    "save",
]
