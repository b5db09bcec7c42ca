"""The catalogue of physical effects (names as in DESIGN.md), each defined in one place.

An effect contributes to the linear loop model (motor dynamics, command lag, exposure window,
frame lag) and, where it is nonlinear, provides the static map the simulator applies. The
model, the simulator and the diagnosis all build on these classes, so an effect switched on in
the simulator is the same object the analysis later fits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from .discretize import ContinuousMotion
from .errors import ModelError
from .testbed import TESTBED


@dataclass(frozen=True)
class Param:
    """One parameter of an effect: SI unit, default and admissible range."""

    name: str
    unit: str
    default: float
    low: float = 0.0
    high: float = math.inf
    low_inclusive: bool = False
    integer: bool = False
    doc: str = ""

    def check(self, effect: str, value: object) -> float:
        """The value as a float, or a ModelError naming the problem."""
        try:
            v = float(value)  # type: ignore[arg-type]  # any input: float() is the check
        except (TypeError, ValueError):
            raise ModelError(f"{effect}.{self.name} must be a number, got {value!r}") from None
        if not math.isfinite(v):
            raise ModelError(f"{effect}.{self.name} must be finite, got {value!r}")
        if self.integer and v != round(v):
            raise ModelError(f"{effect}.{self.name} must be a whole number, got {value!r}")
        if v < self.low or (v == self.low and not self.low_inclusive):
            rel = ">=" if self.low_inclusive else ">"
            raise ModelError(
                f"{effect}.{self.name} must be {rel} {self.low:g} {self.unit}, got {v:g}"
            )
        if v > self.high:
            raise ModelError(
                f"{effect}.{self.name} must be <= {self.high:g} {self.unit}, got {v:g}"
            )
        return v


@dataclass(frozen=True)
class MotorParameters:
    """Continuous actuator: velocity gain K_M (rad/s per unit command) and a first-order lag."""

    velocity_gain: float
    lag_time_constant: float = 0.0

    def motion(self) -> ContinuousMotion:
        """State-space K_M / s, or K_M / (s (1 + tau s)) with states (position, velocity)."""
        k, tau = self.velocity_gain, self.lag_time_constant
        if tau == 0.0:
            return ContinuousMotion(np.zeros((1, 1)), np.array([[k]]), np.array([1.0]))
        a = np.array([[0.0, 1.0], [0.0, -1.0 / tau]])
        return ContinuousMotion(a, np.array([[0.0], [k / tau]]), np.array([1.0, 0.0]))


@dataclass(frozen=True)
class ExposureWindow:
    """The camera integrates over [t_s - end_lag - duration, t_s - end_lag], t_s the sample instant.

    duration = 0 is an ideal instantaneous sampler.
    """

    end_lag: float = 0.0
    duration: float = 0.0


class Effect:
    """Base of all effects. Subclasses set the class attributes and override contributions."""

    name: ClassVar[str]
    path: ClassVar[str]  # "camera" or "motor"
    linear: ClassVar[bool] = True
    params: ClassVar[tuple[Param, ...]] = ()
    summary: ClassVar[str] = ""
    separate: ClassVar[str] = ""  # the experiment that tells this effect from look-alikes
    # A stand-in is a generic shape, not a named physical effect: the diagnosis uses it only
    # where no named effect comes near it, and says so.
    stand_in: ClassVar[bool] = False
    # What the diagnosis' noise bootstrap may resample as noise, in words ("" for nothing):
    # such an effect is offered once more after the model is explained without it.
    seen_as_noise: ClassVar[str] = ""

    def __init__(self, **values: object) -> None:
        known = {p.name: p for p in self.params}
        for key in values:
            if key not in known:
                names = ", ".join(known) or "none"
                raise ModelError(f"effect '{self.name}' has no parameter '{key}' (it has: {names})")
        self.values = {
            p.name: p.check(self.name, values.get(p.name, p.default)) for p in self.params
        }

    def __getitem__(self, key: str) -> float:
        return self.values[key]

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v:g}" for k, v in self.values.items())
        return f"{type(self).__name__}({args})"

    def __eq__(self, other: object) -> bool:
        return type(other) is type(self) and other.values == self.values

    def __hash__(self) -> int:
        return hash((self.name, tuple(self.values.items())))

    def to_dict(self) -> dict[str, object]:
        """The effect as a model-file entry."""
        return {"effect": self.name, **self.values}

    def with_values(self, **values: float) -> Effect:
        """A copy with some parameters changed."""
        return type(self)(**{**self.values, **values})

    def overrides(self, method: str) -> bool:
        """Whether this effect replaces the base Effect's `method` (a static map, a hook)."""
        return getattr(type(self), method) is not getattr(Effect, method)

    # Diagnosis: what to fit, and the fitted effect in plain words.
    def fit_bounds(self, period: float, command_peak: float) -> dict[str, tuple[float, float]]:
        """Ranges (SI) the diagnosis searches for the free parameters; the others stay fixed.

        `period` is the frame period (s), `command_peak` the largest |command| recorded.
        """
        return {}

    def explain(self, period: float) -> str:
        """What this effect, with these values, does physically (one sentence)."""
        return self.summary

    def separate_from(self, other: Effect) -> str:
        """The experiment that tells this effect from `other` when their fitted parameters
        trade off ("" when this effect knows none; then each effect's own `separate`)."""
        return ""

    def read_off(self, encoder: np.ndarray) -> dict[str, float] | None:
        """Parameters the recorded encoder readings show directly, not fitted (the
        diagnosis adds them to this effect's values); None when the readings show that the
        effect is absent."""
        return {}

    # Contributions to the linear model; the default is none.
    def shape_motor(self, motor: MotorParameters) -> MotorParameters:
        """Change the continuous actuator."""
        return motor

    def shape_motion(self, motion: ContinuousMotion) -> ContinuousMotion:
        """Change the continuous motion itself (any linear dynamics; position the first state)."""
        return motion

    def command_lag(self) -> float:
        """Seconds added between the sample instant and the command taking effect."""
        return 0.0

    def shape_exposure(self, window: ExposureWindow, period: float) -> ExposureWindow:
        """Change the camera's exposure window (at the marker's image row)."""
        return window

    def shape_frame_exposure(self, window: ExposureWindow, period: float) -> ExposureWindow:
        """Change the exposure window every image row shares (the simulator renders each
        row's own lag, `row_lag`, on top); by default the whole `shape_exposure`."""
        return self.shape_exposure(window, period)

    def row_lag(self, row: np.ndarray | float) -> np.ndarray | float:
        """Seconds by which image row `row` ends its exposure before the rows' shared
        window does (a rolling shutter); 0 for every row by default."""
        return 0.0

    def frame_lag(self) -> int:
        """Whole frames added before the centroid is available."""
        return 0

    def small_signal_interaction(self, interaction_gain: float) -> float:
        """Pixels per rad for small motions."""
        return interaction_gain

    # Static maps for the simulator (identity unless the effect is nonlinear).
    def map_command(self, u: np.ndarray) -> np.ndarray:
        """Effective drive from the command (dead zone, asymmetry, saturation)."""
        return u

    def map_encoder(self, position: np.ndarray) -> np.ndarray:
        """Encoder reading from the true position."""
        return position

    def map_image(self, position: np.ndarray, interaction_gain: float) -> np.ndarray:
        """Image position (pixels, relative to the centre) from the arm position and K_I
        (after an earlier image map: from the position the image so far shows and the pixels
        per rad it has, LoopModel.image_position)."""
        return interaction_gain * position

    def map_image_row(self, position: np.ndarray) -> np.ndarray:
        """Image row offset (pixels) of the marker from the arm position (as `map_image`
        sees it); the offsets of several effects add."""
        return np.zeros_like(np.asarray(position, dtype=float))


