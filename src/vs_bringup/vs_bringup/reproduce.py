"""`vs reproduce --out DIR`: the paper's experiments in the simulator, and its claims checked.

The rigs carry the physical effects of the paper's test beds:
- rotational: USR30-like ultrasonic motor with a dead zone (0.05, the "minimum speed" of the
  paper's Section III) and the 500-pulse encoder (x4: 2000 counts per revolution);
- linear: M-661-like stage without encoder and with a direction-dependent gain (1.3 times the
  design gain moving forward, the design gain backward), no dead zone.
Both: K_M = 1 (rad or mm)/s per unit, K_I = 100 px per unit, 256 x 256 images, marker blur and read
noise, exposure over the whole frame. Every run is the offline equivalent of the lockstep graph
(vs_bringup.offline): rendered images, the centroid tracker, the control laws, the actuator's
safety logic.

Writes DIR/fig6.png, fig10_11.png, fig12.png, deadbeat500.png, fig13_14.png, claims.json and
claims.md.
"""

from __future__ import annotations

import json
import math
import shutil
import tempfile
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

from vs_actuator.safety import Limits
from vs_analysis.compare import measure
from vs_analysis.report import finish_bode, pyplot
from vs_control.design import settling_samples
from vs_control.identification import SteppedSine
from vs_control.loop_simulation import ControlLaw, LoopRun, simulate, step_metrics
from vs_control.paper import printed_eq3, printed_eq4
from vs_control.servo import ServoSettings, build_controller
from vs_model.effects import ComputeDelay, TransportDelay
from vs_model.loop import LoopModel
from vs_model.modelfile import builtin
from vs_sim.render import SensorConfig

from .offline import ServoRun, sim_model, simulate_ident, simulate_servo, write_bag

STEPS = [0.2, 10.0, 0.7, 0.0]  # reference: +10 px at 0.2 s, back at 0.7 s (after the first frame)
DURATION = 1.2
DEAD_ZONE = 0.05
FORWARD_GAIN = 1.3
# the limit-cycle rows: a minimum speed of 0.5 rad/s (50 px/s), which the tracker's noise does
# not mask (at 0.05 the noise alone, times the deadbeat's error gain of 3.5, crosses it)
LIMIT_CYCLE_DEAD_ZONE = 0.5
HOLD = (4.0, 2.0)  # s: a +10 px step held for 4 s; the arm watched over the last 2 s

# The hardware figures the rigs take from the paper (Section IV-A)
PAPER_MAX_FRAME_RATE = 955.0  # frames/s, DALSA CAD6
PAPER_SENSOR = (256, 256)  # pixels
PAPER_ENCODER_PULSES = 500  # per revolution (Faulhaber), read in quadrature: x4 counts
PAPER_STAGE_TRAVEL = 20.0  # mm, M-661

# What each row's computation needs that the paper does not give, and the value chosen
_DESIGN = {"K_M": "1 rad/s per unit", "K_I": "100 px/rad"}
_ROT = {
    **_DESIGN,
    "dead zone": f"{DEAD_ZONE} units",
    "encoder": f"{4 * PAPER_ENCODER_PULSES} counts ({PAPER_ENCODER_PULSES} pulses x4)",
    "marker and noise": "the sim's defaults (blur, read noise)",
}
_STEPS = {"steps": "+10 px at 0.2 s, back at 0.7 s"}
_LIN = {
    "K_M": "1 mm/s per unit",
    "K_I": "100 px/mm",
    "direction-dependent gain": f"forward {FORWARD_GAIN} x design, backward the design gain",
    **_STEPS,
}
_IDENT = {"frequencies": "0.01 to 0.2 fs", "periods": "2 settling, 5 measured"}
_HUNT = {
    **_ROT,
    "dead zone": f"{LIMIT_CYCLE_DEAD_ZONE} units (the rig's 0.05 is masked by tracker noise)",
    "step": f"+10 px held {HOLD[0]:g} s, the last {HOLD[1]:g} s watched",
}
PARAMETERS: dict[str, dict[str, str]] = {
    "eq1": {},
    "eq2": {"K_M": "1 (the form holds for any K)"},
    "att20": {},
    "eq3": _DESIGN,
    "eq4": _DESIGN,
    "deadbeat_samples": _DESIGN,
    "half_frame_delay": {},
    "delay_correction": {"delay": "1 ms (the paper's 'about 1 ms')"},
    "deadbeat_fastest": {**_DESIGN, "step": "10 px"},
    "fig6": {**_ROT, **_IDENT, "amplitude": "0.1 rad", "P gain": "encoder-loop pole at 0.5"},
    "ident_independent": {
        **_ROT,
        **_IDENT,
        "amplitudes": "0.03, 0.1, 0.3 rad",
        "P gains": "encoder-loop poles at 0.2, 0.5, 0.75",
    },
    "fig10": {**_ROT, **_STEPS, "threshold": "0.5 px"},
    "fig10_threshold": {**_ROT, **_STEPS, "threshold": "0.5 px"},
    "limit_cycle": {**_HUNT, "threshold": "0.5 px"},
    "fig11": {**_ROT, **_STEPS, "command limit": "40 units", "position limits": "+-0.6 rad"},
    "fig12": {**_ROT, **_STEPS},
    "rst_limit_cycle": {**_HUNT, "targets": "N = 1, 3, 10 samples"},
    "rst_no_camera": {**_ROT, **_STEPS, "command limit": "40 units"},
    "rst_no_camera_literal": _DESIGN,
    "omega_n_T": _DESIGN,
    "deadbeat500": {**_ROT, **_STEPS, "saturation": "20, 5, 2, 1 units"},
    "stated_delay": {**_DESIGN, "delay": "1 ms as a compute delay"},
    "fig13_settling": _LIN,
    "fig13_overshoot": _LIN,
    "fig14": _LIN,
    "linear_steady_state": _LIN,
    "linear_no_camera": _LIN,
    "linear_no_camera_integrator": _DESIGN,
    "hardware": {**_ROT, **_STEPS, "threshold": "0.5 px"},
}


