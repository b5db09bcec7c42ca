"""The paper's "totally unstable" claims at 500 Hz and their causes: the simplified camera
model under each reading of omega_n T, saturation, the stated ~1 ms delay."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from vs_control.loop_simulation import closed_loop_response
from vs_control.servo import ServoSettings, build_controller

from ..offline import ServoRun, simulate_servo
from . import claim
from .claim import Claim, rotational_parameters
from .equations import peak_command
from .figures import plot_runs
from .rigs import (
    DEADBEAT_500,
    DURATION,
    FIG10,
    FIG11,
    FIG12,
    FIG12_NO_CAMERA,
    HOLD,
    LIMITS_500,
    STATED_DELAY,
    STEPS,
    fmt_steps,
    metrics,
    radius,
    rotational,
    servo,
    settled,
    settling,
    true_plant,
)

SATURATIONS = (20.0, 5.0, 2.0, 1.0)  # units: deadbeat500's drive saturations
RESPONSE_RATES = (100.0, 500.0)  # frames/s: response_time_T


def rst_no_camera(m12n: list[dict]) -> Claim:
    """The RST designed without the camera model (N = 10 samples) on the rig."""
    rad12n = radius(FIG12_NO_CAMERA)
    sweep = [
        (n, radius(replace(FIG12_NO_CAMERA, natural_period=n))) for n in (10.0, 5.0, 3.0, 2.0, 1.0)
    ]
    unstable_n = [n for n, r in sweep if r > 1.0]
    why = (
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
        "deadbeat's 0.36 T delay margin in docs/paper.md)"
    )
    return Claim(
        "rst_no_camera",
        "RST designed with the simplified camera model is totally unstable.",
        "unstable",
        f"design pole radius on the real plant {rad12n:.4f}; {fmt_steps(m12n)}",
        rad12n > 1.0 and not settled(m12n, 0.5),
        why,
        rotational_parameters({"command limit": f"{LIMITS_500.command_limit:g} units"}),
    )


def literal_radius(wn_t: float) -> float:
    """The no-camera RST's largest pole radius on the real plant at omega_n T = wn_t."""
    return radius(replace(FIG12_NO_CAMERA, natural_period=1.0 / wn_t))


def rst_no_camera_literal() -> Claim:
    """The same with omega_n T read literally, and where it turns unstable."""
    lit = [(w, literal_radius(w)) for w in (1.0, 2.0, 5.0, 10.0)]
    w_lo, w_hi = 1.0, 2.0  # the omega_n T where the radius crosses 1 (bisection)
    for _ in range(40):
        mid = 0.5 * (w_lo + w_hi)
        if literal_radius(mid) > 1:
            w_hi = mid
        else:
            w_lo = mid
    return Claim(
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
        claim.design(FIG12),
    )


def rst_period_2pi() -> Claim:
    """The third reading: natural period 2 pi / omega_n = 10 T."""
    wn_t = 2 * math.pi / 10.0
    s = replace(FIG12, natural_period=1.0 / wn_t)
    y = closed_loop_response(build_controller(s), true_plant(s).plant(), 200)
    n = int(np.flatnonzero(np.abs(y - 1.0) > 0.02)[-1]) + 1
    m = metrics(servo(rotational(FIG12.frame_rate), s))
    rad = radius(replace(FIG12_NO_CAMERA, natural_period=1.0 / wn_t))
    return Claim(
        "rst_period_2pi",
        "Fig. 12 settles in about 0.1 s and the RST without the camera model is unstable "
        "(the natural period read as 2 pi / omega_n = 10 T).",
        "about 0.1 s; unstable without the camera model",
        f"omega_n T = 2 pi / 10 = {wn_t:.3f}: the linear loop settles (2 %) in {n} samples "
        f"({n * 1e3 / FIG12.frame_rate:.0f} ms, overshoot {100 * (y.max() - 1):.1f} %); Fig. 12's "
        f"run {fmt_steps(m)}; designed without the camera, pole radius {rad:.3f} on the real "
        "plant",
        settled(m, 0.15)
        and min(math.inf if r["settling_s"] is None else r["settling_s"] for r in m) > 0.05
        and rad > 1.0,
        "a third reading, beside 'rst_no_camera' (N = 1/(omega_n T) = 10 samples) and "
        "'rst_no_camera_literal' (omega_n = 10/T): 'higher is slower' holds (a longer period), "
        "but Fig. 12 settles five times faster than the paper's 0.1 s and the RST without "
        "the camera model is stable. It makes neither claim hold",
        claim.design(FIG12),
    )


def omega_n_t() -> Claim:
    """omega_n T = 10 read literally against 'higher is slower'."""
    wn_literal = 10.0 * FIG12.frame_rate  # omega_n T = 10 literally
    rad_lit = radius(replace(FIG12, natural_period=1.0 / 10.0))
    return Claim(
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
        claim.design(FIG12),
    )


def saturated(limit: float, anti_windup: bool, held: bool = False) -> ServoRun:
    """Eq. (3)'s deadbeat at 500 Hz on the rotational rig with its drive saturated at `limit`:
    the two steps, or one +10 px step held HOLD[0] s; with anti-windup the law bounds its
    command to the limit and remembers the bounded one (ControlLaw's `limit`)."""
    rig = rotational(500.0, (f"saturation:limit={limit}",))
    steps, duration = ([0.2, 10.0], HOLD[0]) if held else (STEPS, DURATION)
    limit_law = limit if anti_windup else math.inf
    return simulate_servo(rig, DEADBEAT_500, steps, duration, command_limit=limit_law)


