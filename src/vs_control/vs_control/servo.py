"""Image-based visual servoing as pure code: reference and centroid in pixels, command out.

A lost marker (NaN centroid) never becomes a command: the servo outputs `safe_output` (zero:
the motor stops) and, on the next valid centroid, restarts the law bumplessly from that
measurement, so the integrator does not act on errors it did not see. A centroid so far out
that the law's command overflows (not finite, e.g. 1e308 px with no command limit) is treated
alike: safe output, status 'lost', the law restarted on the next centroid. The same while the
actuator is stopped (`hold`): the law does not wind up against a motor that cannot move.

A frame the servo never saw (skipped by a busy tracker, lost on the way) is not a frame
without motion: the actuator held the last command through its instant. `update(y, missed=n)`
first steps the law over the n missed instants with that held command and the design plant's
prediction of the centroid (A y = B u of the controller's plant), so the law's histories are
those of the plant; without it a deadbeat, whose commands alternate in a transient, reads the
held command's extra frame as its own plan and overshoots (377 % seen live at 100 frames/s).
At most MAX_MISSED instants are bridged; a longer gap restarts the law from the measurement.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from vs_model.effects import ComputeDelay
from vs_model.errors import ModelError
from vs_model.loop import LoopModel
from vs_model.modelfile import load
from vs_model.testbed import TESTBED

from .design import DesignRequest, design
from .loop_simulation import ControlLaw, shift_in
from .synthesis import Controller, proportional


@dataclass(frozen=True)
class ServoSettings:
    """How the controller is designed at start-up (SI units; K_I in pixels per rad)."""

    kind: str = "deadbeat"  # p, deadbeat, rst or auto (resolve_kind)
    model: str = "paper"
    frame_rate: float = 100.0
    motor_velocity_gain: float = TESTBED.motor_velocity_gain
    interaction_gain: float = TESTBED.interaction_gain
    reference: str = "ramp"
    natural_period: float = 10.0
    integrator: bool = False
    threshold: float = 0.0
    p_gain: float = 0.5  # p: fraction of the loop gain, u = p_gain / K * e
    actuation_delay: float = 0.0  # s from the image's instant to the command taking effect


KINDS = ("auto", "p", "deadbeat", "rst")
# `auto` chooses deadbeat up to this actuation delay, in frame periods, and the RST beyond it
AUTO_DEADBEAT_MAX_DELAY_FRAMES = 1.0


def resolve_kind(s: ServoSettings) -> ServoSettings:
    """`kind` auto made concrete: deadbeat while the actuation delay is at most one frame
    period (Fig. 10: 100 frames/s live, 40 ms), else the RST with an integrator at the
    settings' natural period (Fig. 12). A deadbeat designed for d frames of delay has an
    error gain that grows with d (3.5 per px at 1 frame, 27.5 at 3 frames, 500 frames/s with
    6 ms): it amplifies the tracker's noise into the command limit and overshoots 200 to 570 %
    on the live clock (50 % and 1.3 s to settle even in lockstep with that delay)."""
    if s.kind != "auto":
        return s
    if s.actuation_delay * s.frame_rate <= AUTO_DEADBEAT_MAX_DELAY_FRAMES + 1e-9:
        return replace(s, kind="deadbeat")
    return replace(s, kind="rst", integrator=True)


def design_model(s: ServoSettings) -> LoopModel:
    """The model the controller is designed on: the model file with the settings' gains, and
    the actuator's fixed actuation delay as a `compute_delay`, added to any the model holds
    (the rig's own latency beyond the actuator's schedule)."""
    model = replace(
        load(s.model, s.frame_rate),
        motor_velocity_gain=s.motor_velocity_gain,
        interaction_gain=s.interaction_gain,
    )
    if s.actuation_delay > 0.0:
        own = model.effect("compute_delay")
        extra = own["seconds"] if own is not None else 0.0
        model = model.with_effect(ComputeDelay(seconds=s.actuation_delay + extra))
    return model


def build_controller(s: ServoSettings, model: LoopModel | None = None) -> Controller:
    """The controller the settings ask for, synthesised from the design model (`model`, at
    the settings' frame rate, in place of design_model(s) when given: a redesign)."""
    s = resolve_kind(s)
    model = design_model(s) if model is None else model.with_frame_rate(s.frame_rate)
    if s.kind == "p":
        return proportional(s.p_gain / model.loop_gain, model.period, model.plant())
    return design(
        model,
        DesignRequest(
            s.kind, reference=s.reference, natural_period=s.natural_period, integrator=s.integrator
        ),
    )


@dataclass(frozen=True)
class ServoOutput:
    """The command and what happened: 'ok', 'lost' (safe output), 'recovered' or 'held'
    (the actuator is stopped: safe output)."""

    command: float
    status: str


MAX_MISSED = 5  # missed instants bridged by prediction; beyond, a bumpless restart
HISTORY = 64  # samples of (reference, centroid, command) kept for a bumpless switch


class VisualServo:
    """Per-frame: centroid in, command out."""

    def __init__(
        self,
        controller: Controller,
        threshold: float = 0.0,
        safe_output: float = 0.0,
        limit: float = math.inf,
    ) -> None:
        self.law = ControlLaw(controller, threshold, limit)
        self.safe_output = safe_output
        self.reference = math.nan
        self.lost = False
        self.primed = False
        self.bridged = 0  # missed instants stepped over by prediction
        self._history: deque[tuple[float, float, float]] = deque(maxlen=HISTORY)
        self._set_plant(controller)

    def _set_plant(self, controller: Controller) -> None:
        """The design plant's prediction for missed instants, from the controller's plant."""
        plant = controller.plant
        # the design plant's A y = B u (ascending powers of z^-1), for the missed instants
        self._a = np.asarray(plant.den, float) if plant is not None else np.array([1.0, -1.0])
        self._b = np.asarray(plant.num, float) if plant is not None else np.array([0.0])
        # A(1) = 0: an integrating plant predicts absolute pixels (an offset solves A y = 0)
        self._integrating = abs(float(np.sum(self._a))) <= 1e-9 * float(np.sum(np.abs(self._a)))
        self._y = np.zeros(max(self._a.size - 1, 1))  # past centroids, newest first
        self._u = np.zeros(max(self._b.size, 1))  # past commands, newest first

    def _remember(self, y: float, u: float) -> None:
        shift_in(self._y, y)
        shift_in(self._u, u)
        self._history.append((self.reference, y, u))

    def switch(self, controller: Controller) -> None:
        """Servo with `controller` from the next update on, bumplessly: the new law takes
        over the loop's recorded references, centroids and commands since it was last primed
        (ControlLaw.replay); an unprimed servo primes it on the next update as always."""
        law = ControlLaw(controller, self.law.threshold, self.law.limit)
        if self.primed and self._history:
            r, y, u = np.array(self._history).T
            law.replay(r, y, u)
        self.law = law
        y_past, u_past = self._y, self._u
        self._set_plant(controller)
        self._y[:], self._u[:] = y_past[-1], 0.0
        n, m = min(y_past.size, self._y.size), min(u_past.size, self._u.size)
        self._y[:n], self._u[:m] = y_past[:n], u_past[:m]

    def predicted(self) -> float:
        """The design plant's centroid for the next instant from the remembered ones (an
        integrating plant, A(1) = 0, predicts absolute pixels; another holds the last)."""
        a, b = self._a, self._b
        if not self._integrating:
            return float(self._y[0])
        u = np.concatenate([[0.0], self._u])[: b.size]  # b_0 multiplies the command not yet sent
        return float((-(a[1:] @ self._y[: a.size - 1]) + b @ u) / a[0])

    def set_reference(self, pixels: float) -> None:
        """The image-space reference, pixels."""
        if not math.isfinite(pixels):
            raise ModelError(f"reference must be finite, got {pixels}")
        self.reference = float(pixels)

    def hold(self) -> ServoOutput:
        """The actuator is stopped or inactive: the law is held (it sees no error), the output
        is safe; the next `update` restarts it from that measurement (bumpless)."""
        self.primed = False
        return ServoOutput(self.safe_output, "held")

    def update(self, measurement: float, missed: int = 0) -> ServoOutput:
        """The command for this frame's centroid; `missed` frames came (and went) since the
        last one this servo saw (see the module docstring)."""
        if not np.isfinite(measurement) or not math.isfinite(self.reference):
            self.lost = True
            self.primed = False
            return ServoOutput(self.safe_output, "lost")
        status = "recovered" if self.lost else "ok"
        self.lost = False
        if self.primed and 0 < missed <= MAX_MISSED:
            held = float(self._u[0])
            for _ in range(missed):
                y = self.predicted()
                self.law.skip(self.reference, y, held)
                self._remember(y, held)
            self.bridged += missed
        elif missed > MAX_MISSED:
            self.primed = False
        if not self.primed:
            self.law.prime(self.reference, measurement)
            self._y[:] = measurement
            self._u[:] = 0.0
            self._history.clear()
            self.primed = True
        u = self.law.update(self.reference, measurement)
        if not math.isfinite(u):  # overflowed: no command, and a law restarted from rest
            self.lost = True
            self.primed = False
            return ServoOutput(self.safe_output, "lost")
        self._remember(measurement, u)
        return ServoOutput(u, status)


def reference_schedule(steps: list[float], origin: float, t: float) -> float:
    """Reference at time t (s) from [t0, offset0, t1, offset1, ...] pixels relative to origin."""
    value = origin
    for k in range(0, len(steps) - 1, 2):
        if t >= steps[k]:
            value = origin + steps[k + 1]
    return value