class ExposureAveraging(Effect):
    """The centroid is the mean of the motion during an exposure of `fraction` frame periods."""

    name = "exposure"
    path = "camera"
    params = (Param("fraction", "of the frame period", 1.0, 0.0, 1.0),)
    summary = "exposure lasting a fraction of the frame period (1 = the paper's eq. 1)"

    separate = "change the exposure time and repeat: the effect scales with the exposure"

    def fit_bounds(self, period: float, command_peak: float) -> dict[str, tuple[float, float]]:
        return {"fraction": (0.02, 1.0)}

    def explain(self, period: float) -> str:
        d = self["fraction"] * period
        return (
            f"the image integrates the motion over {d * 1e3:.3g} ms ({self['fraction']:.2f} of "
            "the frame period): a shorter exposure than eq. (1) assumes, so less gain loss and "
            "less phase lag"
        )

    def shape_exposure(self, window: ExposureWindow, period: float) -> ExposureWindow:
        return replace(window, duration=self["fraction"] * period)


class TransportDelay(Effect):
    """The exposure ends `seconds` before the encoder is sampled."""

    name = "delay"
    path = "camera"
    params = (Param("seconds", "s", 1e-3, 0.0, 1.0),)
    summary = "time between the end of the exposure and the encoder sample"

    separate = (
        "repeat at another frame rate: a transport delay keeps its seconds, a frame delay its "
        "frames, an exposure its fraction of the period"
    )

    def fit_bounds(self, period: float, command_peak: float) -> dict[str, tuple[float, float]]:
        return {"seconds": (0.0, 3.0 * period)}

    def explain(self, period: float) -> str:
        return (
            f"a transport delay of {self['seconds'] * 1e3:.3g} ms between the end of the "
            "exposure and the encoder sample"
        )

    def shape_exposure(self, window: ExposureWindow, period: float) -> ExposureWindow:
        return replace(window, end_lag=window.end_lag + self["seconds"])

    def separate_from(self, other: Effect) -> str:
        if isinstance(other, ExposureAveraging):
            return (
                "excite closer to the Nyquist frequency or record at a higher frame rate: both"
                " lag the phase by the same d + a T/2 (d the delay, a the exposure fraction, T"
                " the frame period), but only the exposure's averaging shapes the gain,"
                " |1 - a/2 + (a/2) exp(-j 2 pi f T)| on the frame-sampled motion, which departs"
                " from eq. (1)'s as f T grows"
            )
        if isinstance(other, MotorLag):
            return (
                "a step response: a delay shifts it, a lag rounds it (or the motor path's phase"
                " alone: only the lag is on it)"
            )
        return ""


