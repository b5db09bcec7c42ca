"""The simulated test beds, the controllers each figure uses, and the measurements on their runs.

- rotational: USR30-like ultrasonic motor with a dead zone (0.05, the "minimum speed" of the
  paper's Section III) and the 500-pulse encoder (x4: 2000 counts per revolution);
- linear: M-661-like stage without encoder and with a direction-dependent gain (1.3 times the
  design gain moving forward, the design gain backward), no dead zone.
Both: K_M = 1 (rad or mm)/s per unit, K_I = 100 px per unit, 256 x 256 images, marker blur and read
noise, exposure over the whole frame (vs_experiments.offline: rendered images, the centroid tracker,
the control laws, the actuator's safety logic).
"""

from __future__ import annotations

import functools
import math
import shutil
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from vs_actuator.safety import Limits
from vs_analysis.compare import measure
from vs_control.design import settling_samples
from vs_control.identification import SteppedSine
from vs_control.loop_simulation import ControlLaw, LoopRun, step_metrics
from vs_control.servo import ServoSettings, build_controller
from vs_model.effects import ComputeDelay
from vs_model.loop import LoopModel
from vs_model.modelfile import builtin
from vs_sim.rig import SimRig
from vs_tracker.centroid import CentroidTracker

from ..offline import ServoRun, sim_model, simulate_ident, simulate_servo, write_bag

STEPS = [0.2, 10.0, 0.7, 0.0]  # reference: +10 px at 0.2 s, back at 0.7 s (after the first frame)
DURATION = 1.2
DEAD_ZONE = 0.05
FORWARD_GAIN = 1.3
# the limit-cycle rows: a minimum speed of 0.5 rad/s (50 px/s), which the tracker's noise does
# not mask (at 0.05 the noise alone, times the deadbeat's error gain of 3.5, crosses it)
LIMIT_CYCLE_DEAD_ZONE = 0.5
HOLD = (4.0, 2.0)  # s: a +10 px step held for 4 s; the arm watched over the last 2 s
STATED_DELAY = 1e-3  # s: the paper's "about 1 ms" of internal delay
SETTLE_PERIODS = 2.0  # the identification's periods at each frequency before it measures

# The hardware figures the rigs take from the paper (Section IV-A)
PAPER_MAX_FRAME_RATE = 955.0  # frames/s, DALSA CAD6
PAPER_SENSOR = (256, 256)  # pixels
PAPER_ENCODER_PULSES = 500  # per revolution (Faulhaber), read in quadrature: x4 counts
PAPER_STAGE_TRAVEL = 20.0  # mm, M-661

# The controllers of the figures (K_M = 1, K_I = 100: ServoSettings' defaults)
EQ3 = ServoSettings("deadbeat", "paper", 100.0, reference="ramp")  # eq. (3) derived
FIG10 = replace(EQ3, threshold=0.5)
FIG11 = ServoSettings("deadbeat", "paper-no-camera", 100.0, reference="ramp")  # eq. (4)
FIG12 = ServoSettings("rst", "paper", 500.0, natural_period=10.0, integrator=True)
FIG12_NO_CAMERA = replace(FIG12, model="paper-no-camera")
DEADBEAT_500 = replace(EQ3, frame_rate=500.0)
FIG13 = ServoSettings("deadbeat", "paper", 500.0, reference="step")
FIG14 = ServoSettings("rst", "paper", 500.0, natural_period=10.0)
FIG13_NO_CAMERA = replace(FIG13, model="paper-no-camera")
LIMITS_FIG11 = Limits(command_limit=40.0, position_min=-0.6, position_max=0.6, frame_period=0.01)
LIMITS_500 = Limits(command_limit=40.0, frame_period=0.002)


def rotational(fs: float, extra: tuple[str, ...] = ()) -> LoopModel:
    """The USR30-like rig: dead zone, 2000-count encoder."""
    return sim_model(fs, [f"dead_zone:width={DEAD_ZONE}", *extra])


