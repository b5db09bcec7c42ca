"""The claims computed from the model alone: eq. (1) to (4), the camera's attenuation and phase,
the stated delay's phase, deadbeat's settling and commands."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from vs_control.design import settling_samples
from vs_control.loop_simulation import ControlLaw, simulate
from vs_control.paper import printed_eq3, printed_eq4
from vs_control.servo import ServoSettings, build_controller
from vs_model.effects import TransportDelay
from vs_model.loop import LoopModel
from vs_model.modelfile import builtin

from . import claim
from .claim import Claim
from .rigs import EQ3, STATED_DELAY, true_plant

PEAK_STEP = 10.0  # px: the step whose peak command deadbeat_fastest compares


def eq1() -> Claim:
    """Eq. (1) from the exposure integral."""
    cam = builtin("paper", 100.0).camera()
    return Claim(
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


def eq2() -> Claim:
    """Eq. (2): the ZOH of K/s."""
    model = builtin("paper", 100.0)
    mot = model.motor()
    return Claim(
        "eq2",
        "The ultrasonic motor is G(z) = K T z^-1 / (1 - z^-1).",
        "K T z^-1 / (1 - z^-1)",
        f"ZOH of K/s: num {np.round(mot.num, 12).tolist()}, den {mot.den.tolist()}",
        np.allclose(mot.num, [0.0, 0.01]) and np.allclose(mot.den, [1.0, -1.0]),
        "ZOH discretisation of a velocity-controlled actuator (T = 0.01 s, K_M = 1)",
        {"K_M": f"{model.motor_velocity_gain:g} (the form holds for any K)"},
    )


def att20() -> Claim:
    """Eq. (1)'s attenuation at 20 Hz, 100 frames/s."""
    g20 = float(builtin("paper", 100.0).camera().bode([20.0])[0][0])
    f25 = 100.0 / math.pi * math.acos(10 ** (-25 / 20))
    return Claim(
        "att20",
        "At 100 frames/s a 20 Hz component is attenuated by at least 25 dB.",
        ">= 25 dB",
        f"{-g20:.2f} dB",
        -g20 >= 25.0,
        f"|S| = |cos(pi f T)| = cos(0.2 pi) = 0.809, i.e. {g20:.2f} dB; 25 dB needs "
        f"f = {f25:.1f} Hz (0.48 fs), next to Nyquist",
    )


def eq3() -> Claim:
    """Eq. (3) as printed against the derived deadbeat."""
    plant, k = true_plant(EQ3).plant(), true_plant(EQ3).loop_gain
    eq3 = printed_eq3(k, 1.0 / EQ3.frame_rate)
    p3 = np.abs(eq3.poles(plant))
    return Claim(
        "eq3",
        "Eq. (3) is the deadbeat controller with the camera model and an integrator.",
        "U[k] = -1/4 U[k-1] + 3/4 U[k-2] + (5 E[k] - 3 E[k-1]) / (2K)",
        f"derived: {build_controller(EQ3).difference_equation(k)}; the printed law has S(1) = "
        f"{float(np.sum(eq3.s)):.2f} (no integrator) and closed-loop poles of radius "
        f"{', '.join(f'{r:.3g}' for r in sorted(p3)[::-1])}",
        False,
        "sign of the U[k-1] term: with +1/4 S contains (1 - z^-1) and the loop is deadbeat "
        "(all poles at 0); with -1/4 a pole sits at -1 (the arm oscillates at fs/2; the "
        "camera's zero at -1 hides it from the image)",
        claim.design(EQ3),
    )


def eq4_radius() -> float:
    """Eq. (4)'s largest closed-loop pole radius on the real (camera) plant at 100 frames/s."""
    plant = true_plant(EQ3)
    return float(np.max(np.abs(printed_eq4(plant.loop_gain, plant.period).poles(plant.plant()))))


def eq4() -> Claim:
    """Eq. (4) reproduced, and its radius on the camera plant."""
    k = true_plant(EQ3).loop_gain
    eq4 = printed_eq4(k, 1.0 / EQ3.frame_rate)
    derived4 = build_controller(replace(EQ3, model="paper-no-camera"))
    return Claim(
        "eq4",
        "Eq. (4) is the deadbeat controller designed without the camera model.",
        "U[k] = U[k-1] + (2 E[k] - E[k-1]) / K",
        f"derived: {derived4.difference_equation(k)}; on the real (camera) plant its "
        f"largest pole radius is {eq4_radius():.4f}",
        np.allclose(derived4.s, eq4.s) and np.allclose(derived4.r, eq4.r),
        "reproduced exactly; the pole radius above 1 is why Fig. 11 diverges",
        claim.design(EQ3),
    )