class FrameDelay(Effect):
    """The centroid of a frame reaches the loop `frames` frames late."""

    name = "frame_delay"
    path = "camera"
    params = (Param("frames", "frames", 1.0, 0.0, 100.0, integer=True),)
    summary = "whole frames of latency in image transfer or processing"

    separate = TransportDelay.separate

    def fit_bounds(self, period: float, command_peak: float) -> dict[str, tuple[float, float]]:
        return {"frames": (1.0, 3.0)}

    def explain(self, period: float) -> str:
        n = int(self["frames"])
        plural = "s" if n != 1 else ""
        return (
            f"{n} whole frame{plural} ({n * period * 1e3:.3g} ms) of latency before the "
            "centroid is available"
        )

    def frame_lag(self) -> int:
        return int(self["frames"])


class RollingShutter(Effect):
    """Rows expose one after another; the last row ends at the sample instant."""

    name = "rolling_shutter"
    path = "camera"
    params = (
        Param("line_time", "s", 1e-5, 0.0, 1e-2),
        Param("row", "pixel row of the marker", 128.0, 0.0, 1e5, low_inclusive=True, integer=True),
        Param("rows", "rows in the image", 256.0, 1.0, 1e5, low_inclusive=True, integer=True),
    )
    summary = "row-by-row exposure: a delay that depends on the marker's row"

    separate = (
        "move the marker to another image row: only a rolling shutter's lag changes with the row"
    )

    def fit_bounds(self, period: float, command_peak: float) -> dict[str, tuple[float, float]]:
        return {"line_time": (1e-9, 3.0 * period / max(self["rows"] - 1.0 - self["row"], 1.0))}

    def explain(self, period: float) -> str:
        lag = float(self.row_lag(self["row"]))
        return (
            f"a rolling shutter of {self['line_time'] * 1e6:.3g} us per row: the marker's row "
            f"({self['row']:.0f}) ends its exposure {lag * 1e3:.3g} ms before the sample"
        )

    def __init__(self, **values: object) -> None:
        super().__init__(**values)
        if self["row"] >= self["rows"]:
            raise ModelError(f"rolling_shutter.row must be < rows ({self['rows']:g})")

    def row_lag(self, row: np.ndarray | float) -> np.ndarray | float:
        """Seconds by which image row `row` ends its exposure before the sample instant."""
        return (self["rows"] - 1.0 - np.asarray(row, dtype=float)) * self["line_time"]

    def shape_exposure(self, window: ExposureWindow, period: float) -> ExposureWindow:
        return replace(window, end_lag=window.end_lag + float(self.row_lag(self["row"])))

    def shape_frame_exposure(self, window: ExposureWindow, period: float) -> ExposureWindow:
        return window  # each row's lag is its own (row_lag)


