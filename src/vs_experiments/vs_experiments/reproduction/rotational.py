"""Section IV-C-1: the rotational motor, deadbeat at 100 Hz (Fig. 10, 11) and the RST at 500 Hz
(Fig. 12), with the integrator's limit cycle."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from vs_control.loop_simulation import closed_loop_response
from vs_control.servo import ServoSettings, build_controller
from vs_model.transfer import DiscreteTransfer, pmul

from ..offline import ServoRun
from .claim import Claim, hunt_parameters, numbers, rotational_parameters
from .equations import eq4_radius, ramp_samples
from .figures import plot_runs
from .instability import (
    deadbeat500,
    omega_n_t,
    response_time_t,
    rst_no_camera,
    rst_no_camera_literal,
    rst_period_2pi,
    stated_delay,
)
from .rigs import (
    DEAD_ZONE,
    FIG10,
    FIG11,
    FIG12,
    FIG12_NO_CAMERA,
    HOLD,
    LIMIT_CYCLE_DEAD_ZONE,
    LIMITS_500,
    LIMITS_FIG11,
    dead_zone_loop,
    fmt_steps,
    hunting,
    metrics,
    rotational,
    servo,
    settled,
    tracker_noise,
    true_plant,
)

RST_TARGETS = (1.0, 3.0, 10.0)  # N, samples: rst_limit_cycle
NOISE_SEEDS = range(5)  # the model loop's noisy runs, averaged
SMALL_DEAD_ZONE = 0.02  # fig12_dead_zone: below the rig's


def threshold() -> dict[str, str]:
    """Fig. 10's integrator threshold."""
    return {"threshold": f"{FIG10.threshold:g} px"}


def fig10(m10: list[dict]) -> Claim:
    """Fig. 10's settling."""
    return Claim(
        "fig10",
        "Deadbeat with the camera model at 100 Hz: the output stabilises in less than 0.1 s.",
        "< 0.1 s",
        fmt_steps(m10),
        settled(m10, 0.1),
        "deadbeat with a ramp target (integrator) on the exposure-averaged plant; dead zone "
        f"{DEAD_ZONE} and the 2000-count encoder in the rig",
        rotational_parameters(threshold()),
    )


def step_overshoots(run: ServoRun, k_i: float) -> list[float]:
    """The arm's overshoot (% of each reference step) on the rig, from its true position
    (rad, times K_I)."""
    x = (run.position - run.position[0]) * k_i
    ref = run.reference - run.reference[0]
    starts = [k for k in range(1, ref.size) if ref[k] != ref[k - 1]]
    out = []
    for i, k0 in enumerate(starts):
        k1 = starts[i + 1] if i + 1 < len(starts) else ref.size
        size = ref[k0] - ref[k0 - 1]
        out.append(100.0 * float(np.max((x[k0:k1] - ref[k0]) * np.sign(size))) / abs(size))
    return out


def fig10_overshoot(r10: ServoRun, m10: list[dict]) -> Claim:
    """Eq. (3)'s overshoot, image and arm, beside Fig. 10's settling."""
    plant = true_plant(FIG10)
    c = build_controller(FIG10)
    image = closed_loop_response(c, plant.plant(), 10)
    arm_tf = DiscreteTransfer(
        pmul(plant.motor().num, c.t), c.characteristic(plant.plant()), plant.period
    )
    arm = arm_tf.step(10) * plant.interaction_gain
    over = [r["overshoot_percent"] for r in m10]
    return Claim(
        "fig10_overshoot",
        "Fig. 10's deadbeat (eq. 3, with integrator) stabilises in less than 0.1 s (the paper "
        "says nothing of an overshoot).",
        "< 0.1 s",
        f"linear loop, unit step: image {numbers(image[:5])} (overshoot "
        f"{100 * (image.max() - 1):.0f} %), arm {numbers(arm[:5])} (overshoot "
        f"{100 * (arm.max() - 1):.0f} %), settled from sample {ramp_samples()} "
        f"({ramp_samples() * 1e3 / FIG10.frame_rate:.0f} ms); the rig: image overshoot "
        + ", ".join(f"{o:.0f} %" for o in over)
        + ", arm "
        + ", ".join(f"{o:.0f} %" for o in step_overshoots(r10, FIG10.interaction_gain)),
        settled(m10, 0.1),
        "a ramp-type deadbeat must overshoot a step: its step error (1 - z^-1)(1 + 0.75 z^-1) "
        "= 1 - 0.25 z^-1 - 0.75 z^-2 sums to zero (two integrators in the loop), so the "
        "output crosses the reference; the arm, which the camera sees averaged over the "
        "frame, is at 2.5 times the step after one frame. Fast (30 ms) as the paper says, "
        "but 75 % over in the image and 150 % for the arm",
        rotational_parameters(threshold()),
    )


