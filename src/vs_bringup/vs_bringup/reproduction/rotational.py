"""Section IV-C-1: the rotational motor, deadbeat at 100 Hz (Fig. 10, 11) and the RST at 500 Hz
(Fig. 12), with the integrator's limit cycle."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from ..offline import ServoRun
from .claim import Claim, hunt_parameters, rotational_parameters
from .equations import eq4_radius
from .figures import plot_runs
from .instability import deadbeat500, omega_n_t, rst_no_camera, rst_no_camera_literal, stated_delay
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
    fmt_steps,
    hunting,
    metrics,
    rotational,
    servo,
    settled,
)

RST_TARGETS = (1.0, 3.0, 10.0)  # N, samples: rst_limit_cycle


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


def limit_cycle() -> Claim:
    """The integrator's hunting without the threshold, rest with it."""
    hunt = hunting(100.0, replace(FIG10, threshold=0.0))
    rest = hunting(100.0, FIG10)
    return Claim(
        "limit_cycle",
        "The integrator yields a limit cycle (the output oscillates around the desired "
        "value); a threshold on the integrator avoids it.",
        "limit cycle without the threshold, none with it",
        f"Fig. 10's deadbeat, dead zone {LIMIT_CYCLE_DEAD_ZONE}: without a threshold the arm "
        f"reverses {hunt[0]:.1f} times/s and travels {hunt[1]:.2f} px in the last "
        f"{HOLD[1]:g} s of the hold; with the {FIG10.threshold:g} px threshold {rest[0]:.1f} "
        f"times/s, {rest[1]:.2f} px",
        hunt[0] > 0.0 and hunt[1] > 0.05 and rest == (0.0, 0.0),
        "the integrator winds the command up until it crosses the dead zone; the arm jumps "
        "past the target and the integrator winds back (hunting). Inside the threshold "
        "the integrator stops and the dead zone holds the arm still, off the target by "
        "less than the threshold",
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
    return fig10(m10), fig10_threshold(m10), limit_cycle(), fig11(r11, metrics(r11))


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
    """The RST's hunting at N = 1, 3, 10."""
    hunt = [(n, *hunting(500.0, replace(FIG12, natural_period=n))) for n in RST_TARGETS]
    return Claim(
        "rst_limit_cycle",
        "With the RST the loop can be slowed down until the limit cycle vanishes, at "
        "omega_n T = 10.",
        "no limit cycle at omega_n T = 10",
        f"RST with an integrator at 500 Hz, dead zone {LIMIT_CYCLE_DEAD_ZONE}, arm "
        f"reversals and travel in the last {HOLD[1]:g} s: "
        + "; ".join(f"N = {n:g}: {r:.1f}/s, {t:.2f} px" for n, r, t in hunt),
        hunt[0][1] > 1.0 and hunt[-1][1] == 0.0,
        "a slower target gives the integrator a smaller gain: it winds the command across "
        "the dead zone slowly enough for the arm to creep onto the target instead of "
        "jumping past it; N = 10 samples (the reading adopted) is the first without reversals",
        hunt_parameters(
            {"targets": "N = " + ", ".join(f"{n:g}" for n in RST_TARGETS) + " samples"}
        ),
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
        rst_limit_cycle(),
        rst_no_camera(m12n),
        rst_no_camera_literal(),
        omega_n_t(),
        deadbeat500(out),
        stated_delay(),
    )