def _slowest(rows: list[dict]) -> float | None:
    """The slowest step's settling time (s), None if one does not settle."""
    times = [r["settling_s"] for r in rows]
    return None if None in times else max(times)


def _settles(t: float | None) -> str:
    return "does not settle" if t is None else f"settles in {t:.3f} s"


def deadbeat500(out: Path) -> Claim:
    """Eq. (3)'s deadbeat at 500 Hz behind a drive saturation, without and with anti-windup;
    draws deadbeat500.png."""
    plain = {lim: saturated(lim, False) for lim in SATURATIONS}
    guarded = {lim: saturated(lim, True) for lim in SATURATIONS}
    ok = {lim: settled(metrics(r), 0.3) for lim, r in plain.items()}
    held = {lim: _slowest(metrics(saturated(lim, False, True))) for lim, v in ok.items() if not v}
    plot_runs(
        out / "deadbeat500.png",
        [
            (f"deadbeat at 500 Hz, drive saturated at {lim:g}", plain[lim])
            for lim in SATURATIONS[1:3]
        ]
        + [(f"the same at {SATURATIONS[2]:g}, with anti-windup", guarded[SATURATIONS[2]])],
    )
    unstable_below = [lim for lim, v in ok.items() if not v]
    k, peak = true_plant(DEADBEAT_500).loop_gain, peak_command(DEADBEAT_500)
    return Claim(
        "deadbeat500",
        "Deadbeat at 500 Hz is unstable with the rotational motor, due to saturation.",
        "unstable (saturation)",
        "10 px steps 0.5 s apart, without anti-windup (the drive clips, the law remembers "
        "what it computed), with a drive saturation of "
        + ", ".join(f"{lim:g}: {_settles(_slowest(metrics(r)))}" for lim, r in plain.items())
        + "; one step held "
        + f"{HOLD[0]:g} s: "
        + ", ".join(f"{_settles(t)} at {lim:g}" for lim, t in held.items())
        + ". With anti-windup (the law's memory holds the saturated command): "
        + ", ".join(f"{lim:g}: {_settles(_slowest(metrics(r)))}" for lim, r in guarded.items())
        + f". Peak command of the linear loop for a 10 px step: {peak:.1f} units (K = {k:.2g})",
        bool(unstable_below),
        "windup, not divergence: linear deadbeat at 500 Hz is stable, but a 10 px step asks "
        f"for {peak:.0f} units (2.5 e/K) and the clipped drive leaves the integrator and the "
        "law's memory wound up"
        + (
            f": for limits <= {max(unstable_below):g} the oscillation outlasts the 0.5 s "
            "between the steps and decays only when the step is held"
            if unstable_below
            else ": not reproduced at these limits"
        )
        + ". The paper's 'unstable due to saturation' matches this law without anti-windup "
        "(eq. 3 recurses on its own U[k-1], U[k-2]); with it the loop settles at every "
        "limit, as fast as the saturated speed allows. A second cause the paper states: its "
        "~1 ms internal delay alone makes this deadbeat unstable (radius "
        f"{radius(DEADBEAT_500, STATED_DELAY):.3f}, see 'stated_delay'); the data cannot tell "
        "which of the two (or both) acted",
        rotational_parameters(
            {
                "saturation": ", ".join(f"{lim:g}" for lim in SATURATIONS) + " units",
                "anti-windup": "none (the rig's drive clips), or the law's command limit",
            }
        ),
    )


def response_time_t() -> Claim:
    """Deadbeat's response time and commands against the frame period."""
    rows = []
    for fs in RESPONSE_RATES:
        s = replace(DEADBEAT_500, frame_rate=fs)
        n = settling(s)
        rows.append((fs, n, n * 1e3 / fs, peak_command(s), true_plant(s).loop_gain))
    ratio = rows[-1][3] / rows[0][3]
    return Claim(
        "response_time_T",
        "The response time of the deadbeat controller decreases with the sampling period T "
        "(hence the saturation at 500 Hz).",
        "faster at a shorter T",
        "eq. (3) derived, a 10 px step on the linear loop: "
        + "; ".join(
            f"{fs:g} Hz: {n} samples = {ms:.0f} ms, peak command {pk:.1f} (K = {k:.2g})"
            for fs, n, ms, pk, k in rows
        )
        + f"; commands {ratio:.1f} times larger at {rows[-1][0]:g} Hz",
        rows[-1][2] < rows[0][2] and ratio > 1.0,
        "deadbeat settles in a fixed number of samples (3 for the ramp target), so its "
        "response time is 3 T; the same error is removed in a fifth of the time, so with K = "
        "K_M K_I T the command, 2.5 e/K at its peak, is five times larger: the 'saturation "
        "issues' of 'deadbeat500'",
        {**claim.design(DEADBEAT_500), "step": "10 px"},
    )


DELAY_CASES = (
    ("deadbeat, 500 Hz (eq. 3 derived)", DEADBEAT_500),
    ("deadbeat without camera, 100 Hz (eq. 4, Fig. 11)", FIG11),
    ("RST N = 10 without camera, 500 Hz", FIG12_NO_CAMERA),
    (
        "step deadbeat without camera, 500 Hz (linear stage)",
        ServoSettings("deadbeat", "paper-no-camera", 500.0, reference="step"),
    ),
    ("deadbeat with camera, 100 Hz (Fig. 10)", FIG10),
)


def stated_delay() -> Claim:
    """The paper's ~1 ms as a compute delay in each design's loop."""
    delayed = [(name, radius(st), radius(st, STATED_DELAY)) for name, st in DELAY_CASES]
    return Claim(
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
        {**claim.design(FIG10), "delay": f"{STATED_DELAY * 1e3:g} ms as a compute delay"},
    )