class MotorGain(Effect):
    """The actuator's velocity gain is `factor` times the nominal K_M."""

    name = "motor_gain"
    path = "motor"
    params = (Param("factor", "", 1.0, 0.0, 1e3),)
    summary = "velocity gain different from the nominal K_M"

    separate = "a constant-command move timed with the encoder (vs launch calibrate)"

    def fit_bounds(self, period: float, command_peak: float) -> dict[str, tuple[float, float]]:
        return {"factor": (0.1, 10.0)}

    def explain(self, period: float) -> str:
        return f"the actuator's velocity gain is {self['factor']:.3g} times the nominal K_M"

    def shape_motor(self, motor: MotorParameters) -> MotorParameters:
        return replace(motor, velocity_gain=motor.velocity_gain * self["factor"])


class MotorLag(Effect):
    """First-order velocity response: K_M / (s (1 + tau s))."""

    name = "motor_lag"
    path = "motor"
    params = (Param("tau", "s", 1e-3, 0.0, 10.0),)
    summary = "first-order lag of the actuator's velocity"

    separate = (
        "a velocity step or a higher frequency: a lag rounds the velocity's rise, a delay shifts it"
    )

    def fit_bounds(self, period: float, command_peak: float) -> dict[str, tuple[float, float]]:
        return {"tau": (0.0, 20.0 * period)}

    def explain(self, period: float) -> str:
        tau = self["tau"]
        corner = f" (corner at {1.0 / (2 * math.pi * tau):.3g} Hz)" if tau > 0 else ""
        return (
            f"the actuator's velocity follows the command with a first-order lag of "
            f"{tau * 1e3:.3g} ms{corner}"
        )

    def shape_motor(self, motor: MotorParameters) -> MotorParameters:
        return replace(motor, lag_time_constant=self["tau"])


class MotorDynamics(Effect):
    """Stand-in: the drive reaches the motion through w^2 / (s^2 + 2 damping w s + w^2),
    w = 2 pi f_hz, in series with the rest of the motor path (unit gain at DC)."""

    name = "motor_dynamics"
    path = "motor"
    stand_in = True
    params = (
        Param("f_hz", "Hz", 30.0, 0.0, 1e6),
        Param("damping", "", 0.2, 0.0, 100.0),
    )
    summary = "second-order dynamics between the drive and the motion (no named effect)"
    separate = (
        "a velocity step: an underdamped response rings at f_hz; then model the physical cause"
    )

    def fit_bounds(self, period: float, command_peak: float) -> dict[str, tuple[float, float]]:
        return {"f_hz": (0.05 / period, 1.0 / period), "damping": (0.02, 2.0)}

    def explain(self, period: float) -> str:
        f, z = self["f_hz"], self["damping"]
        if z < 1.0:
            shape = (
                f"a mode at {f:.3g} Hz with damping ratio {z:.2g} (a structural resonance, "
                "a compliant coupling, a driver's resonant filter)"
            )
        else:
            r = z - math.sqrt(z * z - 1.0)
            shape = (
                f"two real poles at {f * r:.3g} and {f / r:.3g} Hz (two lags, a driver's "
                "low-pass filter)"
            )
        return (
            f"the motion answers the drive as if through second-order dynamics, {shape}; a "
            "stand-in, not the physics: find the cause, model it (README: Add an effect of your"
            " own) and diagnose again"
        )

    def shape_motion(self, motion: ContinuousMotion) -> ContinuousMotion:
        w, z = 2.0 * math.pi * self["f_hz"], self["damping"]
        mode = np.array([[0.0, 1.0], [-w * w, -2.0 * z * w]])
        return motion.driven_through(mode, np.array([0.0, w * w]), np.array([1.0, 0.0]))