def rotational(fs: float, extra: tuple[str, ...] = ()) -> LoopModel:
    """The USR30-like rig: dead zone, 2000-count encoder."""
    return sim_model(fs, [f"dead_zone:width={DEAD_ZONE}", *extra])


def linear(fs: float) -> LoopModel:
    """The M-661-like stage: forward 1.3 times the design gain, backward the design gain."""
    return sim_model(
        fs, [f"motor_gain:factor={FORWARD_GAIN}", f"asymmetric_gain:ratio={1 / FORWARD_GAIN}"]
    ).without_effect("encoder_quantization")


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


def _settled(rows: list[dict], limit: float) -> bool:
    return all(r["settling_s"] is not None and r["settling_s"] < limit for r in rows)


def _fmt_steps(rows: list[dict]) -> str:
    parts = []
    for r in rows:
        s = "does not settle" if r["settling_s"] is None else f"settles in {r['settling_s']:.3f} s"
        o = "" if r["overshoot_percent"] is None else f", overshoot {r['overshoot_percent']:.0f} %"
        parts.append(f"step at {r['t']:.2f} s {s}{o}")
    return "; ".join(parts)


def _plot_runs(path: Path, runs: list[tuple[str, ServoRun]]) -> None:
    """Each run: the whole run with the applied drive, and each step zoomed (0.1 s)."""
    plt = pyplot()
    fig, axes = plt.subplots(
        len(runs),
        3,
        figsize=(12, 2.5 * len(runs)),
        squeeze=False,
        gridspec_kw={"width_ratios": [2.2, 1, 1]},
    )
    for row, (label, run) in zip(axes, runs):
        o = run.reference[0]
        ref, cen = run.reference - o, run.centroid - o
        span = np.nanmax(np.abs(ref)) + 8
        finite = cen[np.isfinite(cen)]
        lim = min(max(span, float(np.max(np.abs(finite))) * 1.1 if finite.size else span), 6 * span)
        ax = row[0]
        ax.plot(run.stamp, ref, "k--", lw=1, label="reference")
        ax.plot(run.stamp, cen, "C0", drawstyle="steps-post", label="centroid")
        ax.set_ylim(-lim, lim)
        ax.set_title(label, fontsize=9)
        ax.set_ylabel("pixels")
        drive = ax.twinx()
        drive.plot(run.stamp, run.applied, "C3", lw=0.7, alpha=0.6, drawstyle="steps-post")
        drive.set_ylabel("applied drive", color="C3", fontsize=8)
        drive.tick_params(axis="y", labelcolor="C3", labelsize=7)
        for ax_z, t0 in zip(row[1:], STEPS[0::2]):
            sel = (run.stamp >= t0 - 0.01) & (run.stamp <= t0 + 0.1)
            ax_z.plot(run.stamp[sel], ref[sel], "k--", lw=1)
            ax_z.plot(run.stamp[sel], cen[sel], "C0.-", ms=3, drawstyle="steps-post")
            ax_z.set_ylim(-lim, lim)
            ax_z.set_title(f"step at {t0:g} s, zoomed", fontsize=8)
        for ax_ in row:
            ax_.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, loc="lower right")
    for ax_ in axes[-1]:
        ax_.set_xlabel("time, s")
    fig.tight_layout()
    fig.savefig(path, dpi=85)
    plt.close(fig)


