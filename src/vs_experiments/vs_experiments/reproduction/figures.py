"""The figures of `vs reproduce`: servo runs (whole run and each step zoomed) and Fig. 6's Bode."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vs_analysis.report import finish_bode, pyplot
from vs_model.modelfile import builtin

from ..offline import ServoRun
from .rigs import STEPS


def plot_runs(path: Path, runs: list[tuple[str, ServoRun]]) -> None:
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


def plot_fig6(path: Path, measured: dict[float, tuple[np.ndarray, np.ndarray]]) -> None:
    """Fig. 6: eq. (1) and the measured camera response (frequencies, h) at each frame rate."""
    plt = pyplot()
    fig, (ag, ap) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for (fs, (f, h)), color in zip(measured.items(), ("C0", "C1")):
        fd = np.linspace(0.2, fs / 2 * 0.999, 300)
        g, p = builtin("paper", fs).camera().bode(fd)
        ag.plot(fd, g, "-", color=color, label=f"eq. (1), {fs:g} frames/s")
        ap.plot(fd, p, "-", color=color)
        ag.plot(f, 20 * np.log10(np.abs(h)), "x", color=color, label=f"measured, {fs:g}")
        ap.plot(f, np.degrees(np.angle(h)), "x", color=color)
    ag.set_ylim(-6.0, 0.5)  # the measured range; eq. (1) falls to -inf at Nyquist
    title = "Fig. 6: camera Bode (encoder -> centroid), simulated rotational rig"
    finish_bode(fig, ag, ap, title, path)
