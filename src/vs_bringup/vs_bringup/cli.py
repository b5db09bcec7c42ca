"""The `vs` command. Errors are one line on stderr and exit status 2, never a traceback."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

import numpy as np

from vs_bags.reader import BagError
from vs_common.entry import missing_ros
from vs_common.scheduling import LOOP_RT_PRIORITY
from vs_model.effects import parse_effect
from vs_model.errors import ModelError
from vs_model.loop import LoopModel
from vs_model.modelfile import load


class UsageError(Exception):
    """Bad command-line input (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise UsageError(message)


def positive(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not (np.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return v


def add_model_args(p: argparse.ArgumentParser) -> None:
    """--model, --fs, --gain, --add."""
    p.add_argument(
        "--model", default="paper", help="model file or built-in (paper, paper-no-camera)"
    )
    p.add_argument("--fs", type=positive, help="frame rate, Hz (overrides the model file)")
    p.add_argument(
        "--gain", type=positive, help="loop gain K = T K_M K_I, pixels per unit command per frame"
    )
    p.add_argument(
        "--add",
        action="append",
        default=[],
        metavar="EFFECT[:NAME=VALUE,...]",
        help="add an effect to the model (repeatable)",
    )


def model_from_args(args: argparse.Namespace, model: str | None = None) -> LoopModel:
    """The model the arguments describe."""
    m = load(model or args.model, args.fs)
    for spec in args.add:
        m = m.with_effect(parse_effect(spec))
    return m.with_loop_gain(args.gain) if args.gain else m


def write_json(data: object, dest: str | None) -> None:
    """Write JSON to a file, or to stdout for '-'."""
    if dest is None:
        return
    text = json.dumps(data, indent=2)
    if dest == "-":
        print(text)
    else:
        Path(dest).write_text(text + "\n")


def cmd_design(args: argparse.Namespace) -> int:
    from vs_control.design import DesignRequest, design, design_json

    model = model_from_args(args)
    request = DesignRequest(
        kind=args.kind,
        reference=args.reference,
        natural_period=args.natural_period,
        natural_frequency=args.natural_frequency,
        damping=args.damping,
        integrator=args.integrator,
        cancel_radius=args.cancel_radius,
    )
    controller = design(model, request)
    other = None
    if args.evaluate_on:
        other = model_from_args(args, args.evaluate_on)
        if args.gain is None:
            other = other.with_loop_gain(model.loop_gain)
    data = design_json(controller, model, request, other)
    if args.json != "-":
        print(f"{args.kind} for {model.describe()}, K = {model.loop_gain:g}")
        print(f"  S = {np.round(controller.s, 6).tolist()}")
        print(f"  R = {np.round(controller.r, 6).tolist()}")
        print(f"  T = {np.round(controller.t, 6).tolist()}")
        print(f"  {data['difference_equation']}")
        radii = ", ".join(f"{p['abs']:.4g}" for p in data["poles"])
        print(f"  closed-loop pole radii: {radii or 'none'}  stable: {data['stable']}")
        if data["settling_samples"] is not None:
            n = int(data["settling_samples"])
            print(f"  step settles in {n} samples ({n / model.frame_rate * 1e3:.1f} ms)")
        if other is not None:
            ev = data["evaluated_on"]
            radii = ", ".join(f"{p['abs']:.4g}" for p in ev["poles"])
            print(f"  on {other.describe()}: pole radii {radii}  stable: {ev['stable']}")
    write_json(data, args.json)
    return 0


def cmd_bode(args: argparse.Namespace) -> int:
    model = model_from_args(args)
    f = np.array(args.freq) if args.freq else np.linspace(0.01, 0.2, 20) * model.frame_rate
    cam_g, cam_p = model.camera().bode(f)
    mot_g, mot_p = model.motor().bode(f)
    data = {
        "model": model.describe(),
        "fs": model.frame_rate,
        "camera": [
            {"f_hz": float(a), "gain_db": float(b), "phase_deg": float(c)}
            for a, b, c in zip(f, cam_g, cam_p)
        ],
        "motor": [
            {"f_hz": float(a), "gain_db": float(b), "phase_deg": float(c)}
            for a, b, c in zip(f, mot_g, mot_p)
        ],
    }
    if args.json != "-":
        print(f"camera (encoder -> centroid / K_I) of {model.describe()}")
        print("   f_hz   gain_db  phase_deg")
        for a, b, c in zip(f, cam_g, cam_p):
            print(f"{a:7.2f} {b:9.3f} {c:10.2f}")
    write_json(data, args.json)
    return 0


def cmd_launch(args: argparse.Namespace) -> int:
    from vs_experiments.servo_report import servo_report

    from .launch import (
        CONTAINER,
        build_graph,
        closing_lines,
        compose,
        launch,
        launch_composed,
        node_errors,
    )

    record = args.record
    if args.signal:
        if args.graph != "ident":
            raise UsageError("--signal is the identification's: vs launch ident --signal ...")
        args.set = [*args.set, f"ident.signal={args.signal}"]
    if args.report_latency and not record:
        import tempfile

        record = str(Path(tempfile.mkdtemp(prefix="vs-latency-")) / "bag")
    nodes = build_graph(
        args.graph,
        args.sim,
        args.clock,
        args.fs,
        args.duration,
        record,
        args.set,
        args.params_file,
        args.actuation_delay,
        args.namespace,
        args.rt_priority,
    )
    print(
        f"vs launch {args.graph}: "
        + ", ".join(n.name for n in nodes)
        + f" at {args.fs:g} frames/s, {args.clock} clock"
        + (
            f", {args.duration:g} s"
            if args.duration
            else (
                ", until the experiment ends"
                if args.graph in ("ident", "calibrate")
                else ", until Ctrl-C"
            )
        )
    )
    import tempfile

    logs = Path(args.logs) if args.logs else Path(tempfile.mkdtemp(prefix="vs-launch-"))
    composed = [x for x in (args.compose or "").split(",") if x]

    def run() -> int:
        if args.composed:
            return launch_composed(nodes, args.duration, logs)
        return launch(compose(nodes, composed, logs), args.duration, logs)

    if args.graph in ("ident", "calibrate"):  # started and read through its interface
        from vs_control.identification import format_result

        from .experiment import launch_experiment

        code, result, started = launch_experiment(args.graph, run, nodes[0].namespace)
        if result is not None:
            print(format_result(args.graph, result))
        else:
            inside = args.composed or args.graph in composed
            log = logs / (f"{CONTAINER}.log" if inside else f"{args.graph}.log")
            print(
                f"vs launch: no result on {args.graph}/result"
                f" (start: {started or 'never called'}); from the log:"
            )
            _print_result(log)
            code = code or 1
    else:
        code = run()
    names = [n.name for n in nodes]
    if not record and args.graph in ("servo", "sense"):
        for line in closing_lines(logs, names):
            print(f"  {line}")
    errors = node_errors(logs, names)
    for line in errors:
        print(f"vs launch: error from {line}")
    if errors and code == 0:
        code = 1
    if record and Path(record).exists() and args.graph == "servo":
        report = servo_report(record)
        print(report.text())
        write_json(report.to_json(), args.json)
        expected = int(args.duration * args.fs) if args.duration else 0
        if code == 0 and (report.commands == 0 or report.frames < 0.9 * expected):
            print(
                f"vs launch: the loop did not run: {report.frames} of {expected} frames and "
                f"{report.commands} commands recorded; see the logs in {logs}"
            )
            code = 1
    return code


def _print_result(log: Path) -> None:
    """The experiment node's final table, from its log, on the terminal."""
    if not log.is_file():
        return
    lines = log.read_text().splitlines()
    start = next(
        (
            i
            for i, ln in enumerate(lines)
            if "camera Bode" in ln or "K_M = " in ln or "failed" in ln
        ),
        None,
    )
    if start is not None:
        print("\n".join(lines[start:]))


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


def cmd_simulate(args: argparse.Namespace) -> int:
    from vs_control.identification import SteppedSine
    from vs_control.multisine import Multisine, odd_multisine
    from vs_experiments.offline import sim_model, simulate_ident, write_bag

    if Path(args.record).exists():
        raise UsageError(f"{args.record} exists: choose a new bag name")
    rig = sim_model(args.fs, args.effect, args.interaction_gain)
    args.amplitude = args.amplitude or [0.1]
    plan: SteppedSine | Multisine
    if args.signal == "multisine":
        plan = odd_multisine(
            args.fs,
            args.f_min * args.fs,
            args.f_max * args.fs,
            args.amplitude[0],
            args.periods,
            args.realisations,
            seed=args.seed,
        )
        what = (
            f"an odd multisine, {len(plan.lines)} lines ({len(plan.detection)} left out),"
            f" {plan.realisations} realisations of {plan.periods} periods"
        )
    else:
        plan = SteppedSine(
            args.fs,
            tuple(np.round(np.linspace(args.f_min, args.f_max, args.frequencies) * args.fs, 6)),
            tuple(args.amplitude),
        )
        what = "stepped sines"
    frames = plan.reference().size
    print(f"simulating {rig.describe()}: {frames / args.fs:.1f} s ({frames} frames) of {what}")
    run = simulate_ident(
        rig,
        plan,
        seed=args.seed,
        progress=lambda k, n: print(f"\r  frame {k}/{n}", end="", flush=True),
    )
    print()
    write_bag(run, args.record)
    print(f"wrote {args.record}")
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    from vs_experiments.reproduce import reproduce

    claims = reproduce(Path(args.out), args.quick)
    bad = [str(c["id"]) for c in claims if not c["agrees"]]
    print(
        f"{len(claims)} claims: {len(claims) - len(bad)} agree, {len(bad)} disagree "
        f"({', '.join(bad)}): see {args.out}/claims.md for why"
    )
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from .demo import run_demo

    run_demo(Path(args.out))
    return 0


def _add_design(sub: argparse._SubParsersAction) -> None:
    """The `vs design` verb's part of the parser."""
    d = sub.add_parser("design", help="design a deadbeat or RST controller from a model")
    d.add_argument("kind", choices=["deadbeat", "rst"])
    add_model_args(d)
    d.add_argument(
        "--reference",
        choices=["step", "ramp"],
        default="step",
        help="deadbeat: reference to track with zero error",
    )
    d.add_argument(
        "--natural-period",
        type=positive,
        default=10.0,
        help="rst: N = 1/(omega_n T), samples (the paper's 'omega_n T = 10')",
    )
    d.add_argument("--natural-frequency", type=positive, help="rst: omega_n, rad/s (overrides N)")
    d.add_argument("--damping", type=positive, default=2**-0.5, help="rst: damping ratio")
    d.add_argument("--integrator", action="store_true", help="rst: add an integrator")
    d.add_argument(
        "--cancel-radius",
        type=positive,
        default=0.9,
        help="compensate plant poles and zeros with |z| below this",
    )
    d.add_argument(
        "--evaluate-on",
        metavar="MODEL",
        help="also report the closed-loop poles on another model's plant",
    )
    d.add_argument("--json", metavar="FILE", help="write the design as JSON ('-' for stdout)")
    d.set_defaults(func=cmd_design)


def _add_bode(sub: argparse._SubParsersAction) -> None:
    """The `vs bode` verb's part of the parser."""
    b = sub.add_parser("bode", help="frequency responses of a model's camera and motor")
    add_model_args(b)
    b.add_argument("--freq", type=positive, nargs="+", help="frequencies, Hz")
    b.add_argument("--json", metavar="FILE", help="write JSON ('-' for stdout)")
    b.set_defaults(func=cmd_bode)


def _add_launch(sub: argparse._SubParsersAction) -> None:
    """The `vs launch` verb's part of the parser."""
    la = sub.add_parser("launch", help="start a node graph (servo, ident, calibrate, sense)")
    la.add_argument(
        "graph",
        help="servo: the visual loop; ident: the camera's Bode by the paper's closed-loop"
        " sinusoidal identification; calibrate: K_M and K_I from constant-command moves;"
        " sense: camera and tracker only, no motion",
    )
    la.add_argument("--sim", action="store_true", help="simulated camera and motor")
    la.add_argument("--clock", default="realtime", help="realtime or lockstep (sim only)")
    la.add_argument(
        "--signal",
        choices=("stepped_sine", "multisine"),
        help="ident: stepped sines (default, the paper's) or a random-phase odd multisine",
    )
    la.add_argument("--fs", type=positive, default=100.0, help="frame rate, Hz")
    la.add_argument("--duration", type=float, default=0.0, help="stop after s (0: Ctrl-C)")
    la.add_argument("--record", metavar="BAG", help="record the loop topics to a new MCAP bag")
    la.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="[NODE.]NAME=VALUE",
        help="a parameter for every node, or for one (sim, tracker, controller, ...)",
    )
    la.add_argument(
        "--actuation-delay",
        type=float,
        metavar="S",
        help="s from an image's instant to its command taking effect, for the actuator and the"
        " controller's design (default: 0 in lockstep; realtime: one frame period, at least 6 ms)",
    )
    la.add_argument("--logs", help="folder for the node logs")
    la.add_argument(
        "--params-file",
        action="append",
        default=[],
        metavar="YAML",
        help="a ROS 2 parameter file for the nodes (repeatable)",
    )
    la.add_argument(
        "--composed", action="store_true", help="run every node in one process on one executor"
    )
    la.add_argument(
        "--namespace",
        default="",
        metavar="NS",
        help="run the graph in this ROS namespace (e.g. /left: two instruments on one domain)",
    )
    la.add_argument(
        "--compose",
        metavar="NODE,NODE",
        help="run these nodes in one process (a container), the others in their own; e.g."
        " tracker,controller,actuator",
    )
    la.add_argument(
        "--report-latency",
        action="store_true",
        help="servo: print the image-stamp-to-applied-drive latency (records a bag)",
    )
    la.add_argument(
        "--rt-priority",
        type=int,
        default=LOOP_RT_PRIORITY,
        metavar="P",
        help=f"live clock: the loop nodes' SCHED_FIFO priority, 1 to 99, where permitted; the"
        f" recorder stays at normal priority (0: all normal; default {LOOP_RT_PRIORITY})",
    )
    la.add_argument("--json", metavar="FILE", help="servo: write the report as JSON")
    la.set_defaults(func=cmd_launch)


def _add_analyze(sub: argparse._SubParsersAction) -> None:
    """The `vs analyze` verb's part of the parser."""
    an = sub.add_parser("analyze", help="analyse a recorded identification")
    an_sub = an.add_subparsers(dest="analysis", required=True, parser_class=_Parser)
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


def _add_simulate(sub: argparse._SubParsersAction) -> None:
    """The `vs simulate` verb's part of the parser."""
    si = sub.add_parser("simulate", help="run an experiment on the simulated rig, no ROS")
    si_sub = si.add_subparsers(dest="experiment", required=True, parser_class=_Parser)
    sid = si_sub.add_parser("ident", help="the closed-loop identification, to a bag")
    sid.add_argument("--record", required=True, metavar="BAG", help="new bag to write")
    sid.add_argument("--fs", type=positive, default=100.0, help="frame rate, Hz")
    sid.add_argument(
        "--effect",
        action="append",
        default=[],
        metavar="EFFECT[:NAME=VALUE,...]",
        help="a physical effect of the simulated rig (repeatable; hidden from the analysis)",
    )
    sid.add_argument("--amplitude", type=positive, action="append", help="rad (repeatable)")
    sid.add_argument("--frequencies", type=int, default=20, help="number of frequencies")
    sid.add_argument("--f-min", type=positive, default=0.01, help="fraction of fs")
    sid.add_argument("--f-max", type=positive, default=0.2, help="fraction of fs")
    sid.add_argument("--interaction-gain", type=positive, default=100.0, help="K_I, px/rad")
    sid.add_argument("--seed", type=int, default=0, help="noise seed (and the multisine's phases)")
    sid.add_argument(
        "--signal",
        choices=("stepped_sine", "multisine"),
        default="stepped_sine",
        help="stepped sines (the paper's), or a random-phase odd multisine on [f-min, f-max]",
    )
    sid.add_argument("--periods", type=int, default=2, help="multisine: measured periods")
    sid.add_argument("--realisations", type=int, default=2, help="multisine: realisations")
    sid.set_defaults(func=cmd_simulate, amplitude=None)


def _add_reproduce(sub: argparse._SubParsersAction) -> None:
    """The `vs reproduce` verb's part of the parser."""
    rp = sub.add_parser(
        "reproduce", help="the paper's experiments in the simulator, claim by claim"
    )
    rp.add_argument("--out", default="reproduce_out", help="output directory")
    rp.add_argument("--quick", action="store_true", help="fewer frequencies (for tests)")
    rp.set_defaults(func=cmd_reproduce)


def _add_demo(sub: argparse._SubParsersAction) -> None:
    """The `vs demo` verb's part of the parser."""
    m = sub.add_parser("demo", help="the model and controller-design demo (figures and tables)")
    m.add_argument("--out", default="demo_out", help="output directory")
    m.set_defaults(func=cmd_demo)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of `vs`."""
    p = _Parser(prog="vs", description="High-speed visual servoing toolkit.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    _add_design(sub)
    _add_bode(sub)
    _add_launch(sub)
    _add_analyze(sub)
    _add_simulate(sub)
    _add_reproduce(sub)
    _add_demo(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of `vs`."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        return int(args.func(args))
    except (UsageError, ModelError, OSError, RuntimeError, ValueError, BagError) as exc:
        print(f"vs: error: {exc}", file=sys.stderr)
        return 2
    except ModuleNotFoundError as exc:
        if not missing_ros(exc):
            raise
        print(
            f"vs: error: this command needs ROS 2 ({exc.name} is not installed): `make setup`"
            " installs the ROS 2 Jazzy wheels, or source a ROS 2 install; `vs design`,"
            " `vs bode`, `vs analyze` and `vs simulate` run without it",
            file=sys.stderr,
        )
        return 2
    except KeyboardInterrupt:
        print("vs: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
