"""The paper's "totally unstable" claims at 500 Hz and their causes: the simplified camera
model under each reading of omega_n T, saturation, the stated ~1 ms delay."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

from vs_control.servo import ServoSettings

from . import claim
from .claim import Claim, rotational_parameters
from .figures import plot_runs
from .rigs import (
    DEADBEAT_500,
    FIG10,
    FIG11,
    FIG12,
    FIG12_NO_CAMERA,
    LIMITS_500,
    STATED_DELAY,
    fmt_steps,
    metrics,
    radius,
    rotational,
    servo,
    settled,
)

SATURATIONS = (20.0, 5.0, 2.0, 1.0)  # units: deadbeat500's drive saturations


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
        "deadbeat's 0.36 T delay margin in the README)"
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


def deadbeat500(out: Path) -> Claim:
    """Eq. (3)'s deadbeat at 500 Hz behind a drive saturation; draws deadbeat500.png."""
    rows, runs = [], []
    for limit in SATURATIONS:
        r = servo(rotational(500.0, (f"saturation:limit={limit}",)), DEADBEAT_500)
        rows.append((limit, settled(metrics(r), 0.3)))
        runs.append((f"deadbeat at 500 Hz, rotational rig, drive saturated at {limit:g}", r))
    plot_runs(out / "deadbeat500.png", runs[1:3])
    unstable_below = [lim for lim, ok in rows if not ok]
    return Claim(
        "deadbeat500",
        "Deadbeat at 500 Hz is unstable with the rotational motor, due to saturation.",
        "unstable (saturation)",
        "with a drive saturation of "
        + ", ".join(f"{lim:g}: {'settles' if ok else 'does not settle'}" for lim, ok in rows)
        + " (10 px steps)",
        bool(unstable_below),
        "linear deadbeat at 500 Hz is stable; with its large commands (tens of units for a "
        "10 px step in 3 frames) and an integrator, saturation makes it wind up"
        + (
            f": unstable for limits <= {max(unstable_below):g}"
            if unstable_below
            else ": not reproduced at these limits"
        )
        + ". A second cause the paper states: its ~1 ms internal delay alone makes this deadbeat "
        f"unstable (radius {radius(DEADBEAT_500, STATED_DELAY):.3f}, see 'stated_delay'); the "
        "data cannot tell which of the two (or both) acted",
        rotational_parameters(
            {"saturation": ", ".join(f"{lim:g}" for lim in SATURATIONS) + " units"}
        ),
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
