"""Section IV-C-2: the linear stage at 500 Hz, deadbeat (Fig. 13) and RST (Fig. 14) without
integrator, and the controllers designed without the camera model."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

from vs_control.loop_simulation import closed_loop_response
from vs_control.servo import build_controller
from vs_model.effects import ComputeDelay

from . import claim
from .claim import Claim
from .figures import plot_runs
from .rigs import (
    FIG13,
    FIG13_NO_CAMERA,
    FIG14,
    FORWARD_GAIN,
    LIMITS_500,
    STATED_DELAY,
    STEPS,
    fmt_steps,
    linear,
    metrics,
    radius,
    servo,
    settled,
    settling,
    true_plant,
)


def parameters() -> dict[str, str]:
    """The stage's design gains (per mm), its direction-dependent gain, the two steps."""
    return claim.linear_rig(linear(500.0), FIG13, STEPS)


def fig13_settling(m13: list[dict]) -> Claim:
    """Fig. 13's settling, the second step's below 0.01 s."""
    n_step = settling(FIG13)
    return Claim(
        "fig13_settling",
        "Linear stage, deadbeat at 500 Hz: settling below 0.1 s; the second step below 0.01 s.",
        "< 0.1 s; second step < 0.01 s",
        fmt_steps(m13),
        settled(m13, 0.1) and m13[-1]["settling_s"] is not None and m13[-1]["settling_s"] < 0.01,
        f"the second (backward) step moves at the design gain: a step deadbeat settles in "
        f"{n_step} frames ({n_step * 2} ms at 500 Hz); the first (forward, gain "
        f"x{FORWARD_GAIN}) overshoots and takes longer",
        parameters(),
    )


def delayed_step(delay: float, designed_for: float = 0.0) -> tuple[float, float]:
    """Settling (2 %, s) and overshoot (%) of Fig. 13's step deadbeat (the linear model, the
    design gain: the second step) with `delay` s of compute delay in the loop, designed for
    `designed_for` s of it."""
    s = replace(FIG13, actuation_delay=designed_for)
    plant = (
        true_plant(FIG13).with_effect(ComputeDelay(seconds=delay)) if delay else true_plant(FIG13)
    )
    y = closed_loop_response(build_controller(s), plant.plant(), 200)
    outside = np.flatnonzero(np.abs(y - 1.0) > 0.02)
    n = int(outside[-1]) + 1 if outside.size else 0
    return n / FIG13.frame_rate, 100.0 * max(float(y.max()) - 1.0, 0.0)


def largest_delay(ok: Callable[[float, float], bool]) -> float:
    """The largest compute delay (s, below STATED_DELAY) with which the delay-free design's
    step still passes ok(settling s, overshoot %): bisection (both grow with the delay)."""
    lo, hi = 0.0, STATED_DELAY
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(*delayed_step(mid)) else (lo, mid)
    return lo


def fig13_delay() -> Claim:
    """The stated ~1 ms delay against Fig. 13's flat second step under 0.01 s."""
    free = delayed_step(0.0)
    late = delayed_step(STATED_DELAY)
    designed = delayed_step(STATED_DELAY, STATED_DELAY)
    rig = metrics(servo(linear(500.0).with_effect(ComputeDelay(seconds=STATED_DELAY)), FIG13))
    below = largest_delay(lambda t, o: t < 0.01)
    within = largest_delay(lambda t, o: t <= 0.01 + 1e-12)
    flat = largest_delay(lambda t, o: o < 2.0)
    return Claim(
        "fig13_delay",
        "Fig. 13's second step is almost flat and settles in less than 0.01 s, in a loop with "
        "about 1 ms of internal delay.",
        "flat, < 0.01 s; ~1 ms internal delay",
        f"Fig. 13's deadbeat (designed without delay), second step on the linear model: "
        f"without delay {free[0] * 1e3:.0f} ms, {free[1]:.0f} % overshoot; with "
        f"{STATED_DELAY * 1e3:g} ms {late[0] * 1e3:.0f} ms, {late[1]:.0f} %; on the stage "
        f"with {STATED_DELAY * 1e3:g} ms: {fmt_steps(rig)}. Below 0.01 s needs a delay under "
        f"{below * 1e3:.2f} ms ({within * 1e3:.2f} ms for 0.01 s exactly), an overshoot "
        f"below 2 % one under {flat * 1e3:.2f} ms; designed for the {STATED_DELAY * 1e3:g} "
        f"ms: {designed[0] * 1e3:.0f} ms, {designed[1]:.0f} %",
        late[0] < 0.01 and late[1] < 5.0,
        "a deadbeat designed without the delay and run with 1 ms (half a frame at 500 Hz) "
        "overshoots and rings: not the flat second step of Fig. 13. The two statements agree "
        "only if the stage's controller was designed for the delay (the project's "
        "actuation_delay; the paper's printed laws, eq. 3 and 4, have none) or the delay "
        "in that loop was a third of the stated one or less",
        {**parameters(), "delay": f"{STATED_DELAY * 1e3:g} ms as a compute delay"},
    )


