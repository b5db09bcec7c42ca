"""The paper's closed-loop identification (Fig. 5) as pure code: a stepped-sine reference plan
and the proportional encoder loop that makes the arm follow it."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from vs_model.errors import ModelError


@dataclass(frozen=True)
class Segment:
    """One excitation: frequency (Hz), amplitude (rad), sample range, and where measuring starts."""

    frequency: float
    amplitude: float
    start: int
    measure_start: int
    stop: int


@dataclass(frozen=True)
class SteppedSine:
    """Sinusoids one after another, each with settling periods then measuring periods.

    Each segment holds a whole number of samples per period where the rate allows, and
    starts from the phase zero so the arm is not kicked.
    """

    fs: float
    frequencies: tuple[float, ...]
    amplitudes: tuple[float, ...] = (0.05,)
    settle_periods: float = 2.0
    measure_periods: float = 5.0
    min_measure_s: float = 0.25

    def __post_init__(self) -> None:
        if not self.frequencies:
            raise ModelError("the identification needs at least one frequency")
        for f in self.frequencies:
            if not 0.0 < f < self.fs / 2.0:
                raise ModelError(f"frequency {f} Hz must be in (0, fs/2 = {self.fs / 2:g} Hz)")
        for a in self.amplitudes:
            if not (math.isfinite(a) and a > 0.0):
                raise ModelError(f"amplitude must be positive, got {a}")
        if self.settle_periods < 0 or self.measure_periods < 1:
            raise ModelError("need settle_periods >= 0 and measure_periods >= 1")

    @staticmethod
    def default(fs: float, **kw: Any) -> SteppedSine:
        """The paper's range: 0.01 to 0.2 of the frame rate (1 to 20 Hz at 100 frames/s); `kw`:
        the other fields."""
        freqs = tuple(float(x) for x in np.round(np.linspace(0.01, 0.2, 20) * fs, 6))
        return SteppedSine(fs, freqs, **kw)

    def segments(self) -> list[Segment]:
        """The plan, in order."""
        out, k = [], 0
        for a in self.amplitudes:
            for f in self.frequencies:
                period = self.fs / f
                n_meas = max(self.measure_periods, math.ceil(self.min_measure_s * f))
                settle = round(self.settle_periods * period)
                measure = round(n_meas * period)
                out.append(Segment(f, a, k, k + settle, k + settle + measure))
                k += settle + measure
        return out

    def reference(self) -> np.ndarray:
        """The reference, one sample per frame."""
        segs = self.segments()
        r = np.zeros(segs[-1].stop)
        for s in segs:
            k = np.arange(s.stop - s.start)
            r[s.start : s.stop] = s.amplitude * np.sin(2.0 * np.pi * s.frequency * k / self.fs)
        return r


def encoder_loop_gain(model_loop_gain_per_rad: float, bandwidth_fraction: float = 0.5) -> float:
    """Proportional gain Kp putting the encoder loop's pole at 1 - bandwidth_fraction.

    With the integrator motor, x/r = Kp T K_M z^-1 / (1 - (1 - Kp T K_M) z^-1).
    `model_loop_gain_per_rad` is T K_M (rad per unit command per frame).
    """
    if not 0.0 < bandwidth_fraction < 2.0:
        raise ModelError("bandwidth_fraction must be in (0, 2) for a stable encoder loop")
    return bandwidth_fraction / model_loop_gain_per_rad


def format_result(graph: str, r: dict[str, Any]) -> str:
    """An encoder-loop experiment's result (its JSON on <graph>/result: `ident` or
    `calibrate`) as the node logs it and the terminal shows it."""
    if not r.get("ok"):
        return f"{graph} failed: {r.get('error', 'no reason given')}"
    if graph == "calibrate":
        return (
            f"K_M = {r['motor_velocity_gain']:.6g} rad/s per unit (rms {r['encoder_rms_rad']:.2g}"
            f" rad), K_I = {r['interaction_gain']:.6g} px/rad (rms {r['image_rms_px']:.2g} px),"
            f" loop gain K = T K_M K_I = {r['loop_gain']:.4g}"
            + (
                f"; commands take effect {r['actuation_delay_s'] * 1e3:.3g} ms after their"
                " sample"
                if "actuation_delay_s" in r
                else ""
            )
            + (f"; wrote {r['model_file']}" if r.get("model_file") else "")
        )
    nl = r.get("nonlinearity")
    lines = [
        ("multisine: " if r.get("signal") == "multisine" else "")
        + f"camera Bode (encoder -> centroid), K_I = {r['interaction_gain']:.4g} px/rad from "
        f"{r['f_hz'][0]:g} Hz"
        + (f", nonlinearity {nl['verdict']}:" if nl else ":"),
        "   f_hz  amp_rad   gain_db  phase_deg",
    ]
    for f, a, g, p in zip(r["f_hz"], r["amplitude_rad"], r["gain_db"], r["phase_deg"]):
        lines.append(f"{f:7.2f} {a:8.3g} {g:9.3f} {p:10.2f}")
    return "\n".join(lines)