def fig10_threshold(m10: list[dict]) -> Claim:
    """Fig. 10's steady-state error, inside the threshold."""
    err10 = max(r["final_error_px"] for r in m10)
    return Claim(
        "fig10_threshold",
        "A little steady-state error remains, due to the threshold on the integrator.",
        "small steady-state error",
        f"mean |error| over the last 0.1 s of each step up to {err10:.2f} px with a "
        f"{FIG10.threshold:g} px threshold",
        0.0 < err10 <= FIG10.threshold + 0.1,
        "inside the threshold the integrator is off and the dead zone holds the arm: the "
        "error stays below the threshold (plus tracker noise)",
        rotational_parameters(threshold()),
    )


def noise_driven(s: ServoSettings) -> tuple[float, float, float]:
    """The model loop's reversals per second with LIMIT_CYCLE_DEAD_ZONE, noise-free, and its
    last command; then with the rig tracker's noise (mean over NOISE_SEEDS)."""
    free, _, u = dead_zone_loop(s, LIMIT_CYCLE_DEAD_ZONE)
    sd = tracker_noise()
    noisy = [dead_zone_loop(s, LIMIT_CYCLE_DEAD_ZONE, sd, seed)[0] for seed in NOISE_SEEDS]
    return free, u, float(np.mean(noisy))


def limit_cycle() -> Claim:
    """The integrator's hunting without the threshold, rest with it; noise-driven."""
    s = replace(FIG10, threshold=0.0)
    hunt, rest = hunting(100.0, s), hunting(100.0, FIG10)
    free, u, noisy = noise_driven(s)
    return Claim(
        "limit_cycle",
        "The integrator yields a limit cycle (the output oscillates around the desired "
        "value); a threshold on the integrator avoids it.",
        "limit cycle without the threshold, none with it",
        f"Fig. 10's deadbeat, dead zone {LIMIT_CYCLE_DEAD_ZONE}: without a threshold the arm "
        f"reverses {hunt[0]:.1f} times/s and travels {hunt[1]:.2f} px in the last "
        f"{HOLD[1]:g} s of the hold; with the {FIG10.threshold:g} px threshold {rest[0]:.1f} "
        f"times/s, {rest[1]:.2f} px. The model's loop with the same pure dead zone and no "
        f"noise: {free:.1f} reversals/s, the command creeping to {u:.3f} (the dead zone's "
        f"edge); with white centroid noise of {tracker_noise():.3f} px sd (the rig's tracker "
        f"on a still marker): {noisy:.1f} reversals/s (mean of {len(NOISE_SEEDS)} seeds)",
        hunt[0] > 0.0 and hunt[1] > 0.05 and rest == (0.0, 0.0),
        "the hunting is noise-driven, not a limit cycle of the dead zone itself: without "
        "noise the integrator winds the command up to the dead zone's edge and the arm creeps "
        "onto the target and stays. The tracker's noise, times the deadbeat's error gain of "
        "3.5, kicks the command across the edge one way, then the other. Inside the "
        "threshold the integrator stops and the dead zone holds the arm still, off the "
        "target by less than the threshold",
        hunt_parameters(threshold()),
    )


def fig11(r11: ServoRun, m11: list[dict]) -> Claim:
    """Fig. 11: eq. (4) on the rig diverges."""
    clipped = r11.reasons.get("clipped", 0) + r11.reasons.get("position_limit", 0)
    r4 = eq4_radius()
    return Claim(
        "fig11",
        "Deadbeat without the camera model (eq. 4) at 100 Hz is totally unstable.",
        "unstable",
        f"{fmt_steps(m11)}; the actuator clipped or stopped {clipped} of "
        f"{r11.stamp.size} commands; design pole radius on the real plant {r4:.4f}",
        not settled(m11, 0.5) and r4 > 1.0,
        "the camera's half-frame lag is missing from the design: the loop has a pole "
        "outside the unit circle",
        rotational_parameters(
            {
                "command limit": f"{LIMITS_FIG11.command_limit:g} units",
                "position limits": f"+-{LIMITS_FIG11.position_max:g} rad",
            }
        ),
    )


def fig10_11(out: Path) -> tuple[Claim, ...]:
    """Deadbeat at 100 Hz with and without the camera model; draws fig10_11.png."""
    r10 = servo(rotational(100.0), FIG10)
    r11 = servo(rotational(100.0), FIG11, LIMITS_FIG11)
    plot_runs(
        out / "fig10_11.png",
        [
            ("Fig. 10: deadbeat with the camera model, 100 Hz", r10),
            ("Fig. 11: deadbeat without the camera model (eq. 4), 100 Hz", r11),
        ],
    )
    m10 = metrics(r10)
    return (
        fig10(m10),
        fig10_overshoot(r10, m10),
        fig10_threshold(m10),
        limit_cycle(),
        fig11(r11, metrics(r11)),
    )


def fig12(m12: list[dict]) -> Claim:
    """Fig. 12's settling."""
    return Claim(
        "fig12",
        "RST at 500 Hz with an integrator and omega_n T = 10 reaches steady state after "
        "about 0.1 s.",
        "about 0.1 s",
        fmt_steps(m12),
        settled(m12, 0.15),
        "omega_n T = 10 read as N = 1/(omega_n T) = 10 samples (see 'omega_n_T')",
        rotational_parameters(),
    )