def fig13_overshoot(m13: list[dict]) -> Claim:
    """Fig. 13's overshoot on the forward step only."""
    o1, o2 = m13[0]["overshoot_percent"] or 0.0, m13[-1]["overshoot_percent"] or 0.0
    return Claim(
        "fig13_overshoot",
        "The overshoot appears on the first step only; a direction-dependent gain could cause it.",
        "overshoot on the first step only (suspected asymmetric gain)",
        f"with forward gain x{FORWARD_GAIN}: overshoot {o1:.0f} % on the first step, "
        f"{o2:.0f} % on the second",
        o1 > 5.0 and o2 < 2.0,
        "a gain above the design gain in one direction overshoots a deadbeat step in that "
        "direction only: the paper's suspicion is consistent with the physics",
        parameters(),
    )


def fig14(m14: list[dict]) -> Claim:
    """Fig. 14 against Fig. 13."""
    return Claim(
        "fig14",
        "RST at 500 Hz (omega_n T = 10, no integrator) on the linear stage behaves like "
        "the deadbeat.",
        "similar to Fig. 13",
        fmt_steps(m14),
        settled(m14, 0.15)
        and (m14[0]["overshoot_percent"] or 0) > (m14[-1]["overshoot_percent"] or 0),
        "similar in shape: both settle and the forward step overshoots more (the "
        "direction-dependent gain); the RST is slower by design, its target taking "
        "N = 10 samples, so 0.11 s against the deadbeat's 0.008 s",
        parameters(),
    )


def linear_steady_state(m13: list[dict], m14: list[dict]) -> Claim:
    """The stage's steady-state error without integrator."""
    err = max(r["final_error_px"] for r in (*m13, *m14))
    return Claim(
        "linear_steady_state",
        "On the linear stage, the steady-state error is almost zero without an integrator.",
        "near zero",
        f"mean |error| over the last 0.1 s of each step: at most {err:.3f} px "
        "(deadbeat and RST, no integrator)",
        err < 0.2,
        "the stage integrates velocity itself (eq. 2 has the pole at 1), so a type-1 loop "
        "follows a step with zero error without an integrator in the controller; only noise"
        " remains",
        parameters(),
    )


def linear_no_camera(m13n: list[dict]) -> Claim:
    """The step deadbeat designed without the camera model, on the stage."""
    return Claim(
        "linear_no_camera",
        "On the linear stage, controllers tuned with the simplified camera model are "
        "totally unstable.",
        "unstable",
        fmt_steps(m13n),
        not settled(m13n, 0.5),
        f"computed: the step-type deadbeat without camera model is u = e/K (S = 1, R = T = "
        f"1/K); on the camera plant its characteristic polynomial 1 - 0.5 z^-1 + 0.5 z^-2 "
        f"has poles of radius {radius(FIG13_NO_CAMERA):.3f}: stable, with overshoot. Only the "
        "integrating deadbeat (eq. 4, radius 1.1228) diverges; the paper's linear-stage "
        "controllers had no integrator, so their instability is not explained by the "
        "camera model alone",
        parameters(),
    )


def linear_no_camera_integrator() -> Claim:
    """The same read with an integrator (eq. 4's kind)."""
    s = replace(FIG13_NO_CAMERA, reference="ramp")
    rad = radius(s)
    return Claim(
        "linear_no_camera_integrator",
        "On the linear stage, controllers tuned with the simplified camera model are "
        "totally unstable (read: the controllers had an integrator, as eq. 4).",
        "unstable",
        f"integrating deadbeat without the camera model (eq. 4's kind) at 500 Hz: pole "
        f"radius {rad:.4f} on the camera plant",
        rad > 1.0,
        "under this reading the paper is right; the project adopts the paper's own words "
        "for the linear stage (its controllers without integrator, Fig. 13 and 14), under "
        "which the claim fails ('linear_no_camera')",
        claim.design(s),
    )


def fig13_14(out: Path) -> tuple[Claim, ...]:
    """The stage's deadbeat, RST and no-camera deadbeat at 500 Hz; draws fig13_14.png."""
    r13 = servo(linear(500.0), FIG13)
    r14 = servo(linear(500.0), FIG14)
    r13n = servo(linear(500.0), FIG13_NO_CAMERA, LIMITS_500)
    plot_runs(
        out / "fig13_14.png",
        [
            ("Fig. 13: deadbeat, linear stage, 500 Hz", r13),
            ("Fig. 14: RST N = 10, linear stage, 500 Hz", r14),
            ("deadbeat without the camera model, linear stage, 500 Hz", r13n),
        ],
    )
    m13, m14 = metrics(r13), metrics(r14)
    return (
        fig13_settling(m13),
        fig13_delay(),
        fig13_overshoot(m13),
        fig14(m14),
        linear_steady_state(m13, m14),
        linear_no_camera(metrics(r13n)),
        linear_no_camera_integrator(),
    )