def linear(fs: float) -> LoopModel:
    """The M-661-like stage: forward 1.3 times the design gain, backward the design gain."""
    return sim_model(
        fs, [f"motor_gain:factor={FORWARD_GAIN}", f"asymmetric_gain:ratio={1 / FORWARD_GAIN}"]
    ).without_effect("encoder_quantization")


def servo(rig: LoopModel, s: ServoSettings, limits: Limits | None = None) -> ServoRun:
    """The two reference steps (STEPS) over DURATION s on this rig."""
    return simulate_servo(rig, s, STEPS, DURATION, limits)


def metrics(run: ServoRun) -> list[dict[str, float | None]]:
    """Settling time (2 % band), overshoot (%) and final error (px) of each reference step."""
    origin = run.reference[0]
    ref, out = run.reference - origin, run.centroid - origin
    rows = []
    for m in step_metrics(LoopRun(1.0 / run.fs, ref, out, run.command)):
        k1 = next((k for k in range(m.start + 1, ref.size) if ref[k] != ref[m.start]), ref.size)
        tail = slice(max(k1 - int(0.1 * run.fs), m.start), k1)
        dev = np.abs(out[tail] - ref[tail])
        err = float(np.mean(dev[np.isfinite(dev)])) if np.isfinite(dev).any() else math.nan
        rows.append(
            {
                "t": m.start / run.fs,
                "settling_s": m.settling_time,
                "overshoot_percent": m.overshoot_percent
                if math.isfinite(m.overshoot_percent)
                else None,
                "final_error_px": err,
            }
        )
    return rows


def settled(rows: list[dict], limit: float) -> bool:
    """Every step settles within `limit` s."""
    return all(r["settling_s"] is not None and r["settling_s"] < limit for r in rows)


def fmt_steps(rows: list[dict]) -> str:
    """The steps' settling and overshoot, in words."""
    parts = []
    for r in rows:
        s = "does not settle" if r["settling_s"] is None else f"settles in {r['settling_s']:.3f} s"
        o = "" if r["overshoot_percent"] is None else f", overshoot {r['overshoot_percent']:.0f} %"
        parts.append(f"step at {r['t']:.2f} s {s}{o}")
    return "; ".join(parts)


def settling(s: ServoSettings) -> int:
    """Samples the design of `s` takes to settle on its real plant (vs_control.design's
    settling_samples); every claim's design here is stable, so an unstable one is a defect."""
    n = settling_samples(build_controller(s), true_plant(s))
    if n is None:
        raise ValueError(f"the design of {s} is unstable on its plant")
    return n


def true_plant(s: ServoSettings) -> LoopModel:
    """The paper model with the gains the controller was designed for (the real plant)."""
    return replace(
        builtin("paper", s.frame_rate),
        motor_velocity_gain=s.motor_velocity_gain,
        interaction_gain=s.interaction_gain,
    )


def radius(s: ServoSettings, delay: float = 0.0) -> float:
    """Largest closed-loop pole radius of the controller the settings design, on the real
    plant, with `delay` s more in the loop (a compute delay: between the sample and the
    command taking effect)."""
    plant = true_plant(s)
    if delay:
        plant = plant.with_effect(ComputeDelay(seconds=delay))
    return float(np.max(np.abs(build_controller(s).poles(plant.plant()))))


def reversals(x: np.ndarray) -> tuple[float, float]:
    """The direction reversals per second and the travel (px) of the arm's positions `x` (px)
    over the last HOLD[1] s of a HOLD[0] s run."""
    dx = np.diff(x[int(x.size * (1.0 - HOLD[1] / HOLD[0])) :])
    moves = np.sign(dx[np.abs(dx) > 1e-9])
    return int(np.count_nonzero(moves[1:] != moves[:-1])) / HOLD[1], float(np.sum(np.abs(dx)))


