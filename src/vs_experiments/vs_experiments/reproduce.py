"""`vs reproduce --out DIR`: the paper's experiments in the simulator, and its claims checked.

The rigs carry the physical effects of the paper's test beds (vs_experiments.reproduction.rigs):
- rotational: USR30-like ultrasonic motor with a dead zone (0.05, the "minimum speed" of the
  paper's Section III) and the 500-pulse encoder (x4: 2000 counts per revolution);
- linear: M-661-like stage without encoder and with a direction-dependent gain (1.3 times the
  design gain moving forward, the design gain backward), no dead zone.
Both: K_M = 1 (rad or mm)/s per unit, K_I = 100 px per unit, 256 x 256 images, marker blur and read
noise, exposure over the whole frame. Every run is the offline equivalent of the lockstep graph
(vs_experiments.offline): rendered images, the centroid tracker, the control laws, the actuator's
safety logic.

Writes DIR/fig6.png, fig10_11.png, fig12.png, deadbeat500.png, fig13_14.png, claims.json and
claims.md.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from .reproduction import camera, equations, hardware, identification, linear, rotational, table
from .reproduction.claim import Claim
from .reproduction.rigs import PAPER_MAX_FRAME_RATE, metrics

__all__ = ["SECTIONS", "Section", "claims", "metrics", "reproduce"]


@dataclass(frozen=True)
class Section:
    """A progress line and the claims computed under it, in table order."""

    title: str
    run: Callable[[Path, bool], tuple[Claim, ...]]


EQUATIONS = (
    camera.eq1,
    camera.centroid_2d,
    equations.eq2,
    camera.att20,
    camera.attenuation_speed,
    equations.eq3,
    equations.eq3_ramp_error,
    equations.pole_zero_compensation,
    equations.eq4,
    equations.deadbeat_samples,
    camera.half_frame_delay,
    camera.delay_correction,
    equations.deadbeat_fastest,
)
SECTIONS = (
    Section(
        "equations (1) and (2) from the exposure integral and the ZOH",
        lambda out, quick: tuple(f() for f in EQUATIONS),
    ),
    Section(
        "Fig. 6: identification at 100 and 200 frames/s (rendered images, tracker, encoder loop)",
        lambda out, quick: (identification.fig6(out, quick),),
    ),
    Section(
        "the identification procedure: other P gains and amplitudes",
        lambda out, quick: (identification.ident_independent(quick),),
    ),
    Section(
        "Fig. 10 and 11: deadbeat at 100 Hz on the rotational rig, with and without camera model",
        lambda out, quick: rotational.fig10_11(out),
    ),
    Section(
        "Fig. 12: RST (N = 10, integrator) at 500 Hz on the rotational rig; deadbeat at 500 Hz",
        lambda out, quick: rotational.fig12_500(out),
    ),
    Section(
        "Fig. 13 and 14: linear stage at 500 Hz, deadbeat and RST without integrator",
        lambda out, quick: linear.fig13_14(out),
    ),
    Section(
        f"the paper's hardware figures: the loop at {PAPER_MAX_FRAME_RATE:g} frames/s",
        lambda out, quick: (hardware.hardware(),),
    ),
)
FIGURES = ("fig6.png", "fig10_11.png", "fig12.png", "deadbeat500.png", "fig13_14.png")


def claims(out: Path, quick: bool = False, say: Callable[[str], None] = print) -> list[Claim]:
    """Every section in order (figures written to `out`), each announced through `say`."""
    t0 = time.monotonic()
    rows: list[Claim] = []
    for section in SECTIONS:
        say(f"[{time.monotonic() - t0:5.1f} s] {section.title}")
        rows.extend(section.run(out, quick))
    return rows


def reproduce(
    out: Path, quick: bool = False, say: Callable[[str], None] = print
) -> list[dict[str, object]]:
    """Run everything, write the figures and the claims table; returns the claims."""
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    rows = claims(out, quick, say)
    table.write(out, rows)
    say(
        f"[{time.monotonic() - t0:5.1f} s] wrote {out}/claims.json, claims.md, "
        + ", ".join(FIGURES)
    )
    return [c.as_dict() for c in rows]
