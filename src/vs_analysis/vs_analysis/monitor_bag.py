"""`vs analyze monitor BAG --model M --json OUT [--report DIR]`: the model-health monitor
(vs_analysis.monitor) replayed on a recorded servo run.

Any bag with the centroid, the encoder and the command (compare's topic roles) will do; the
excited lines are those the controller announced on control/excitation when the bag holds
them, else found from the reference recorded on control/reference_active (its spectrum,
multisine.find_layout), unless given. Times are seconds from the first frame.
"""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from vs_bags.reader import BagError, read_series, read_text
from vs_model.errors import ModelError
from vs_model.loop import LoopModel
from vs_model.modelfile import load

from .compare import TOPICS, at_frames
from .frequency import AnalysisError, Grid, stamp_rate
from .monitor import (
    DEFAULT_WINDOW_S,
    ExcitedLines,
    MonitorReplay,
    ServoSeries,
    WindowVerdict,
    monitor,
)
from .report import pyplot

REFERENCE_TOPIC = "/control/reference_active"
EXCITATION_TOPIC = "/control/excitation"


def read_servo(bag: str | Path, topics: dict[str, str] | None = None) -> ServoSeries:
    """The centroid, encoder, command and (when recorded) reference of a bag on the frame
    grid of the centroid's stamps; a topic at another rate is taken at each frame's instant
    (compare.at_frames)."""
    t = {**TOPICS, "reference": REFERENCE_TOPIC, **(topics or {})}
    wanted = {
        t["centroid"]: "point.x",
        t["encoder"]: "position[0]",
        t["command"]: "velocity[0]",
        t["reference"]: "point.x",
    }
    data = read_series(bag, wanted)
    for role in ("centroid", "encoder", "command"):
        if len(data[t[role]]) == 0:
            raise BagError(f"the bag has no {t[role]} messages (the {role}): record it")
    cam = data[t["centroid"]]
    grid = Grid.from_stamps(cam.stamp)
    n = int(np.round(cam.stamp.max() * grid.fs)) - grid.k0 + 1
    placed = {}
    for role, interpolate in (
        ("centroid", True),
        ("encoder", True),
        ("command", False),
        ("reference", False),
    ):
        s = data[t[role]]
        if len(s) == 0:
            continue
        if role != "centroid" and abs(stamp_rate(s.stamp) / grid.fs - 1.0) >= 0.01:
            s = at_frames(s, cam.stamp, interpolate)
        placed[role] = grid.place(s.stamp, s.value, n)
    return ServoSeries(
        grid.fs,
        placed["centroid"],
        placed["encoder"],
        placed["command"],
        placed.get("reference"),
        grid.k0 / grid.fs,
    )


def recorded_lines(bag: str | Path, s: ServoSeries) -> ExcitedLines | None:
    """The excitation the controller announced on control/excitation, when the bag holds it:
    its lines, and its frame 0 on the series' grid (None otherwise)."""
    texts = read_text(bag, EXCITATION_TOPIC)
    if not texts:
        return None
    meta = json.loads(texts[-1])
    start = int(round((float(meta["start_stamp"]) - s.t0) * s.fs))
    return replace(ExcitedLines.from_metadata(meta), start=start)


def monitor_bag(
    bag: str | Path,
    model: LoopModel,
    window_s: float = DEFAULT_WINDOW_S,
    hop_s: float | None = None,
    lines: ExcitedLines | None = None,
    topics: dict[str, str] | None = None,
) -> MonitorReplay:
    """The monitor's verdict on every window of a recorded servo run (vs_analysis.monitor);
    the lines those the bag records on control/excitation, else found from the reference."""
    s = read_servo(bag, topics)
    return monitor(s, model, window_s, hop_s, lines or recorded_lines(bag, s))


