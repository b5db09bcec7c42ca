"""`vs analyze compare`: a recorded identification against a model, for both paths.

camera: encoder (rad) -> centroid (px), divided by K_I; motor: command -> encoder (rad).
The model's responses come from vs_analysis.predict (exact for linear models, simulated from
the measured input for static nonlinearities). K_I and K_M are calibrated at the lowest
excited frequency (the measured gain there over the
model's) unless `fixed_gains`, so the comparison is about the shape of the response. The error
of a path is the rms over its points of |H_measured / H_model - 1| (0.1 = 10 % off in gain or
about 6 deg in phase).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from vs_bags.reader import BagError, Series, read_series, read_text
from vs_model.loop import LoopModel

from . import multisine
from .frequency import AnalysisError, Grid, Point, Segment, response, segments, stamp_rate
from .predict import predict

# compare's result: the JSON document `vs analyze compare --json` writes
Comparison = dict[str, Any]

TOPICS = {
    "encoder": "/actuator/encoder",
    "centroid": "/tracker/centroid",
    "command": "/control/command",
    "reference": "/ident/reference",
    "plan": "/ident/plan",
}


@dataclass
class Measurement:
    """Both paths' measured points, the frame rate and the drops."""

    fs: float
    drops: int
    camera: list[Point]
    motor: list[Point]
    excitation: str
    encoder: np.ndarray  # rad, on the frame grid (NaN where missing)
    centroid: np.ndarray  # px
    command: np.ndarray
    segments: list[Segment]
    warnings: list[str] = field(default_factory=list)
    nonlinearity: dict[str, dict[str, object]] = field(default_factory=dict)  # multisine
    layout: multisine.Layout | None = None  # a multisine's: the segments are its realisations
    bla: dict[str, multisine.PathBLA] = field(default_factory=dict)  # a multisine's, per path


def measure(
    bag: str | Path, topics: dict[str, str] | None = None, centroid: Series | None = None
) -> Measurement:
    """Frequency responses of the camera and motor paths recorded in a bag; `centroid`, when
    given, replaces the bag's centroid topic (e.g. its images tracked offline)."""
    t = {**TOPICS, **(topics or {})}
    wanted = {
        t["encoder"]: "position[0]",
        t["command"]: "velocity[0]",
        t["reference"]: "position[0]",
    }
    if centroid is None:
        wanted[t["centroid"]] = "point.x"
    data = read_series(bag, wanted)
    if centroid is not None:
        data[t["centroid"]] = centroid
    for role in ("encoder", "centroid", "command"):
        if len(data[t[role]]) == 0:
            raise BagError(
                f"the bag has no {t[role]} messages (the {role}); record it, or "
                f"name the topic with --{role}-topic"
            )
    warnings = []
    cam = data[t["centroid"]]
    for role, interpolate in (("encoder", True), ("command", False), ("reference", True)):
        s = data[t[role]]
        if len(s) >= 10 and len(cam) >= 10 and not _same_rate(s.stamp, cam.stamp):
            warnings.append(
                f"{t[role]} runs at {stamp_rate(s.stamp):.6g} Hz, the camera at"
                f" {stamp_rate(cam.stamp):.6g} frames/s: {role} taken at each frame's instant"
                + (" (linear between its samples)" if interpolate else " (its latest value)")
            )
            data[t[role]] = at_frames(s, cam.stamp, interpolate)
    counts = {role: len(data[t[role]]) for role in ("encoder", "centroid", "command")}
    if len(set(counts.values())) > 1:
        warnings.append(
            "topics have different lengths ("
            + ", ".join(f"{r} {n}" for r, n in counts.items())
            + "): only frames present on all are used"
        )
    lost = int(np.count_nonzero(~np.isfinite(data[t["centroid"]].value)))
    if lost:
        warnings.append(
            f"{lost} centroids are NaN (marker lost): those frames are left out; check the "
            "marker's contrast and the tracker threshold if there are many"
        )
    enc = data[t["encoder"]]
    grid = Grid.from_stamps(enc.stamp)
    n = int(np.round(enc.stamp.max() * grid.fs)) - grid.k0 + 1
    e = grid.place(enc.stamp, enc.value, n)
    c = grid.place(data[t["centroid"]].stamp, data[t["centroid"]].value, n)
    u = grid.place(data[t["command"]].stamp, data[t["command"]].value, n)
    ref = data[t["reference"]]
    if len(ref):
        excitation, x = t["reference"], grid.place(ref.stamp, ref.value, n)
    else:
        excitation, x = t["encoder"], e
    layout = (
        multisine_layout(bag, t["plan"], grid.place(ref.stamp, ref.value, n)) if len(ref) else None
    )
    if layout is not None:
        camera, motor = (multisine.bla(a, b, layout, grid.fs) for a, b in ((e, c), (u, e)))
        span = layout.periods * layout.period
        return Measurement(
            grid.fs,
            grid.drops,
            multisine.points(camera, layout),
            multisine.points(motor, layout),
            "multisine",
            e,
            c,
            u,
            [Segment(grid.fs / layout.period, (s, s + span)) for s in layout.starts],
            warnings,
            {"camera": camera.nonlinearity(), "motor": motor.nonlinearity()},
            layout,
            {"camera": camera, "motor": motor},
        )
    segs = segments(x, grid.fs)
    return Measurement(
        grid.fs,
        grid.drops,
        response(e, c, segs, grid.fs),
        response(u, e, segs, grid.fs),
        excitation,
        e,
        c,
        u,
        segs,
        warnings,
    )