def rst_limit_cycle() -> Claim:
    """The RST's hunting at N = 1, 3, 10; noise-driven."""
    settings = [replace(FIG12, natural_period=n) for n in RST_TARGETS]
    hunt = [(s.natural_period, *hunting(500.0, s)) for s in settings]
    model = [noise_driven(s) for s in settings]
    targets = ", ".join(f"{n:g}" for n in RST_TARGETS)
    return Claim(
        "rst_limit_cycle",
        "With the RST the loop can be slowed down until the limit cycle vanishes, at "
        "omega_n T = 10.",
        "no limit cycle at omega_n T = 10",
        f"RST with an integrator at 500 Hz, dead zone {LIMIT_CYCLE_DEAD_ZONE}, arm "
        f"reversals and travel in the last {HOLD[1]:g} s: "
        + "; ".join(f"N = {n:g}: {r:.1f}/s, {t:.2f} px" for n, r, t in hunt)
        + f". The model's loop with the same pure dead zone, at N = {targets}: noise-free "
        + ", ".join(f"{m[0]:.1f}" for m in model)
        + " reversals/s (last commands "
        + ", ".join(f"{m[1]:.3f}" for m in model)
        + f"); with white centroid noise of {tracker_noise():.3f} px sd "
        + ", ".join(f"{m[2]:.1f}" for m in model)
        + f" (mean of {len(NOISE_SEEDS)} seeds)",
        hunt[0][1] > 1.0 and hunt[-1][1] == 0.0,
        "noise-driven, as the deadbeat's ('limit_cycle'): without noise no target hunts, "
        "the command ends inside the dead zone and the arm rests. With the tracker's noise a "
        "faster target (a larger gain on the error) kicks the command across the dead zone more "
        "often; a slower one winds it across slowly enough for the arm to creep onto the "
        "target instead of jumping past it; N = 10 samples (the reading adopted) is the "
        "first without reversals",
        hunt_parameters({"targets": f"N = {targets} samples"}),
    )


def fig12_dead_zone() -> Claim:
    """Fig. 12's 'high-frequency oscillations due to the control dead-zone', held."""
    with_dz = hunting(500.0, FIG12, dead_zone=DEAD_ZONE)
    small = hunting(500.0, FIG12, dead_zone=SMALL_DEAD_ZONE)
    without = hunting(500.0, FIG12, dead_zone=0.0)
    free = dead_zone_loop(FIG12, DEAD_ZONE)
    return Claim(
        "fig12_dead_zone",
        "Fig. 12 shows some high-frequency oscillations due to the control dead-zone.",
        "high-frequency oscillations (dead zone)",
        f"Fig. 12's RST, last {HOLD[1]:g} s of a {HOLD[0]:g} s hold, arm reversals and travel: "
        f"dead zone {DEAD_ZONE:g} (the rig's) {with_dz[0]:.1f}/s, {with_dz[1]:.3f} px; "
        f"{SMALL_DEAD_ZONE:g}: {small[0]:.1f}/s, {small[1]:.3f} px; none: {without[0]:.1f}/s, "
        f"{without[1]:.3f} px; the model's loop, dead zone {DEAD_ZONE:g}, noise-free: "
        f"{free[0]:.1f}/s, {free[1]:.3f} px",
        False,
        "not reproduced: the dead zone stills the arm rather than shaking it. Without it the "
        "tracker's noise (0.02 px) moves the arm at the frame rate, in swings of thousandths "
        "of a pixel the camera cannot show; a dead zone blocks these small commands, and at "
        "N = 10 the integrator does not hunt (see 'rst_limit_cycle', none even at 0.5). "
        "Oscillations the camera sees need more than a static dead zone (stiction, a motor "
        "ripple) or a faster target",
        {
            **rotational_parameters(),
            "dead zone": f"{DEAD_ZONE:g} (the rig's), {SMALL_DEAD_ZONE:g}, 0 units",
            "steps": f"+10 px held {HOLD[0]:g} s, the last {HOLD[1]:g} s watched",
        },
    )


def fig12_500(out: Path) -> tuple[Claim, ...]:
    """The RST at 500 Hz with and without the camera model (fig12.png), its limit cycle and
    readings, and the deadbeat at 500 Hz (deadbeat500.png)."""
    r12 = servo(rotational(500.0), FIG12)
    r12n = servo(rotational(500.0), FIG12_NO_CAMERA, LIMITS_500)
    plot_runs(
        out / "fig12.png",
        [
            ("Fig. 12: RST, N = 10, integrator, 500 Hz", r12),
            ("RST designed without the camera model, 500 Hz", r12n),
        ],
    )
    m12n = metrics(r12n)
    return (
        fig12(metrics(r12)),
        fig12_dead_zone(),
        rst_limit_cycle(),
        rst_no_camera(m12n),
        rst_no_camera_literal(),
        rst_period_2pi(),
        omega_n_t(),
        deadbeat500(out),
        response_time_t(),
        stated_delay(),
    )