def draw(replay: MonitorReplay, path: Path) -> None:
    """The error over time (draw_health) as a figure."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 3.5))
    draw_health(ax, replay)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def draw_health(ax: Any, replay: MonitorReplay) -> None:
    """Each window's noise ratio at its end (log scale), the fits threshold, a mark where
    the verdict flips and one where an effect is first named."""
    w = replay.windows
    end = np.array([v.end_s for v in w])
    ratio = np.array([max(v.noise_ratio, 1e-3) for v in w])
    fits = np.array([v.fits for v in w], bool)
    ax.semilogy(end, ratio, "-", color="0.6", lw=1)
    ax.semilogy(end[fits], ratio[fits], "o", color="tab:green", ms=4, label="fits")
    ax.semilogy(end[~fits], ratio[~fits], "o", color="tab:red", ms=4, label="does not fit")
    top = 1.0
    if w:
        ax.semilogy(end, [v.threshold for v in w], "--", color="k", lw=1, label="fits below")
        top = 4.0 * max(float(ratio.max()), w[0].threshold)
        ax.set_ylim(top=top)
    named_before: str | None = None
    for a, b in zip(w, w[1:]):
        text = None
        if a.fits != b.fits:
            ax.axvline(b.end_s, color="tab:orange", lw=1.5)
            text = "fits again" if b.fits else "no longer fits"
        if b.effect is not None and b.effect != named_before:
            ax.axvline(b.end_s, color="tab:purple", lw=1.0, ls=":")
            text = f"{b.effect} {_params(b.params)}"
        named_before = b.effect if b.effect is not None else named_before
        if text is not None:
            ax.annotate(
                text,
                (b.end_s, top),
                xytext=(4, -4 - 12 * (b.effect is not None and not a.fits)),
                textcoords="offset points",
                fontsize=8,
                va="top",
                ha="left",
            )
    ax.set_xlabel("window end, s from the first frame")
    ax.set_ylabel("noise ratio (1: noise)")
    ax.set_title(f"model health: windows of {replay.window_s:g} s every {replay.hop_s:g} s")
    ax.legend(fontsize=8, loc="center left")


def _params(params: dict[str, float] | None) -> str:
    return ", ".join(f"{k}={v:.3g}" for k, v in (params or {}).items())


def main_monitor(
    bag: str | Path,
    model_spec: str | LoopModel,
    json_out: str | None,
    report_dir: str | Path | None = None,
    window_s: float = DEFAULT_WINDOW_S,
    hop_s: float | None = None,
) -> int:
    """`vs analyze monitor`: prints a line a window, writes the JSON (`-`: stdout) and, with
    `report_dir`, `monitor.png` there. 0 when done, 2 for bad input (one line on stderr)."""
    try:
        series = read_servo(bag)
        model = (
            model_spec.with_frame_rate(series.fs)
            if isinstance(model_spec, LoopModel)
            else load(model_spec, series.fs)
        )

        def say(v: WindowVerdict) -> None:
            if json_out != "-":
                print(_line(v), flush=True)

        replay = monitor(series, model, window_s, hop_s, progress=say)
    except (AnalysisError, BagError, ModelError, OSError) as exc:
        print(f"vs: error: {exc}", file=sys.stderr)
        return 2
    text = json.dumps(replay.to_json(), indent=2)
    if json_out == "-":
        print(text)
    elif json_out:
        Path(json_out).write_text(text + "\n")
    if report_dir is not None:
        out = Path(report_dir)
        out.mkdir(parents=True, exist_ok=True)
        draw(replay, out / "monitor.png")
    return 0


def _line(v: WindowVerdict) -> str:
    """One window's verdict in words."""
    head = f"{v.start_s:8.2f} {v.end_s:8.2f} s  noise ratio {v.noise_ratio:8.3g}"
    if v.fits:
        return f"{head}  fits"
    if v.effect is None:
        return f"{head}  does not fit" + (f" ({v.note})" if v.note else "")
    return f"{head}  does not fit: {v.effect} {_params(v.params)}".rstrip()
