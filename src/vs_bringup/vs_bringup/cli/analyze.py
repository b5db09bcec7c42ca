"""The `vs analyze` verb: a recorded identification compared with a model, diagnosed."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from vs_model.modelfile import load

from .common import Parser, add_model_args, model_from_args, positive, write_json


def _topics(args: argparse.Namespace) -> dict[str, str]:
    roles = ("encoder", "centroid", "command", "reference")
    return {r: getattr(args, f"{r}_topic") for r in roles if getattr(args, f"{r}_topic", None)}


def _offline_centroids(args: argparse.Namespace):  # noqa: ANN202
    """The bag's images tracked offline when it holds images but no centroids; else None."""
    from vs_analysis.compare import TOPICS
    from vs_bags.reader import match_topics, topic_counts
    from vs_common import topics as T
    from vs_experiments.track_bag import track_images

    counts = topic_counts(args.bag)
    present = [t for t, n in counts.items() if n > 0]
    centroid = _topics(args).get("centroid", TOPICS["centroid"])
    if match_topics(present, [centroid]):
        return None
    image = args.image_topic or T.IMAGE.absolute
    if not match_topics(present, [image]):
        return None  # measure() says what is missing
    series, bad = track_images(args.bag, image)
    if args.json != "-":
        lost = int(np.count_nonzero(~np.isfinite(series.value))) - bad
        print(
            f"{args.bag}: no {centroid} messages: tracked its {len(series)} images ({image})"
            f" offline with the tracker's defaults ({lost} with the marker lost,"
            f" {bad} not trackable)"
        )
    return series


def _measure(args: argparse.Namespace):  # noqa: ANN202
    from vs_analysis.compare import measure

    m = measure(args.bag, _topics(args), _offline_centroids(args))
    for w in m.warnings:
        print(f"vs: warning: {w}", file=sys.stderr)
    if args.json != "-":
        print(
            f"{args.bag}: {len(m.camera)} frequencies at {m.fs:g} frames/s, excitation from "
            f"{m.excitation}, {m.drops} frames missing"
            + (" (missing frames are left out, never interpolated)" if m.drops else "")
        )
    return m


def _nonlinearity_line(n: dict) -> str:
    """A path's multisine distortion levels in one line."""
    return (
        f"  nonlinearity: {n['verdict']} (output levels a line: excited {n['excited_db']:.1f}"
        f" dB, odd detection lines {n['odd_db']:.1f} dB, even lines {n['even_db']:.1f} dB;"
        f" noise {n['noise_odd_db']:.1f} dB)"
    )


def _print_points(d: dict) -> None:
    print("   f_hz  meas_dB  model_dB  meas_deg  model_deg   err_dB  err_deg  coh")
    for p in d["points"]:
        print(
            f"{p['f_hz']:7.2f} {p['measured']['gain_db']:8.3f} "
            f"{p['model']['gain_db']:9.3f} {p['measured']['phase_deg']:9.2f} "
            f"{p['model']['phase_deg']:10.2f} {p['error_gain_db']:8.3f} "
            f"{p['error_phase_deg']:8.2f} {p['coherence']:5.3f}"
        )


def cmd_analyze(args: argparse.Namespace) -> int:
    from vs_analysis.compare import compare

    model = model_from_args(args)  # a bad model is reported before the bag is read
    m = _measure(args)
    model = model.with_frame_rate(m.fs) if args.fs is None else model
    data = compare(m, model, args.fixed_gains)
    changed = args.add or args.model != args.baseline or args.gain
    before = load(args.baseline, m.fs) if changed else None
    if before is not None:
        data["before"] = compare(m, before, args.fixed_gains)
    if args.json != "-":
        print(f"model: {data['model']}")
        for path in ("camera", "motor"):
            d = data[path]
            print(f"{path}: error {d['error']:.4f}")
            _print_points(d)
            if path in m.nonlinearity:
                print(_nonlinearity_line(m.nonlinearity[path]))
        if before is not None:
            print(f"\nerror         before ({before.name})   after ({model.name})   ratio")
            for path in ("camera", "motor"):
                b, a = data["before"][path]["error"], data[path]["error"]
                print(f"{path:8s} {b:18.4f} {a:14.4f} {b / a if a else float('inf'):10.1f}x")
    if args.report:
        from vs_analysis.report import write_report

        page = write_report(
            Path(args.report), args.bag, m, before or model, model if before is not None else None
        )
        print(f"report: {page}")
    write_json(data, args.json)
    return 0