class ComputeDelay(Effect):
    """The command computed from the sample at kT is applied at kT + seconds."""

    name = "compute_delay"
    path = "motor"
    params = (Param("seconds", "s", 1e-3, 0.0, 1.0),)
    summary = "time from the sample to the command being applied"

    separate = "stamp the command where the driver applies it: the gap is the compute delay"

    def fit_bounds(self, period: float, command_peak: float) -> dict[str, tuple[float, float]]:
        return {"seconds": (0.0, 2.0 * period)}

    def explain(self, period: float) -> str:
        return (
            f"the command takes effect {self['seconds'] * 1e3:.3g} ms after the sample "
            "(computation and transfer)"
        )

    def command_lag(self) -> float:
        return self["seconds"]


class DeadZone(Effect):
    """No motion for |u| < width; beyond it the drive is u - width sign(u)."""

    name = "dead_zone"
    path = "motor"
    linear = False
    params = (Param("width", "command units", 0.05, 0.0, 1e6),)
    summary = "minimum command below which the motor does not move"

    separate = "repeat with several amplitudes: a dead zone costs most gain at small commands"

    def fit_bounds(self, period: float, command_peak: float) -> dict[str, tuple[float, float]]:
        return {"width": (0.0, 0.9 * command_peak)}

    def explain(self, period: float) -> str:
        return (
            f"commands smaller than {self['width']:.3g} do not move the motor (a dead zone): "
            "the gain depends on the command's amplitude"
        )

    def map_command(self, u: np.ndarray) -> np.ndarray:
        w = self["width"]
        drive: np.ndarray = np.sign(u) * np.maximum(np.abs(u) - w, 0.0)
        return drive


class AsymmetricGain(Effect):
    """Negative commands drive `ratio` times as hard as positive ones."""

    name = "asymmetric_gain"
    path = "motor"
    linear = False
    params = (Param("ratio", "", 1.2, 0.0, 100.0),)
    summary = "direction-dependent velocity gain"

    separate = "constant-command moves in both directions: the velocities differ by the ratio"

    def fit_bounds(self, period: float, command_peak: float) -> dict[str, tuple[float, float]]:
        return {"ratio": (0.2, 5.0)}

    def explain(self, period: float) -> str:
        return (
            f"negative commands drive {self['ratio']:.3g} times as hard as positive ones "
            "(even harmonics, a bias in the command)"
        )

    def map_command(self, u: np.ndarray) -> np.ndarray:
        return np.where(u < 0.0, self["ratio"] * u, u)


class Saturation(Effect):
    """The drive is clipped to +/- limit."""

    name = "saturation"
    path = "motor"
    linear = False
    params = (Param("limit", "command units", 1.0, 0.0, 1e9),)
    summary = "the amplifier cannot drive harder than a limit"

    separate = "repeat with several amplitudes: saturation costs gain at large commands only"

    def fit_bounds(self, period: float, command_peak: float) -> dict[str, tuple[float, float]]:
        return {"limit": (0.05 * command_peak, command_peak)}

    def explain(self, period: float) -> str:
        return f"the drive is clipped at +/-{self['limit']:.3g}: large commands lose gain"

    def map_command(self, u: np.ndarray) -> np.ndarray:
        drive: np.ndarray = np.clip(u, -self["limit"], self["limit"])
        return drive


class EncoderQuantization(Effect):
    """The encoder reads whole counts: `counts` per revolution (500 pulses x4 = 2000)."""

    name = "encoder_quantization"
    path = "motor"
    linear = False
    params = (
        Param(
            "counts", "counts per revolution", float(TESTBED.encoder_counts), 0.0, 1e9, integer=True
        ),
    )
    summary = "encoder resolution"

    separate = "a slow ramp: the encoder advances in steps of one count"
    seen_as_noise = "the readings' lattice"

    def read_off(self, encoder: np.ndarray) -> dict[str, float] | None:
        """The counts per revolution the readings lie on (none: no lattice, no effect)."""
        counts = lattice_counts(encoder)
        return None if counts is None else {"counts": counts}

    def explain(self, period: float) -> str:
        return (
            f"the encoder reads whole counts of {360.0 / self['counts']:.3g} deg "
            f"({self['counts']:.0f} counts per revolution)"
        )

    def map_encoder(self, position: np.ndarray) -> np.ndarray:
        q = 2.0 * math.pi / self["counts"]
        return np.floor(np.asarray(position) / q + 0.5) * q


