"""Section IV-B: the controllers, computed from the model alone: eq. (2) to (4), what the
design compensates, deadbeat's ramp error, settling and commands."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from vs_control.loop_simulation import ControlLaw, simulate
from vs_control.paper import printed_eq3, printed_eq4
from vs_control.servo import ServoSettings, build_controller
from vs_control.synthesis import factor
from vs_model.modelfile import builtin
from vs_model.transfer import pmul, z_roots

from . import claim
from .claim import Claim, numbers
from .rigs import EQ3, settling, true_plant

PEAK_STEP = 10.0  # px: the step whose peak command deadbeat_fastest compares
RAMP_SAMPLES = 12  # eq3_ramp_error: a unit ramp (1 px per sample) this long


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


def ramp_error(law: ControlLaw) -> np.ndarray:
    """The error of eq. (3)'s linear loop (the real plant) following r[k] = k px."""
    plant = true_plant(EQ3).plant()
    return simulate(plant, law, np.arange(float(RAMP_SAMPLES))).error


def _z_poly(coefs: np.ndarray, first: int = 0) -> str:
    """sum c_i z^-(first + i), the unit coefficients and zero terms left out."""
    terms = [
        ("" if abs(c - 1.0) < 1e-9 else f"{c:.4g} ") + f"z^-{first + i}"
        for i, c in enumerate(coefs)
        if abs(c) > 1e-9
    ]
    return " + ".join(terms).replace("+ -", "- ")


def eq3_ramp_error() -> Claim:
    """Eq. (3) tracks a ramp: its error z^-1 + 0.75 z^-2."""
    plant, k = true_plant(EQ3).plant(), true_plant(EQ3).loop_gain
    derived = build_controller(EQ3)
    # E/R = A S (the deadbeat's A S + B R = 1) and R = z^-1 / (1 - z^-1)^2 for r[k] = k
    a_s = pmul(plant.den, derived.s)
    e_poly = np.polydiv(a_s[::-1], np.array([1.0, -2.0, 1.0])[::-1])[0][::-1]
    e = ramp_error(ControlLaw(derived))
    printed = ramp_error(ControlLaw(printed_eq3(k, plant.dt)))
    zero_from = int(np.flatnonzero(np.abs(e) > 1e-9)[-1]) + 1
    return Claim(
        "eq3_ramp_error",
        "Eq. (3)'s deadbeat tracks a first-order reference (a ramp) after a finite number of "
        "samples.",
        "tracks a ramp",
        f"error to r[k] = k px, k = 0 to {RAMP_SAMPLES - 1}: derived eq. (3) {numbers(e)} (E(z) = "
        f"{_z_poly(e_poly, 1)}: zero from k = {zero_from}); the printed law {numbers(printed[:5])}"
        f" ... {numbers(printed[-1:])} (a constant lag of {printed[-1]:.2f} px per px/sample)",
        bool(np.all(np.abs(e[zero_from:]) < 1e-9)) and zero_from == 3,
        "with A S + B R = 1 the error is E = A S R: (1 - z^-1)^2 (1 + 0.75 z^-1) over a ramp's "
        "(1 - z^-1)^2 leaves z^-1 + 0.75 z^-2, two samples of error. The printed sign has no "
        "integrator (S(1) = 0.5), so only the plant's integrator acts: a step is followed, a "
        "ramp with a constant lag",
        claim.design(EQ3),
    )


def pole_zero_compensation() -> Claim:
    """What the design can compensate: the plant's poles and zeros against the unit circle."""
    plant = true_plant(EQ3).plant()
    f = factor(plant)
    poles, zeros = z_roots(plant.den), z_roots(plant.num)
    printed_s = z_roots(printed_eq3(1.0, plant.dt).s)
    return Claim(
        "pole_zero_compensation",
        "The RST design, as the deadbeat, is based on pole-zero compensation of the system "
        "poles and zeros, which are stable.",
        "stable poles and zeros, compensated",
        f"plant with the camera (eq. 1 times eq. 2, {EQ3.frame_rate:g} frames/s): poles z = "
        f"{numbers(poles.real)} (|z| {numbers(np.abs(poles))}), zeros z = "
        f"{numbers(zeros.real)} (|z| {numbers(np.abs(zeros))}), besides the one-sample delay; "
        f"compensated by the derived controllers: B+ = {numbers(f.b_plus)}, A+ = "
        f"{numbers(f.a_plus)} (nothing); the printed eq. (3)'s S has roots z = "
        f"{numbers(printed_s.real)}",
        False,
        "the motor's pole z = 1 and the camera's zero z = -1 lie on the unit circle: neither "
        "is stable, so there is nothing to compensate and both stay in the loop (the "
        "deadbeat and the RST place all poles with B- = z^-1 (1 + z^-1)/2 and A- = 1 - z^-1). "
        "Cancelling the zero at -1 is what the printed eq. (3) does: S = (1 + z^-1)(1 - 0.75 "
        "z^-1), a closed-loop pole at -1 that the camera hides (see 'eq3')",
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


def ramp_samples() -> int:
    """Samples eq. (3)'s derived deadbeat takes to settle (a ramp target, an integrator)."""
    return settling(EQ3)


def deadbeat_samples() -> Claim:
    """Deadbeat's finite settling, step and ramp targets."""
    s_step = replace(EQ3, reference="step")
    n_step = settling(s_step)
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