def multisine_layout(
    bag: str | Path, plan_topic: str, reference: np.ndarray
) -> multisine.Layout | None:
    """The multisine layout of a recording: from the plan the bag records (this project's
    ident/plan), else found from the recorded reference (frames from its first); None when
    the excitation is no multisine (a stepped sine's frequency changes, so no lag repeats
    over most of the record)."""
    finite = np.nonzero(np.isfinite(reference))[0]
    if finite.size == 0:
        return None
    first, last = int(finite[0]), int(finite[-1]) + 1
    texts = read_text(bag, plan_topic)
    plan = json.loads(texts[-1]) if texts else {}
    if plan.get("signal") == "multisine":
        layout = multisine.Layout.from_metadata(plan)
    elif plan.get("signal") == "stepped_sine" or finite.size < last - first:
        return None  # said so, or frames missing inside: the stepped sine's segmentation
    else:
        try:
            layout = multisine.find_layout(reference[first:last])
        except AnalysisError:
            return None
    return replace(layout, starts=tuple(s + first for s in layout.starts))


def _same_rate(a: np.ndarray, b: np.ndarray) -> bool:
    return abs(stamp_rate(a) / stamp_rate(b) - 1.0) < 0.01


def at_frames(s: Series, frames: np.ndarray, interpolate: bool) -> Series:
    """A topic recorded at its own rate, at the camera's frame instants: linear between the
    samples around each instant (a position), or the latest sample at or before it (a
    command held until the next). NaN where the samples around an instant are more than two
    of the topic's periods apart (a gap) or there are none."""
    ok = np.isfinite(s.value)
    t, v = s.stamp[ok], s.value[ok]
    period = 1.0 / stamp_rate(s.stamp)
    i = np.searchsorted(t, frames + 1e-9, side="right")  # t[i-1] <= frame < t[i]
    lo, hi = np.clip(i - 1, 0, t.size - 1), np.clip(i, 0, t.size - 1)
    if interpolate:
        out = np.interp(frames, t, v)
        bad = (i == 0) | (i == t.size) | (t[hi] - t[lo] > 2.0 * period)
        exact = np.abs(t[lo] - frames) <= 1e-9  # on a sample: it, even at the ends
        bad &= ~exact
    else:
        out = v[lo]
        bad = (i == 0) | (frames - t[lo] > 2.0 * period)
    out = np.where(bad, np.nan, out)
    return Series(frames.copy(), frames.copy(), out)


def relative_error(h: np.ndarray, model_h: np.ndarray, fixed: bool) -> tuple[float, float]:
    """(rms of |H / (scale H_model) - 1|, scale): the error figure of a path, its gain
    calibrated at the first (lowest) point unless `fixed`."""
    scale = 1.0 if fixed else abs(h[0] / model_h[0])
    rel = (h / scale) / model_h
    return float(np.sqrt(np.nanmean(np.abs(rel - 1.0) ** 2))), scale


def _path(points: list[Point], model_h: np.ndarray, fixed: bool) -> tuple[dict[str, Any], float]:
    h = np.array([p.h for p in points])
    err, scale = relative_error(h, model_h, fixed)
    rows = []
    for p, hm, hx in zip(points, model_h, h / scale):
        rows.append(
            {
                "f_hz": p.f_hz,
                "measured": {
                    "gain_db": 20 * np.log10(abs(hx)),
                    "phase_deg": float(np.degrees(np.angle(hx))),
                    "gain_sd_db": p.gain_sd_db,
                    "phase_sd_deg": p.phase_sd_deg,
                },
                "model": {
                    "gain_db": float(20 * np.log10(abs(hm))),
                    "phase_deg": float(np.degrees(np.angle(hm))),
                },
                "error_gain_db": float(20 * np.log10(abs(hx / hm))),
                "error_phase_deg": float(np.degrees(np.angle(hx / hm))),
                "coherence": p.coherence,
                "harmonic2": p.harmonic2,
                "harmonic3": p.harmonic3,
                "periods": p.periods,
                "noise_rel": p.noise_rel,
            }
        )
    return {"points": rows, "error": err, "gain_calibration": scale}, err


def compare(m: Measurement, model: LoopModel, fixed_gains: bool = False) -> Comparison:
    """The DESIGN.md contract: per path, points (measured and model) and one error figure
    (the JSON document `vs analyze compare --json` writes)."""
    model = model.with_frame_rate(m.fs)
    series = (m.encoder, m.centroid, m.command, m.segments)
    pred = predict(model, m.fs, m.camera, m.motor, series, m.layout)
    camera, _ = _path(m.camera, pred.camera, fixed_gains)
    motor, _ = _path(m.motor, pred.motor, fixed_gains)
    camera["interaction_gain"] = camera.pop("gain_calibration")
    motor["motor_gain_factor"] = motor.pop("gain_calibration")
    for name, block in m.nonlinearity.items():  # a multisine's distortion levels and verdict
        {"camera": camera, "motor": motor}[name]["nonlinearity"] = block
    return {
        "model": model.describe(),
        "fs": m.fs,
        "frame_drops": m.drops,
        "excitation": m.excitation,
        "camera": camera,
        "motor": motor,
    }


__all__ = ["AnalysisError", "BagError", "Comparison", "Measurement", "compare", "measure"]
