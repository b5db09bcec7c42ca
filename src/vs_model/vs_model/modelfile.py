"""Model files (YAML) and the built-in models `paper` and `paper-no-camera`.

A model file::

    frame_rate: 100            # Hz
    motor_velocity_gain: 1.0   # K_M, rad/s per unit command
    interaction_gain: 1.0      # K_I, pixels per rad
    effects:
      - {effect: exposure, fraction: 1.0}
      - {effect: delay, seconds: 0.0013}
"""

from __future__ import annotations

from pathlib import Path

import yaml

from .effects import ExposureAveraging, make_effect
from .errors import ModelError
from .loop import LoopModel

BUILTIN = ("paper", "paper-no-camera")
_KEYS = ("frame_rate", "motor_velocity_gain", "interaction_gain", "effects")


def builtin(name: str, frame_rate: float = 100.0) -> LoopModel:
    """`paper`: eq. (1) and (2); `paper-no-camera`: eq. (2) with the camera a unit gain."""
    if name == "paper":
        return LoopModel(frame_rate, effects=(ExposureAveraging(fraction=1.0),), name=name)
    if name == "paper-no-camera":
        return LoopModel(frame_rate, effects=(), name=name)
    raise ModelError(f"unknown built-in model '{name}' (built-in: {', '.join(BUILTIN)})")


def from_dict(data: object, name: str = "custom") -> LoopModel:
    """A model from the parsed contents of a model file."""
    if not isinstance(data, dict):
        raise ModelError("a model file must be a mapping with 'effects' and optional gains")
    unknown = [k for k in data if k not in _KEYS]
    if unknown:
        raise ModelError(f"unknown key '{unknown[0]}' in model file (known: {', '.join(_KEYS)})")
    entries = data.get("effects") or []
    if not isinstance(entries, list):
        raise ModelError("'effects' must be a list of {effect: NAME, PARAM: VALUE} entries")
    effects = []
    for entry in entries:
        if not isinstance(entry, dict) or "effect" not in entry:
            raise ModelError(f"effect entry {entry!r} must be a mapping with an 'effect' key")
        params = {k: v for k, v in entry.items() if k != "effect"}
        effects.append(make_effect(str(entry["effect"]), **params))
    try:
        gains = {k: float(data[k]) for k in _KEYS[:3] if k in data}
    except (TypeError, ValueError) as exc:
        raise ModelError(f"model gains must be numbers ({exc})") from None
    return LoopModel(effects=tuple(effects), name=name, **gains)


def to_dict(model: LoopModel) -> dict[str, object]:
    """The model as the contents of a model file."""
    return {
        "frame_rate": model.frame_rate,
        "motor_velocity_gain": model.motor_velocity_gain,
        "interaction_gain": model.interaction_gain,
        "effects": [e.to_dict() for e in model.effects],
    }


def load(spec: str, frame_rate: float | None = None) -> LoopModel:
    """A built-in name or a YAML file; `frame_rate` (Hz) overrides the file's when given."""
    if spec in BUILTIN:
        return builtin(spec, frame_rate or 100.0)
    path = Path(spec)
    if not path.is_file():
        raise ModelError(
            f"model '{spec}' is neither a built-in ({', '.join(BUILTIN)}) nor a readable file"
        )
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ModelError(f"cannot read model file {spec}: {first}") from None
    model = from_dict(data, name=path.stem)
    return model.with_frame_rate(frame_rate) if frame_rate else model


def dumps(model: LoopModel) -> str:
    """The model as model-file YAML text."""
    return yaml.safe_dump(to_dict(model), sort_keys=False)


def loads(text: str, name: str) -> LoopModel:
    """The model of model-file YAML text (ModelError if it is not one)."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ModelError(f"the {name} model is not YAML: {str(exc).splitlines()[0]}") from None
    return from_dict(data, name=name)


def save(model: LoopModel, path: str | Path) -> None:
    """Write the model as a YAML model file."""
    Path(path).write_text(dumps(model))