def ramp_samples() -> int | None:
    """Samples eq. (3)'s derived deadbeat takes to settle (a ramp target, an integrator)."""
    return settling_samples(build_controller(EQ3), true_plant(EQ3))


def deadbeat_samples() -> Claim:
    """Deadbeat's finite settling, step and ramp targets."""
    s_step = replace(EQ3, reference="step")
    n_step = settling_samples(build_controller(s_step), true_plant(s_step))
    n_ramp = ramp_samples()
    return Claim(
        "deadbeat_samples",
        "A deadbeat controller settles in a finite number of samples.",
        "finite settling",
        f"step target: {n_step} samples ({n_step * 10} ms at 100 frames/s); ramp target "
        f"(integrator, eq. 3 derived): {n_ramp} samples",
        n_step is not None and n_ramp is not None,
        "closed-loop poles all at z = 0 (vs_control.design.settling_samples)",
        claim.design(EQ3),
    )


def half_frame_delay() -> Claim:
    """A half-frame delay against S(z): same phase, and on ZOH motion the same gain."""
    cam100 = builtin("paper", 100.0)
    half = LoopModel(100.0, effects=(TransportDelay(seconds=0.005),), name="half-frame delay")
    (g_s,), (p_s,) = cam100.camera().bode([20.0])
    (g_d,), (p_d,) = half.camera().bode([20.0])
    ideal = math.degrees(-2 * math.pi * 20.0 * 0.005)  # e^{-j w T/2}: 0 dB at any f
    return Claim(
        "half_frame_delay",
        "A delay of T/2 has the same phase as S(z) but no gain loss: the camera is not a delay.",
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


def phase_of_delay(fs: float, f: float) -> float:
    """deg the stated delay adds to the camera's phase at f (piecewise-linear motion)."""
    cam = builtin("paper", 100.0).with_frame_rate(fs)
    delayed = cam.with_effect(TransportDelay(seconds=STATED_DELAY))
    return float(delayed.camera().bode([f])[1][0] - cam.camera().bode([f])[1][0])


def delay_correction() -> Claim:
    """The stated ~1 ms correction against the two frame rates' fits."""
    lag = {fs: phase_of_delay(fs, f) for fs, f in ((100.0, 20.0), (200.0, 40.0))}
    return Claim(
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
        {"delay": f"{STATED_DELAY * 1e3:g} ms (the paper's 'about 1 ms')"},
    )


def peak_command(s: ServoSettings, step: float = PEAK_STEP) -> float:
    """max |u| of the linear loop (the real plant) for a step of `step` px."""
    reference = np.r_[np.zeros(5), np.full(95, step)]
    run = simulate(true_plant(s).plant(), ControlLaw(build_controller(s)), reference)
    return float(np.nanmax(np.abs(run.command)))


def deadbeat_fastest() -> Claim:
    """Deadbeat's peak command against the RST family's at 100 frames/s."""
    peaks = []
    for n in (10.0, 5.0, 2.0, 1.0):
        sr = ServoSettings("rst", "paper", EQ3.frame_rate, natural_period=n, integrator=True)
        peaks.append((n, peak_command(sr)))
    db_peak = peak_command(EQ3)
    return Claim(
        "deadbeat_fastest",
        "Deadbeat is the fastest RST, with the strongest control signals.",
        "fastest, largest commands",
        f"peak |u| for a {PEAK_STEP:g} px step at 100 frames/s (integrating designs): "
        + ", ".join(f"RST N = {n:g}: {pk:.1f}" for n, pk in peaks)
        + f"; deadbeat (eq. 3 derived): {db_peak:.1f}, settling in {ramp_samples()} samples",
        db_peak >= max(pk for _, pk in peaks)
        and all(a[1] <= b[1] for a, b in zip(peaks, peaks[1:])),
        "the command grows as the target gets faster, and deadbeat (all poles at 0) is the "
        "limit of the RST family",
        {**claim.design(EQ3), "step": f"{PEAK_STEP:g} px"},
    )


CLAIMS = (
    eq1,
    eq2,
    att20,
    eq3,
    eq4,
    deadbeat_samples,
    half_frame_delay,
    delay_correction,
    deadbeat_fastest,
)