def cmd_monitor(args: argparse.Namespace) -> int:
    from vs_analysis.monitor_bag import main_monitor

    model = model_from_args(args)  # a bad model is reported before the bag is read
    return main_monitor(args.bag, model, args.json, args.report, args.window, args.hop)


def cmd_diagnose(args: argparse.Namespace) -> int:
    from vs_analysis.diagnose import diagnose
    from vs_model.modelfile import save

    model = model_from_args(args)
    m = _measure(args)
    quiet = args.json == "-"
    result = diagnose(
        m, model, args.fixed_gains, progress=None if quiet else lambda t: print(f"  {t}")
    )
    improved = result.improved
    if not quiet:
        print(result.text())
    if args.write_model:
        if not result.final.effects:
            print("nothing to add: the model file is the input model", file=sys.stderr)
        save(improved.with_frame_rate(m.fs) if args.fs is None else improved, args.write_model)
        if not quiet:
            print(
                f"wrote {args.write_model}: compare with `vs analyze compare {args.bag} "
                f"--model {args.write_model}`"
            )
    if args.report:
        from vs_analysis.report import write_report

        page = write_report(
            Path(args.report),
            args.bag,
            m,
            model,
            improved if result.final.effects else None,
            result,
        )
        if not quiet:
            print(f"report: {page}")
    write_json(result.to_json(), args.json)
    return 0


def add(sub: argparse._SubParsersAction) -> None:
    """The `vs analyze` verb's part of the parser."""
    an = sub.add_parser("analyze", help="analyse a recorded identification")
    an_sub = an.add_subparsers(dest="analysis", required=True, parser_class=Parser)
    co = an_sub.add_parser("compare", help="measured frequency responses against a model")
    dg = an_sub.add_parser("diagnose", help="find the physical effect the model is missing")
    for q in (co, dg):
        q.add_argument("bag", help="rosbag2 folder (MCAP or SQLite)")
        add_model_args(q)
        q.add_argument(
            "--fixed-gains",
            action="store_true",
            help="use the model's K_I and K_M instead of calibrating them",
        )
        q.add_argument("--encoder-topic", help="default /actuator/encoder (position[0], rad)")
        q.add_argument("--centroid-topic", help="default /tracker/centroid (point.x, px)")
        q.add_argument(
            "--image-topic",
            help="default /camera/image_raw: tracked offline when the bag has no centroids",
        )
        q.add_argument("--command-topic", help="default /control/command (velocity[0])")
        q.add_argument("--reference-topic", help="default /ident/reference (position[0])")
        q.add_argument("--report", metavar="DIR", help="write report.html and PNG figures")
        q.add_argument("--json", metavar="FILE", help="write JSON ('-' for stdout)")
    co.add_argument(
        "--baseline", default="paper", help="model shown as 'before' when --model/--add change it"
    )
    co.set_defaults(func=cmd_analyze)
    dg.add_argument("--write-model", metavar="FILE", help="write the improved model file")
    dg.set_defaults(func=cmd_diagnose)
    mo = an_sub.add_parser(
        "monitor", help="replay a servo recording: does the model still fit, window by window"
    )
    mo.add_argument("bag", help="rosbag2 folder with centroid, encoder, command and reference")
    add_model_args(mo)  # the controller's design model
    mo.add_argument("--window", type=positive, default=3.0, help="window, s (whole periods)")
    mo.add_argument("--hop", type=positive, help="s between windows' starts (default: a period)")
    mo.add_argument("--report", metavar="DIR", help="draw monitor.png there")
    mo.add_argument("--json", metavar="FILE", help="write JSON ('-' for stdout)")
    mo.set_defaults(func=cmd_monitor)