def tracked_camera(
    fs: float, n: int, amplitude: float = 0.1, bandwidth: float = 0.5, periods: float = 4.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The encoder-loop identification (Fig. 5) on the rotational rig at `n` frequencies from
    0.01 to 0.2 fs, with this amplitude (rad), P gain (`bandwidth`: the encoder loop's pole at
    1 - b) and measured periods: the frequencies, the tracked camera response over its
    lowest-frequency gain, and eq. (1) there."""
    freqs = tuple(float(f) for f in np.round(np.linspace(0.01, 0.2, n) * fs, 6))
    plan = SteppedSine(fs, freqs, (amplitude,), 2.0, periods)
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


def _deviation(h: np.ndarray, eq1: np.ndarray) -> tuple[float, float]:
    """The largest gain (dB) and phase (deg) deviation of `h` from eq. (1)."""
    return (
        float(np.max(np.abs(20 * np.log10(np.abs(h) / np.abs(eq1))))),
        float(np.max(np.abs(np.degrees(np.angle(h / eq1))))),
    )


def fig6(out: Path, quick: bool) -> dict[str, object]:
    """Camera Bode at 100 and 200 frames/s from tracked images (Fig. 5 loop) against eq. (1)."""
    plt = pyplot()
    fig, (ag, ap) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    res: dict[str, object] = {}
    for fs, color in ((100.0, "C0"), (200.0, "C1")):
        f, h, eq1 = tracked_camera(fs, 5 if quick else 20, periods=4.0 if quick else 5.0)
        gain, phase = _deviation(h, eq1)
        res[f"{fs:g}"] = {
            "f_hz": f.tolist(),
            "max_gain_error_db": gain,
            "max_phase_error_deg": phase,
        }
        fd = np.linspace(0.2, fs / 2 * 0.999, 300)
        g, p = builtin("paper", fs).camera().bode(fd)
        ag.plot(fd, g, "-", color=color, label=f"eq. (1), {fs:g} frames/s")
        ap.plot(fd, p, "-", color=color)
        ag.plot(f, 20 * np.log10(np.abs(h)), "x", color=color, label=f"measured, {fs:g}")
        ap.plot(f, np.degrees(np.angle(h)), "x", color=color)
    ag.set_ylim(-6.0, 0.5)  # the measured range; eq. (1) falls to -inf at Nyquist
    title = "Fig. 6: camera Bode (encoder -> centroid), simulated rotational rig"
    finish_bode(fig, ag, ap, title, out / "fig6.png")
    return res


def camera_bode_error(fs: float, bandwidth: float, amplitude: float, n: int) -> tuple:
    """The largest gain (dB) and phase (deg) deviation of the tracked camera Bode from eq. (1)
    with this P gain and amplitude (tracked_camera)."""
    _, h, eq1 = tracked_camera(fs, n, amplitude, bandwidth)
    return _deviation(h, eq1)


def _servo(rig: LoopModel, s: ServoSettings, limits: Limits | None = None) -> ServoRun:
    return simulate_servo(rig, s, STEPS, DURATION, limits)


def _claim(cid: str, statement: str, paper: str, project: str, agrees: bool, why: str) -> dict:
    return {
        "id": cid,
        "statement": statement,
        "paper": paper,
        "project": project,
        "agrees": bool(agrees),
        "why": why,
        "parameters": PARAMETERS[cid],
    }


def hunting(fs: float, s: ServoSettings, seed: int = 0) -> tuple[float, float]:
    """The arm's direction reversals per second and its travel (px) over the last HOLD[1] s
    of a +10 px step held HOLD[0] s, on the rotational rig with the LIMIT_CYCLE_DEAD_ZONE: a
    limit cycle moves the arm back and forth; a loop at rest does not move it."""
    rig = sim_model(fs, [f"dead_zone:width={LIMIT_CYCLE_DEAD_ZONE}"])
    run = simulate_servo(rig, s, [0.2, 10.0], HOLD[0], seed=seed)
    x = run.position[int((HOLD[0] - HOLD[1]) * fs) :] * rig.interaction_gain
    dx = np.diff(x)
    moves = np.sign(dx[np.abs(dx) > 1e-9])
    reversals = int(np.count_nonzero(moves[1:] != moves[:-1]))
    return reversals / HOLD[1], float(np.sum(np.abs(dx)))


def _true_plant(s: ServoSettings) -> LoopModel:
    """The paper model with the gains the controller was designed for (the real plant)."""
    return replace(
        builtin("paper", s.frame_rate),
        motor_velocity_gain=s.motor_velocity_gain,
        interaction_gain=s.interaction_gain,
    )


def _radius(s: ServoSettings, delay: float = 0.0) -> float:
    """Largest closed-loop pole radius of the controller the settings design, on the real
    plant, with `delay` s more in the loop (a compute delay: between the sample and the
    command taking effect)."""
    plant = _true_plant(s)
    if delay:
        plant = plant.with_effect(ComputeDelay(seconds=delay))
    return float(np.max(np.abs(build_controller(s).poles(plant.plant()))))


STATED_DELAY = 1e-3  # s: the paper's "about 1 ms" of internal delay


def reproduce(
    out: Path, quick: bool = False, say: Callable[[str], None] = print
) -> list[dict[str, object]]:
    """Run everything, write the figures and the claims table; returns the claims."""
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    claims = []

    def step(text: str) -> None:
        say(f"[{time.monotonic() - t0:5.1f} s] {text}")

    step("equations (1) and (2) from the exposure integral and the ZOH")
    cam = builtin("paper", 100.0).camera()
    claims.append(
        _claim(
            "eq1",
            "The camera is the averaging filter S(z) = (1 + z^-1)/2 (exposure over the frame).",
            "(1 + z^-1)/2",
            f"camera() from the exposure integral: num {np.round(cam.num, 12).tolist()}, "
            f"den {np.round(cam.den, 12).tolist()}",
            np.allclose(cam.num, [0.5, 0.5]) and np.allclose(cam.den, [1.0]),
            "derived exactly (vs_model.discretize) for motion that is linear within a frame: "
            "piecewise-constant velocity commands. A true sinusoid gives sinc(f T) instead "
            "(-0.58 dB at 20 Hz, 100 frames/s, not -1.84 dB): eq. (1) is exact for the ZOH "
            "loop, an approximation for smooth motion",
        )
    )
    mot = builtin("paper", 100.0).motor()
    claims.append(
        _claim(
            "eq2",
            "The ultrasonic motor is G(z) = K T z^-1 / (1 - z^-1).",
            "K T z^-1 / (1 - z^-1)",
            f"ZOH of K/s: num {np.round(mot.num, 12).tolist()}, den {mot.den.tolist()}",
            np.allclose(mot.num, [0.0, 0.01]) and np.allclose(mot.den, [1.0, -1.0]),
            "ZOH discretisation of a velocity-controlled actuator (T = 0.01 s, K_M = 1)",
        )
    )
    g20 = float(builtin("paper", 100.0).camera().bode([20.0])[0][0])
    f25 = 100.0 / math.pi * math.acos(10 ** (-25 / 20))
    claims.append(
        _claim(
            "att20",
            "At 100 frames/s a 20 Hz component is attenuated by at least 25 dB.",
            ">= 25 dB",
            f"{-g20:.2f} dB",
            -g20 >= 25.0,
            f"|S| = |cos(pi f T)| = cos(0.2 pi) = 0.809, i.e. {g20:.2f} dB; 25 dB needs "
            f"f = {f25:.1f} Hz (0.48 fs), next to Nyquist",
        )
    )
    s3 = ServoSettings("deadbeat", "paper", 100.0, reference="ramp")
    plant, k = _true_plant(s3).plant(), _true_plant(s3).loop_gain
    derived = build_controller(s3)
    eq3 = printed_eq3(k, 0.01)
    p3 = np.abs(eq3.poles(plant))
    claims.append(
        _claim(
            "eq3",
            "Eq. (3) is the deadbeat controller with the camera model and an integrator.",
            "U[k] = -1/4 U[k-1] + 3/4 U[k-2] + (5 E[k] - 3 E[k-1]) / (2K)",
            f"derived: {derived.difference_equation(k)}; the printed law has S(1) = "
            f"{float(np.sum(eq3.s)):.2f} (no integrator) and closed-loop poles of radius "
            f"{', '.join(f'{r:.3g}' for r in sorted(p3)[::-1])}",
            False,
            "sign of the U[k-1] term: with +1/4 S contains (1 - z^-1) and the loop is deadbeat "
            "(all poles at 0); with -1/4 a pole sits at -1 (the arm oscillates at fs/2; the "
            "camera's zero at -1 hides it from the image)",
        )
    )
    eq4 = printed_eq4(k, 0.01)
    derived4 = build_controller(ServoSettings("deadbeat", "paper-no-camera", 100.0))
    r4 = float(np.max(np.abs(eq4.poles(plant))))
    claims.append(
        _claim(
            "eq4",
            "Eq. (4) is the deadbeat controller designed without the camera model.",
            "U[k] = U[k-1] + (2 E[k] - E[k-1]) / K",
            f"derived: {derived4.difference_equation(k)}; on the real (camera) plant its "
            f"largest pole radius is {r4:.4f}",
            np.allclose(derived4.s, eq4.s) and np.allclose(derived4.r, eq4.r),
            "reproduced exactly; the pole radius above 1 is why Fig. 11 diverges",
        )
    )
    s_step = ServoSettings("deadbeat", "paper", 100.0, reference="step")
    n_step = settling_samples(build_controller(s_step), _true_plant(s_step))
    n_ramp = settling_samples(derived, _true_plant(s3))
    claims.append(
        _claim(
            "deadbeat_samples",
            "A deadbeat controller settles in a finite number of samples.",
            "finite settling",
            f"step target: {n_step} samples ({n_step * 10} ms at 100 frames/s); ramp target "
            f"(integrator, eq. 3 derived): {n_ramp} samples",
            n_step is not None and n_ramp is not None,
            "closed-loop poles all at z = 0 (vs_control.design.settling_samples)",
        )
    )

    cam100 = builtin("paper", 100.0)
    half = LoopModel(100.0, effects=(TransportDelay(seconds=0.005),), name="half-frame delay")
    (g_s,), (p_s,) = cam100.camera().bode([20.0])
    (g_d,), (p_d,) = half.camera().bode([20.0])
    ideal = math.degrees(-2 * math.pi * 20.0 * 0.005)  # e^{-j w T/2}: 0 dB at any f
    claims.append(
        _claim(
            "half_frame_delay",
            "A delay of T/2 has the same phase as S(z) but no gain loss: the camera is not a "
            "delay.",
            "same phase, no attenuation",
            f"at 20 Hz, 100 frames/s: S(z) {g_s:.2f} dB, {p_s:.1f} deg; an ideal half-frame "
            f"delay e^(-j w T/2) 0.00 dB, {ideal:.1f} deg; but a 5 ms transport delay on this "
            f"rig's motion (velocity held over each frame) {g_d:.2f} dB, {p_d:.1f} deg",
            abs(p_s - ideal) < 0.05 and g_s < -1.0,
            "true of the ideal delay (S(e^{jwT}) = cos(wT/2) e^{-jwT/2}: its phase times a real "
            "gain below 1). On the loop's own signals it is not a contrast: with the velocity "
            "held over each frame the position is piecewise linear, so a sample half a frame "
            "late is the mean of two samples, exactly S(z). Exposure and delay are then "
            "indistinguishable (only d/T + a/2 is seen); smooth motion or a motor lag "
            "separates them",
        )
    )

    def phase_of_delay(fs: float, f: float) -> float:
        """deg the stated delay adds to the camera's phase at f."""
        cam = cam100.with_frame_rate(fs)
        delayed = cam.with_effect(TransportDelay(seconds=STATED_DELAY))
        return float(delayed.camera().bode([f])[1][0] - cam.camera().bode([f])[1][0])

    lag = {fs: phase_of_delay(fs, f) for fs, f in ((100.0, 20.0), (200.0, 40.0))}
    claims.append(
        _claim(
            "delay_correction",
            "The measured Bode needed about 1 ms of internal delay compensated; at 100 "
            "frames/s it deviates at high frequency while at 200 frames/s it fits very well.",
            "~1 ms compensated; 200 frames/s fits better",
            "an uncorrected 1 ms lowers the phase by 360 f x 1 ms: -7.2 deg at 20 Hz (100 "
            "frames/s, top of its range), -14.4 deg at 40 Hz (200 frames/s); on the loop's "
            f"piecewise-linear motion {lag[100.0]:.1f} and {lag[200.0]:.1f} deg",
            False,
            "a fixed delay moves the phase by the same angle at a given frequency whatever the "
            "frame rate, so over each rate's range (to 0.2 fs) it deviates twice as much at "
            "200 frames/s: a 1 ms delay cannot be why 100 frames/s fits worse. Something "
            "scaling with the frame period would (an exposure not lasting the whole frame, "
            "a delay of a fixed fraction of a frame); the paper does not say which",
        )
    )

    def peak_command(sr: ServoSettings) -> float:
        """max |u| of the linear loop's 10 px step."""
        step10 = np.r_[np.zeros(5), np.full(95, 10.0)]
        run = simulate(_true_plant(sr).plant(), ControlLaw(build_controller(sr)), step10)
        return float(np.nanmax(np.abs(run.command)))

    peaks = []
    for n in (10.0, 5.0, 2.0, 1.0):
        sr = ServoSettings("rst", "paper", 100.0, natural_period=n, integrator=True)
        peaks.append((n, settling_samples(build_controller(sr), _true_plant(sr)), peak_command(sr)))
    db_peak = peak_command(s3)
    claims.append(
        _claim(
            "deadbeat_fastest",
            "Deadbeat is the fastest RST, with the strongest control signals.",
            "fastest, largest commands",
            "peak |u| for a 10 px step at 100 frames/s (integrating designs): "
            + ", ".join(f"RST N = {n:g}: {pk:.1f}" for n, _, pk in peaks)
            + f"; deadbeat (eq. 3 derived): {db_peak:.1f}, settling in {n_ramp} samples",
            db_peak >= max(pk for _, _, pk in peaks)
            and all(a[2] <= b[2] for a, b in zip(peaks, peaks[1:])),
            "the command grows as the target gets faster, and deadbeat (all poles at 0) is the "
            "limit of the RST family",
        )
    )

    step("Fig. 6: identification at 100 and 200 frames/s (rendered images, tracker, encoder loop)")
    f6 = fig6(out, quick)
    worst_g = max(v["max_gain_error_db"] for v in f6.values())  # type: ignore[index]
    worst_p = max(v["max_phase_error_deg"] for v in f6.values())  # type: ignore[index]
    claims.append(
        _claim(
            "fig6",
            "The measured camera Bode at 100 and 200 frames/s follows the averaging filter.",
            "measured matches eq. (1) (after compensating ~1 ms of internal delay)",
            f"largest deviation {worst_g:.3f} dB and {worst_p:.2f} deg over "
            f"{sum(len(v['f_hz']) for v in f6.values())} frequencies",  # type: ignore[index]
            worst_g < 0.2 and worst_p < 1.0,
            "the sim has no internal delay; with one, `vs analyze diagnose` finds it "
            "(docs/diagnosis.md)",
        )
    )

    step("the identification procedure: other P gains and amplitudes")
    cases = [(0.5, 0.1), (0.25, 0.1), (0.8, 0.1), (0.5, 0.03), (0.5, 0.3)]
    errs = [(b, a, *camera_bode_error(100.0, b, a, 4 if quick else 8)) for b, a in cases]
    claims.append(
        _claim(
            "ident_independent",
            "The identification (P loop on the encoder, 1-20 Hz at 100 frames/s, 2-40 Hz at "
            "200) gives the camera whatever the P gain and the amplitude.",
            "independent of P gain and amplitude",
            "largest deviation from eq. (1) at 100 frames/s: "
            + "; ".join(
                f"pole 1-{b:g}, {a:g} rad: {g:.3f} dB, {ph:.2f} deg" for b, a, g, ph in errs
            ),
            # the tolerance of Fig. 6's own agreement (the identification's precision)
            all(g < 0.2 and ph < 1.0 for _, a, g, ph in errs if a >= 0.1),
            "the camera is measured from the encoder to the centroid, so the loop around it "
            "(P gain) cancels out; what remains is the dead zone and the encoder's quantisation "
            "(2000 counts), which weigh more at small amplitudes: within Fig. 6's 0.2 dB and 1 deg "
            "from 0.1 rad up, several times that at 0.03 rad",
        )
    )

    step("Fig. 10 and 11: deadbeat at 100 Hz on the rotational rig, with and without camera model")
    s10 = ServoSettings("deadbeat", "paper", 100.0, reference="ramp", threshold=0.5)
    r10 = _servo(rotational(100.0), s10)
    m10 = metrics(r10)
    lim11 = Limits(command_limit=40.0, position_min=-0.6, position_max=0.6, frame_period=0.01)
    s11 = ServoSettings("deadbeat", "paper-no-camera", 100.0, reference="ramp")
    r11 = _servo(rotational(100.0), s11, lim11)
    m11 = metrics(r11)
    _plot_runs(
        out / "fig10_11.png",
        [
            ("Fig. 10: deadbeat with the camera model, 100 Hz", r10),
            ("Fig. 11: deadbeat without the camera model (eq. 4), 100 Hz", r11),
        ],
    )
    claims.append(
        _claim(
            "fig10",
            "Deadbeat with the camera model at 100 Hz: the output stabilises in less than 0.1 s.",
            "< 0.1 s",
            _fmt_steps(m10),
            _settled(m10, 0.1),
            "deadbeat with a ramp target (integrator) on the exposure-averaged plant; dead zone "
            f"{DEAD_ZONE} and the 2000-count encoder in the rig",
        )
    )
    err10 = max(r["final_error_px"] for r in m10)
    claims.append(
        _claim(
            "fig10_threshold",
            "A little steady-state error remains, due to the threshold on the integrator.",
            "small steady-state error",
            f"mean |error| over the last 0.1 s of each step up to {err10:.2f} px with a 0.5 px "
            "threshold",
            0.0 < err10 <= 0.5 + 0.1,
            "inside the threshold the integrator is off and the dead zone holds the arm: the "
            "error stays below the threshold (plus tracker noise)",
        )
    )
    hunt = hunting(100.0, replace(s10, threshold=0.0))
    rest = hunting(100.0, s10)
    claims.append(
        _claim(
            "limit_cycle",
            "The integrator yields a limit cycle (the output oscillates around the desired "
            "value); a threshold on the integrator avoids it.",
            "limit cycle without the threshold, none with it",
            f"Fig. 10's deadbeat, dead zone {LIMIT_CYCLE_DEAD_ZONE}: without a threshold the arm "
            f"reverses {hunt[0]:.1f} times/s and travels {hunt[1]:.2f} px in the last "
            f"{HOLD[1]:g} s of the hold; with the 0.5 px threshold {rest[0]:.1f} times/s, "
            f"{rest[1]:.2f} px",
            hunt[0] > 0.0 and hunt[1] > 0.05 and rest == (0.0, 0.0),
            "the integrator winds the command up until it crosses the dead zone; the arm jumps "
            "past the target and the integrator winds back (hunting). Inside the threshold "
            "the integrator stops and the dead zone holds the arm still, off the target by "
            "less than the threshold",
        )
    )
    clipped = r11.reasons.get("clipped", 0) + r11.reasons.get("position_limit", 0)
    claims.append(
        _claim(
            "fig11",
            "Deadbeat without the camera model (eq. 4) at 100 Hz is totally unstable.",
            "unstable",
            f"{_fmt_steps(m11)}; the actuator clipped or stopped {clipped} of "
            f"{r11.stamp.size} commands; design pole radius on the real plant {r4:.4f}",
            not _settled(m11, 0.5) and r4 > 1.0,
            "the camera's half-frame lag is missing from the design: the loop has a pole "
            "outside the unit circle",
        )
    )

    step("Fig. 12: RST (N = 10, integrator) at 500 Hz on the rotational rig; deadbeat at 500 Hz")
    s12 = ServoSettings("rst", "paper", 500.0, natural_period=10.0, integrator=True)
    r12 = _servo(rotational(500.0), s12)
    m12 = metrics(r12)
    s12n = ServoSettings("rst", "paper-no-camera", 500.0, natural_period=10.0, integrator=True)
    rad12n = _radius(s12n)
    r12n = _servo(rotational(500.0), s12n, Limits(command_limit=40.0, frame_period=0.002))
    m12n = metrics(r12n)
    _plot_runs(
        out / "fig12.png",
        [
            ("Fig. 12: RST, N = 10, integrator, 500 Hz", r12),
            ("RST designed without the camera model, 500 Hz", r12n),
        ],
    )
    claims.append(
        _claim(
            "fig12",
            "RST at 500 Hz with an integrator and omega_n T = 10 reaches steady state after "
            "about 0.1 s.",
            "about 0.1 s",
            _fmt_steps(m12),
            _settled(m12, 0.15),
            "omega_n T = 10 read as N = 1/(omega_n T) = 10 samples (see 'omega_n_T')",
        )
    )
    rst_hunt = [(n, *hunting(500.0, replace(s12, natural_period=n))) for n in (1.0, 3.0, 10.0)]
    claims.append(
        _claim(
            "rst_limit_cycle",
            "With the RST the loop can be slowed down until the limit cycle vanishes, at "
            "omega_n T = 10.",
            "no limit cycle at omega_n T = 10",
            f"RST with an integrator at 500 Hz, dead zone {LIMIT_CYCLE_DEAD_ZONE}, arm "
            f"reversals and travel in the last {HOLD[1]:g} s: "
            + "; ".join(f"N = {n:g}: {r:.1f}/s, {t:.2f} px" for n, r, t in rst_hunt),
            rst_hunt[0][1] > 1.0 and rst_hunt[-1][1] == 0.0,
            "a slower target gives the integrator a smaller gain: it winds the command across "
            "the dead zone slowly enough for the arm to creep onto the target instead of "
            "jumping past it; N = 10 samples (the reading adopted) is the first without reversals",
        )
    )
    sweep = [(n, _radius(replace(s12n, natural_period=n))) for n in (10.0, 5.0, 3.0, 2.0, 1.0)]
    unstable_n = [n for n, r in sweep if r > 1.0]
    rst_why = (
        "computed: designed on the plant without camera, the RST's closed-loop pole radii on "
        "the real plant are "
        + ", ".join(f"{r:.3f} for N = {n:g}" for n, r in sweep)
        + ": a target of N = 10 samples is slow enough to tolerate the missing half-frame lag"
        + (
            f"; only N <= {max(unstable_n):g} is unstable."
            if unstable_n
            else "; none of these is unstable."
        )
        + " The paper's instability needs something the model lacks (e.g. latency: see the "
        "deadbeat's 0.36 T delay margin in the README)"
    )
    claims.append(
        _claim(
            "rst_no_camera",
            "RST designed with the simplified camera model is totally unstable.",
            "unstable",
            f"design pole radius on the real plant {rad12n:.4f}; {_fmt_steps(m12n)}",
            rad12n > 1.0 and not _settled(m12n, 0.5),
            rst_why,
        )
    )
    lit = [(w, _radius(replace(s12n, natural_period=1.0 / w))) for w in (1.0, 2.0, 5.0, 10.0)]
    w_lo, w_hi = 1.0, 2.0  # the omega_n T where the radius crosses 1 (bisection)
    for _ in range(40):
        mid = 0.5 * (w_lo + w_hi)
        if _radius(replace(s12n, natural_period=1.0 / mid)) > 1:
            w_hi = mid
        else:
            w_lo = mid
    claims.append(
        _claim(
            "rst_no_camera_literal",
            "RST designed with the simplified camera model is totally unstable (omega_n T read "
            "literally: omega_n = 10/T).",
            "unstable",
            "pole radius on the real plant "
            + ", ".join(f"{r:.4f} at omega_n T = {w:g}" for w, r in lit)
            + f"; unstable for omega_n T >= {w_hi:.3f}",
            lit[-1][1] > 1.0,
            "under the literal reading the paper is right; under N = 1/(omega_n T) = 10 samples "
            "(the reading the project adopts: only it gives Fig. 12's 0.1 s and 'higher is "
            "slower', see 'omega_n_T') this claim fails ('rst_no_camera'). No single reading "
            "makes Fig. 12 and this claim both hold",
        )
    )
    wn_literal = 10.0 * 500.0  # omega_n T = 10 literally, T = 2 ms
    s_lit = ServoSettings("rst", "paper", 500.0, natural_period=1.0 / 10.0, integrator=True)
    rad_lit = _radius(s_lit)
    claims.append(
        _claim(
            "omega_n_T",
            "The higher omega_n T is set, the slower the feedback; omega_n T = 10 is used.",
            "omega_n T = 10, higher is slower",
            f"read literally (omega_n = {wn_literal:g} rad/s at 500 Hz) the target poles have "
            f"radius {math.exp(-10 / math.sqrt(2)):.2g} (practically deadbeat, largest "
            f"closed-loop pole {rad_lit:.2g}) and higher would be faster; read as "
            "N = 1/(omega_n T) = 10 samples, it settles in about 0.12 s as Fig. 12 shows",
            False,
            "the statement contradicts itself literally; only N = 10 samples matches both 'higher "
            "is slower' and the ~0.1 s of Fig. 12, so the project uses natural_period = 10",
        )
    )
    sdb = ServoSettings("deadbeat", "paper", 500.0, reference="ramp")
    sat_rows, sat_runs = [], []
    for limit in (20.0, 5.0, 2.0, 1.0):
        r = _servo(rotational(500.0, (f"saturation:limit={limit}",)), sdb)
        sat_rows.append((limit, _settled(metrics(r), 0.3)))
        sat_runs.append((f"deadbeat at 500 Hz, rotational rig, drive saturated at {limit:g}", r))
    _plot_runs(out / "deadbeat500.png", sat_runs[1:3])
    unstable_below = [lim for lim, ok in sat_rows if not ok]
    claims.append(
        _claim(
            "deadbeat500",
            "Deadbeat at 500 Hz is unstable with the rotational motor, due to saturation.",
            "unstable (saturation)",
            "with a drive saturation of "
            + ", ".join(
                f"{lim:g}: {'settles' if ok else 'does not settle'}" for lim, ok in sat_rows
            )
            + " (10 px steps)",
            bool(unstable_below),
            "linear deadbeat at 500 Hz is stable; with its large commands (tens of units for a "
            "10 px step in 3 frames) and an integrator, saturation makes it wind up"
            + (
                f": unstable for limits <= {max(unstable_below):g}"
                if unstable_below
                else ": not reproduced at these limits"
            ),
        )
    )

    delay_cases = [
        ("deadbeat, 500 Hz (eq. 3 derived)", sdb),
        ("deadbeat without camera, 100 Hz (eq. 4, Fig. 11)", s11),
        ("RST N = 10 without camera, 500 Hz", s12n),
        (
            "step deadbeat without camera, 500 Hz (linear stage)",
            ServoSettings("deadbeat", "paper-no-camera", 500.0, reference="step"),
        ),
        ("deadbeat with camera, 100 Hz (Fig. 10)", s10),
    ]
    delayed = [(name, _radius(st), _radius(st, STATED_DELAY)) for name, st in delay_cases]
    claims.append(
        _claim(
            "stated_delay",
            "About 1 ms of internal delay (the paper's own figure) as a cause of the "
            "instabilities it reports.",
            "~1 ms internal delay (compensated in the identification)",
            "largest pole radius without / with 1 ms: "
            + "; ".join(f"{n} {a:.4f} / {b:.4f}" for n, a, b in delayed),
            delayed[0][2] > 1.0,
            "at 500 frames/s 1 ms is half a frame: eq. (3)'s deadbeat, stable without it, is "
            f"unstable with it (radius {delayed[0][2]:.3f}) with no saturation at all; the RST "
            "at N = 10 and the step deadbeat stay stable; at 100 frames/s the camera-model "
            "deadbeat keeps a margin (0.36 T = 3.6 ms)",
        )
    )
    next(c for c in claims if c["id"] == "deadbeat500")["why"] += (
        f". A second cause the paper states: its ~1 ms internal delay alone makes this deadbeat "
        f"unstable (radius {delayed[0][2]:.3f}, see 'stated_delay'); the data cannot tell which"
        " of the two (or both) acted"
    )

    step("Fig. 13 and 14: linear stage at 500 Hz, deadbeat and RST without integrator")
    s13 = ServoSettings("deadbeat", "paper", 500.0, reference="step")
    n_step_500 = settling_samples(build_controller(s13), _true_plant(s13))
    r13 = _servo(linear(500.0), s13)
    m13 = metrics(r13)
    s14 = ServoSettings("rst", "paper", 500.0, natural_period=10.0)
    r14 = _servo(linear(500.0), s14)
    m14 = metrics(r14)
    s13n = ServoSettings("deadbeat", "paper-no-camera", 500.0, reference="step")
    r13n = _servo(linear(500.0), s13n, Limits(command_limit=40.0, frame_period=0.002))
    m13n = metrics(r13n)
    _plot_runs(
        out / "fig13_14.png",
        [
            ("Fig. 13: deadbeat, linear stage, 500 Hz", r13),
            ("Fig. 14: RST N = 10, linear stage, 500 Hz", r14),
            ("deadbeat without the camera model, linear stage, 500 Hz", r13n),
        ],
    )
    claims.append(
        _claim(
            "fig13_settling",
            "Linear stage, deadbeat at 500 Hz: settling below 0.1 s; the second step below 0.01 s.",
            "< 0.1 s; second step < 0.01 s",
            _fmt_steps(m13),
            _settled(m13, 0.1)
            and m13[-1]["settling_s"] is not None
            and m13[-1]["settling_s"] < 0.01,
            f"the second (backward) step moves at the design gain: a step deadbeat settles in "
            f"{n_step_500} frames ({n_step_500 * 2} ms at 500 Hz); the first (forward, gain "
            f"x{FORWARD_GAIN}) overshoots and takes longer",
        )
    )
    o1, o2 = m13[0]["overshoot_percent"] or 0.0, m13[-1]["overshoot_percent"] or 0.0
    claims.append(
        _claim(
            "fig13_overshoot",
            "The overshoot appears on the first step only; a direction-dependent gain could "
            "cause it.",
            "overshoot on the first step only (suspected asymmetric gain)",
            f"with forward gain x{FORWARD_GAIN}: overshoot {o1:.0f} % on the first step, "
            f"{o2:.0f} % on the second",
            o1 > 5.0 and o2 < 2.0,
            "a gain above the design gain in one direction overshoots a deadbeat step in that "
            "direction only: the paper's suspicion is consistent with the physics",
        )
    )
    claims.append(
        _claim(
            "fig14",
            "RST at 500 Hz (omega_n T = 10, no integrator) on the linear stage behaves like "
            "the deadbeat.",
            "similar to Fig. 13",
            _fmt_steps(m14),
            _settled(m14, 0.15)
            and (m14[0]["overshoot_percent"] or 0) > (m14[-1]["overshoot_percent"] or 0),
            "similar in shape: both settle and the forward step overshoots more (the "
            "direction-dependent gain); the RST is slower by design, its target taking "
            "N = 10 samples, so 0.11 s against the deadbeat's 0.008 s",
        )
    )
    err_lin = max(r["final_error_px"] for r in (*m13, *m14))
    claims.append(
        _claim(
            "linear_steady_state",
            "On the linear stage, the steady-state error is almost zero without an integrator.",
            "near zero",
            f"mean |error| over the last 0.1 s of each step: at most {err_lin:.3f} px "
            "(deadbeat and RST, no integrator)",
            err_lin < 0.2,
            "the stage integrates velocity itself (eq. 2 has the pole at 1), so a type-1 loop "
            "follows a step with zero error without an integrator in the controller; only noise"
            " remains",
        )
    )
    claims.append(
        _claim(
            "linear_no_camera",
            "On the linear stage, controllers tuned with the simplified camera model are "
            "totally unstable.",
            "unstable",
            _fmt_steps(m13n),
            not _settled(m13n, 0.5),
            f"computed: the step-type deadbeat without camera model is u = e/K (S = 1, R = T = "
            f"1/K); on the camera plant its characteristic polynomial 1 - 0.5 z^-1 + 0.5 z^-2 "
            f"has poles of radius {_radius(s13n):.3f}: stable, with overshoot. Only the "
            "integrating deadbeat (eq. 4, radius 1.1228) diverges; the paper's linear-stage "
            "controllers had no integrator, so their instability is not explained by the "
            "camera model alone",
        )
    )
    s13i = ServoSettings("deadbeat", "paper-no-camera", 500.0, reference="ramp")
    rad13i = _radius(s13i)
    claims.append(
        _claim(
            "linear_no_camera_integrator",
            "On the linear stage, controllers tuned with the simplified camera model are "
            "totally unstable (read: the controllers had an integrator, as eq. 4).",
            "unstable",
            f"integrating deadbeat without the camera model (eq. 4's kind) at 500 Hz: pole "
            f"radius {rad13i:.4f} on the camera plant",
            rad13i > 1.0,
            "under this reading the paper is right; the project adopts the paper's own words "
            "for the linear stage (its controllers without integrator, Fig. 13 and 14), under "
            "which the claim fails ('linear_no_camera')",
        )
    )
    step(f"the paper's hardware figures: the loop at {PAPER_MAX_FRAME_RATE:g} frames/s")
    s955 = replace(s10, frame_rate=PAPER_MAX_FRAME_RATE)
    m955 = metrics(_servo(rotational(PAPER_MAX_FRAME_RATE), s955))
    sensor = SensorConfig()
    fov = sensor.width / 100.0  # mm: the linear rig's K_I is 100 px/mm
    counts = rotational(PAPER_MAX_FRAME_RATE).effect("encoder_quantization")["counts"]  # type: ignore[index]
    claims.append(
        _claim(
            "hardware",
            "The test beds: a 256 x 256 camera up to 955 frames/s, a 500-pulse encoder, a "
            "linear stage with 20 mm of travel.",
            f"{PAPER_SENSOR[0]} x {PAPER_SENSOR[1]}, {PAPER_MAX_FRAME_RATE:g} frames/s, "
            f"{PAPER_ENCODER_PULSES} pulses, {PAPER_STAGE_TRAVEL:g} mm",
            f"sensor {sensor.width} x {sensor.height} (every rig); encoder "
            f"{counts:g} counts; Fig. 10's deadbeat at "
            f"{PAPER_MAX_FRAME_RATE:g} frames/s (T = {1e3 / PAPER_MAX_FRAME_RATE:.3f} ms): "
            f"{_fmt_steps(m955)}; the linear stage's image spans {fov:.2f} mm of its "
            f"{PAPER_STAGE_TRAVEL:g} mm",
            (sensor.width, sensor.height) == PAPER_SENSOR
            and counts == 4 * PAPER_ENCODER_PULSES
            and _settled(m955, 0.1)
            and fov < PAPER_STAGE_TRAVEL,
            "the encoder is read in quadrature (4 counts per pulse: 2000, the reading adopted; "
            "the paper gives pulses only); the frame rate is a parameter of every rig and the "
            "top one runs like the others; the stage's travel never binds: at 100 px/mm the "
            f"marker leaves the image after {fov / 2:.2f} mm either way, so the linear runs "
            "need no position limit",
        )
    )
    (out / "claims.json").write_text(json.dumps(claims, indent=2) + "\n")
    lines = [
        "# The paper's claims, checked in the simulator",
        "",
        "| id | statement | paper | project | agrees | why | parameters the paper does not "
        "give (chosen) |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in claims:
        cells = [str(c[k]).replace("|", "/") for k in ("id", "statement", "paper", "project")]
        chosen = "; ".join(f"{k} {v}" for k, v in c["parameters"].items()) or "none"
        lines.append(
            "| "
            + " | ".join(cells)
            + f" | {'yes' if c['agrees'] else 'no'} | "
            + str(c["why"]).replace("|", "/")
            + f" | {chosen.replace('|', '/')} |"
        )
    (out / "claims.md").write_text("\n".join(lines) + "\n")
    step(
        f"wrote {out}/claims.json, claims.md, fig6.png, fig10_11.png, fig12.png, "
        "deadbeat500.png, fig13_14.png"
    )
    return claims
