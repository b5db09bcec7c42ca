"""The visual loop's plant: an actuator seen by an encoder and by a camera, built from effects.

Two paths share one continuous motion (see :mod:`vs_model.discretize`):
- motor: command u[k] -> encoder position (rad), the ZOH discretisation (eq. 2 when nominal);
- centroid: command u[k] -> centroid (pixels), the exposure-averaged discretisation times K_I.
The camera (encoder -> centroid) is their ratio, so both paths stay consistent whatever
effects are added. With the `exposure` effect absent the camera is an ideal sampler (unit gain):
that is the `paper-no-camera` model behind eq. (4).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import lru_cache

import numpy as np

from .discretize import ContinuousMotion, exposure_averaged, sampled
from .effects import Effect, ExposureWindow, MotorParameters
from .errors import ModelError
from .transfer import DiscreteTransfer


@dataclass(frozen=True)
class LoopModel:
    """Frame rate (Hz), nominal K_M (rad/s per unit command), K_I (pixels/rad) and effects."""

    frame_rate: float = 100.0
    motor_velocity_gain: float = 1.0
    interaction_gain: float = 1.0
    effects: tuple[Effect, ...] = field(default_factory=tuple)
    name: str = "custom"

    def __post_init__(self) -> None:
        for label, v in (
            ("frame_rate", self.frame_rate),
            ("motor_velocity_gain", self.motor_velocity_gain),
            ("interaction_gain", self.interaction_gain),
        ):
            if not (np.isfinite(v) and v > 0.0):
                raise ModelError(f"{label} must be a positive number, got {v}")
        names = [e.name for e in self.effects]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ModelError(f"effect listed twice: {', '.join(sorted(dup))}")

    @property
    def period(self) -> float:
        """Frame period T, s."""
        return 1.0 / self.frame_rate

    def effect(self, name: str) -> Effect | None:
        """The effect of that name in this model, if any."""
        return next((e for e in self.effects if e.name == name), None)

    def with_effect(self, effect: Effect) -> LoopModel:
        """This model with the effect added (or replacing the one of the same name)."""
        kept = tuple(e for e in self.effects if e.name != effect.name)
        return replace(self, effects=kept + (effect,))

    def without_effect(self, name: str) -> LoopModel:
        """This model without the named effect."""
        return replace(self, effects=tuple(e for e in self.effects if e.name != name))

    def with_frame_rate(self, frame_rate: float) -> LoopModel:
        """The same physics sampled at another frame rate."""
        return replace(self, frame_rate=float(frame_rate))

    # The physics, gathered from the effects.
    def motor_parameters(self) -> MotorParameters:
        """The continuous actuator after every effect has shaped it."""
        motor = MotorParameters(self.motor_velocity_gain)
        for e in self.effects:
            motor = e.shape_motor(motor)
        return motor

    def motion(self) -> ContinuousMotion:
        """The continuous motion (position first state), after effects reshaping it."""
        motion = self.motor_parameters().motion()
        for e in self.effects:
            motion = e.shape_motion(motion)
        return motion

    def command_lag(self) -> float:
        """Seconds from the sample instant to the command being applied."""
        return sum(e.command_lag() for e in self.effects)

    def exposure_window(self) -> ExposureWindow:
        """The camera's exposure window relative to the sample instant."""
        w = ExposureWindow()
        for e in self.effects:
            w = e.shape_exposure(w, self.period)
        return w

    def frame_exposure_window(self) -> ExposureWindow:
        """The exposure window every image row shares (each row's own lag: `row_lag`)."""
        w = ExposureWindow()
        for e in self.effects:
            w = e.shape_frame_exposure(w, self.period)
        return w

    def row_lag(self, row: np.ndarray | float) -> np.ndarray | float:
        """Seconds by which image row `row` ends its exposure before the rows' shared window
        (`frame_exposure_window`): the effects' row lags added."""
        lags = [e.row_lag(row) for e in self._mapping("row_lag")]
        if not lags:
            return np.zeros_like(np.asarray(row, dtype=float))
        total = lags[0]
        for lag in lags[1:]:
            total = total + lag
        return total

    def frame_lag(self) -> int:
        """Whole frames of centroid latency."""
        return sum(e.frame_lag() for e in self.effects)

    # The static maps, composed in the order the effects are listed.
    def _mapping(self, method: str) -> list[Effect]:
        return [e for e in self.effects if e.overrides(method)]

    def has_maps(self, *methods: str) -> bool:
        """Whether an effect overrides one of the hooks `methods` (a static map, `row_lag`)."""
        return any(e.overrides(m) for e in self.effects for m in methods)

    def map_command(self, u: np.ndarray) -> np.ndarray:
        """The drive the motor receives for commands `u`: every command map in turn."""
        for e in self._mapping("map_command"):
            u = e.map_command(u)
        return u

    def map_encoder(self, position: np.ndarray) -> np.ndarray:
        """The encoder reading of true positions: every encoder map in turn."""
        for e in self._mapping("map_encoder"):
            position = e.map_encoder(position)
        return position

    def image_position(self, position: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Image (x, y) of the marker relative to the centre, pixels, for arm positions (rad):
        K_I position, or each effect's image map in turn, the first seeing the arm's position
        and each next one the position the image so far shows (x over the small-signal pixels
        per rad so far, which it is given as the gain); row offsets add."""
        k = self.interaction_gain
        p = np.asarray(position, dtype=float)
        x: np.ndarray | None = None
        y: np.ndarray | None = None
        for e in self.effects:
            maps_x, maps_y = e.overrides("map_image"), e.overrides("map_image_row")
            if maps_x or maps_y:
                seen = p if x is None else x / k
                if maps_y:
                    row = e.map_image_row(seen)
                    y = row if y is None else y + row
                if maps_x:
                    x = e.map_image(seen, k)
            k = e.small_signal_interaction(k)
        if x is None:
            x = self.interaction_gain * p
        return x, (np.zeros_like(p) if y is None else y)

    def small_signal_interaction(self) -> float:
        """Pixels per rad for small motions (K_I, or the arm radius with `projection`)."""
        k = self.interaction_gain
        for e in self.effects:
            k = e.small_signal_interaction(k)
        return k

    @property
    def loop_gain(self) -> float:
        """The paper's K = T K_M K_I: pixels per unit command per frame (small signals)."""
        return self.period * self.motor_parameters().velocity_gain * self.small_signal_interaction()

    def with_loop_gain(self, k: float) -> LoopModel:
        """The same model with K_I scaled so that loop_gain == k."""
        if not (np.isfinite(k) and k > 0.0):
            raise ModelError(f"loop gain K must be a positive number, got {k}")
        scale = k / self.loop_gain
        return replace(self, interaction_gain=self.interaction_gain * scale)

    # The transfer functions.
    def motor(self) -> DiscreteTransfer:
        """Command u[k] -> encoder position, rad (eq. 2 for the nominal integrator)."""
        return _motor(self)

    def _motor(self) -> DiscreteTransfer:
        return sampled(self.motion(), self.period, self.command_lag())

    def centroid(self) -> DiscreteTransfer:
        """Command u[k] -> centroid, pixels: what the visual loop's controller sees."""
        return _centroid(self)

    def _centroid(self) -> DiscreteTransfer:
        w = self.exposure_window()
        lag = self.command_lag() + w.end_lag
        motion = self.motion()
        h = exposure_averaged(motion, self.period, lag, w.duration)
        return (
            h
            * DiscreteTransfer.delay(self.frame_lag(), self.period)
            * self.small_signal_interaction()
        )

    def camera(self) -> DiscreteTransfer:
        """Encoder position (rad) -> centroid (pixels), divided by K_I: eq. (1) when nominal."""
        return _camera(self)

    def _camera(self) -> DiscreteTransfer:
        return (
            (self.centroid() / self.motor()) * (1.0 / self.small_signal_interaction())
        ).minreal()

    def plant(self) -> DiscreteTransfer:
        """The plant the visual controller is designed for: command -> centroid."""
        return self.centroid()

    def describe(self) -> str:
        """One line: name, frame rate and effects."""
        effects = ", ".join(repr(e) for e in self.effects) or "no effects"
        return f"{self.name} at {self.frame_rate:g} frames/s: {effects}"


# A model is immutable: its transfer functions are computed once (a diagnosis evaluates the
# same few hundred models' responses again and again).
_motor = lru_cache(maxsize=1024)(LoopModel._motor)
_centroid = lru_cache(maxsize=1024)(LoopModel._centroid)
_camera = lru_cache(maxsize=1024)(LoopModel._camera)