def hunting(
    fs: float, s: ServoSettings, seed: int = 0, dead_zone: float = LIMIT_CYCLE_DEAD_ZONE
) -> tuple[float, float]:
    """The arm's direction reversals per second and its travel (px) over the last HOLD[1] s
    of a +10 px step held HOLD[0] s, on the rotational rig with this dead zone: a limit cycle
    moves the arm back and forth; a loop at rest does not move it."""
    rig = sim_model(fs, [f"dead_zone:width={dead_zone}"] if dead_zone else [])
    run = simulate_servo(rig, s, [0.2, 10.0], HOLD[0], seed=seed)
    return reversals(run.position * rig.interaction_gain)


def dead_zone_loop(
    s: ServoSettings, dead_zone: float, noise: float = 0.0, seed: int = 0
) -> tuple[float, float, float]:
    """`hunting` on the model instead of the rig: eq. (1) and (2) with the settings' K_M and
    K_I, a pure dead zone on the command, white centroid noise of `noise` px sd (none: a
    noise-free loop). Returns the reversals per second, the travel (px) and the last command."""
    fs, k_i = s.frame_rate, s.interaction_gain
    law = ControlLaw(build_controller(s), s.threshold)
    rng = np.random.default_rng(seed)
    n = int(round(HOLD[0] * fs))
    x, u = np.zeros(n + 1), 0.0  # arm, rad
    for k in range(n):
        y = k_i * (x[k] + x[k - 1]) / 2.0 + noise * rng.standard_normal()  # x[-1] = 0: at rest
        u = law.update(10.0 if k >= int(round(0.2 * fs)) else 0.0, y)
        x[k + 1] = x[k] + s.motor_velocity_gain / fs * math.copysign(
            max(abs(u) - dead_zone, 0.0), u
        )
    return (*reversals(x[:n] * k_i), u)


@functools.cache
def tracker_noise(fs: float = 100.0, frames: int = 500) -> float:
    """The centroid's standard deviation (px) for a still marker on the rig (the tracker's
    noise: the sensor's read noise through the centroid)."""
    rig = SimRig(sim_model(fs))
    tracker = CentroidTracker()
    return float(np.std([tracker.update(rig.advance().image).x for _ in range(frames)]))


def tracked_camera(
    fs: float, n: int, amplitude: float = 0.1, bandwidth: float = 0.5, periods: float = 4.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The encoder-loop identification (Fig. 5) on the rotational rig at `n` frequencies from
    0.01 to 0.2 fs, with this amplitude (rad), P gain (`bandwidth`: the encoder loop's pole at
    1 - b) and measured periods: the frequencies, the tracked camera response over its
    lowest-frequency gain, and eq. (1) there."""
    freqs = tuple(float(f) for f in np.round(np.linspace(0.01, 0.2, n) * fs, 6))
    plan = SteppedSine(fs, freqs, (amplitude,), SETTLE_PERIODS, periods)
    run = simulate_ident(rotational(fs), plan, bandwidth=bandwidth, seed=int(fs))
    tmp = Path(tempfile.mkdtemp(prefix="vs-reproduce-"))
    try:
        write_bag(run, tmp / "bag")
        m = measure(tmp / "bag")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    f = np.array([pt.f_hz for pt in m.camera])
    h = np.array([pt.h for pt in m.camera]) / abs(m.camera[0].h)
    return f, h, builtin("paper", fs).camera().frequency_response(f)


def deviation(h: np.ndarray, eq1: np.ndarray) -> tuple[float, float]:
    """The largest gain (dB) and phase (deg) deviation of `h` from eq. (1)."""
    return (
        float(np.max(np.abs(20 * np.log10(np.abs(h) / np.abs(eq1))))),
        float(np.max(np.abs(np.degrees(np.angle(h / eq1))))),
    )


def camera_bode_error(
    fs: float, bandwidth: float, amplitude: float, n: int, periods: float = 4.0
) -> tuple:
    """The largest gain (dB) and phase (deg) deviation of the tracked camera Bode from eq. (1)
    with this P gain, amplitude and measured periods (tracked_camera)."""
    _, h, eq1 = tracked_camera(fs, n, amplitude, bandwidth, periods)
    return deviation(h, eq1)
