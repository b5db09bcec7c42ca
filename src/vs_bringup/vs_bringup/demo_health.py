"""The demo's model-health part (vs_experiments.model_health): the monitor flags the halved
exposure, names it, and a law redesigned on the offered model follows its design again."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from vs_analysis.monitor_bag import draw_health
from vs_analysis.report import pyplot
from vs_control.servo import build_controller
from vs_experiments import model_health as mh


def run_health(out: Path) -> dict[str, Any]:
    """Run the case, print its figures, draw model_health.png; returns its summary."""
    case = mh.exposure_halving()
    flagged = next(w for w in case.replay.windows if not w.fits)
    fraction = (case.named.params or {}).get("fraction", float("nan"))
    print(
        f"exposure 1.0 -> 0.5 at {mh.CHANGE_S:g} s: flagged by the window ending"
        f" {flagged.end_s:g} s ({flagged.end_s - mh.CHANGE_S:.1f} s after), named by the window"
        f" ending {case.named.end_s:g} s: {case.named.effect}, fraction {fraction:.3f}"
    )
    print(
        f"step at {mh.STEP_S:g} s, distance from the law's own design: kept"
        f" {case.kept_off_design:.2f} px, redesigned on the offer {case.redesigned_off_design:.2f}"
        f" px (of a {mh.STEP_PX:g} px step)"
    )
    _draw(case, out / "model_health.png")
    return {
        "change_s": mh.CHANGE_S,
        "flagged_end_s": flagged.end_s,
        "named_end_s": case.named.end_s,
        "named": case.named.to_json(),
        "kept_off_design_px": case.kept_off_design,
        "redesigned_off_design_px": case.redesigned_off_design,
    }


def _draw(case: mh.ModelHealthCase, path: Path) -> None:
    plt = pyplot()
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6.5))
    draw_health(top, case.replay)
    top.axvline(mh.CHANGE_S, color="k", lw=1.0, ls="-.")
    top.annotate(
        "exposure halves",
        (mh.CHANGE_S, 0.05),
        xytext=(-4, 0),
        textcoords="offset points",
        fontsize=8,
        ha="right",
        xycoords=("data", "axes fraction"),
    )
    t = (np.arange(101) - 1) / mh.FS * 1e3
    for label, run, law, colour in (
        (
            "kept (designed for the whole frame)",
            case.kept,
            build_controller(mh.SETTINGS),
            "tab:red",
        ),
        (
            "redesigned on the offer",
            case.redesigned,
            build_controller(mh.SETTINGS, case.offered),
            "tab:blue",
        ),
    ):
        y, predicted = mh.design_response(run, law)
        bottom.plot(t, y - y[0], "-", color=colour, lw=1.5, label=f"{label}: measured")
        bottom.plot(t, predicted - y[0], "--", color=colour, lw=1, label=f"{label}: its design")
    bottom.set_xlim(-5, 100)
    bottom.set_xlabel(f"ms after the step at {mh.STEP_S:g} s (exposure halved)")
    bottom.set_ylabel("centroid, px from before the step")
    bottom.set_title("the next step: each law against its own design")
    bottom.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