def lattice_counts(encoder: np.ndarray) -> float | None:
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


class Projection(Effect):
    """The marker sits on an arm of `radius` pixels: image position = radius sin(angle)."""

    name = "projection"
    path = "camera"
    linear = False
    params = (Param("radius", "pixels", 100.0, 0.0, 1e6),)
    summary = "marker on a rotating arm seen in the image plane (sine, not angle)"

    separate = "repeat with larger amplitudes: the gain falls as 2 J1(A)/A ~ 1 - A^2/8"

    def explain(self, period: float) -> str:
        return (
            f"the marker moves on an arm of {self['radius']:.3g} px: the image shows "
            "radius sin(angle), so the gain falls with the amplitude"
        )

    def small_signal_interaction(self, interaction_gain: float) -> float:
        return self["radius"]

    def map_image(self, position: np.ndarray, interaction_gain: float) -> np.ndarray:
        x: np.ndarray = self["radius"] * np.sin(position)
        return x

    def map_image_row(self, position: np.ndarray) -> np.ndarray:
        y: np.ndarray = self["radius"] * (1.0 - np.cos(position))
        return y


EFFECTS: dict[str, type[Effect]] = {
    cls.name: cls
    for cls in (
        ExposureAveraging,
        TransportDelay,
        FrameDelay,
        MotorGain,
        MotorLag,
        DeadZone,
        AsymmetricGain,
        Saturation,
        EncoderQuantization,
        RollingShutter,
        Projection,
        ComputeDelay,
        MotorDynamics,
    )
}


def register(cls: type[Effect]) -> type[Effect]:
    """Add an effect class to the catalogue (usable as a decorator): the simulator, the model
    files, `--add` and the diagnosis then all know it by `cls.name`."""
    if not getattr(cls, "name", "") or cls.path not in ("camera", "motor"):
        raise ModelError("an effect needs a name and a path ('camera' or 'motor')")
    EFFECTS[cls.name] = cls
    return cls


def make_effect(name: str, **values: object) -> Effect:
    """An effect from its catalogue name, or a ModelError listing the known names."""
    cls = EFFECTS.get(name)
    if cls is None:
        raise ModelError(f"unknown effect '{name}' (known: {', '.join(EFFECTS)})")
    return cls(**values)


def parse_effect(spec: str) -> Effect:
    """An effect from 'NAME' or 'NAME:PARAM=VALUE,...' (the `--add` syntax)."""
    name, _, rest = spec.partition(":")
    values: dict[str, object] = {}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        key, eq, value = item.partition("=")
        if not eq:
            cls = EFFECTS.get(name.strip())
            if cls is None or len(cls.params) == 0:
                raise ModelError(f"bad effect parameter '{item}' in '{spec}' (use NAME=VALUE)")
            key, value = cls.params[0].name, item
        values[key.strip()] = value.strip()
    return make_effect(name.strip(), **values)


PLUGIN_GROUP = "vs_model.effects"


def load_plugins() -> list[str]:
    """Register user effects: modules named in VS_EFFECT_MODULES (comma-separated, imported; they
    call `register`) and entry points of the group `vs_model.effects`. Returns the names
    registered; a plugin that fails to load is reported on stderr and skipped."""
    import importlib
    import os
    import sys
    from importlib.metadata import entry_points

    names = []
    for module in filter(None, os.environ.get("VS_EFFECT_MODULES", "").split(",")):
        before = set(EFFECTS)
        try:
            importlib.import_module(module.strip())  # the module registers its effects
        except Exception as exc:
            print(f"vs: warning: effect module {module} not loaded: {exc}", file=sys.stderr)
        names += sorted(set(EFFECTS) - before)
    for ep in entry_points(group=PLUGIN_GROUP):
        try:
            names.append(register(ep.load()).name)
        except Exception as exc:  # a broken plugin must not break the toolkit
            print(f"vs: warning: effect plugin {ep.name} not loaded: {exc}", file=sys.stderr)
    return names


load_plugins()
