"""The `vs launch` verb: a node graph started, its experiment run, its run reported."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from vs_common.scheduling import LOOP_RT_PRIORITY

from ..verdict import Recording, verdict
from .common import UsageError, positive, write_json

if TYPE_CHECKING:
    from collections.abc import Callable

    from vs_experiments.servo_report import ServoReport

    from ..launch import NodeSpec


def cmd_launch(args: argparse.Namespace) -> int:
    import tempfile

    from ..launch import (
        closing_lines,
        compose,
        composed_names,
        keep_stops,
        launch,
        launch_composed,
        node_errors,
    )

    record = args.record
    if args.report_latency and not record:
        record = str(Path(tempfile.mkdtemp(prefix="vs-latency-")) / "bag")
    nodes = _graph(args, record)
    logs = Path(args.logs) if args.logs else Path(tempfile.mkdtemp(prefix="vs-launch-"))
    composed = composed_names(nodes, args.compose)
    keep_stops(nodes, logs)  # composed or not, the actuator's latched stop in the run's logs

    def run() -> int:
        if args.composed:
            return launch_composed(nodes, args.duration, logs)
        return launch(compose(nodes, composed, logs), args.duration, logs)

    if args.graph in ("ident", "calibrate"):  # started and read through its interface
        code = _experiment(args, run, nodes[0].namespace, logs, args.graph in composed)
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
        failed = _judge_recording(args, record, logs)
        code = code or failed
    return code


def _graph(args: argparse.Namespace, record: str | None) -> list[NodeSpec]:
    """The graph's nodes from the command line, announced in one line."""
    from ..launch import build_graph

    if args.signal:
        if args.graph != "ident":
            raise UsageError("--signal is the identification's: vs launch ident --signal ...")
        args.set = [*args.set, f"ident.signal={args.signal}"]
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
        args.monitor,
        args.excite,
    )
    until = (
        f", {args.duration:g} s"
        if args.duration
        else ", until the experiment ends"
        if args.graph in ("ident", "calibrate")
        else ", until Ctrl-C"
    )
    print(
        f"vs launch {args.graph}: "
        + ", ".join(n.name for n in nodes)
        + f" at {args.fs:g} frames/s, {args.clock} clock{until}"
    )
    return nodes


def _experiment(
    args: argparse.Namespace, run: Callable[[], int], namespace: str, logs: Path, inside: bool
) -> int:
    """Run an ident or calibrate graph, start it through its service and print its result
    (from its log when none was published); the exit status."""
    from vs_control.identification import format_result

    from ..experiment import launch_experiment
    from ..launch import CONTAINER

    code, result, started = launch_experiment(args.graph, run, namespace)
    if result is not None:
        print(format_result(args.graph, result))
        return code
    inside = inside or args.composed
    log = logs / (f"{CONTAINER}.log" if inside else f"{args.graph}.log")
    print(
        f"vs launch: no result on {args.graph}/result (start: {started or 'never called'});"
        " from the log:"
    )
    _print_result(log)
    return code or 1


def _judge_recording(args: argparse.Namespace, record: str, logs: Path) -> int:
    """A recorded servo run: its report printed (and written as JSON), then the verdict on
    whether the loop ran and the bag kept it; 1 if it did not."""
    from vs_experiments.servo_report import servo_report

    from ..launch import frames_published

    report = servo_report(record)
    print(report.text())
    write_json(report.to_json(), args.json)
    expected = int(args.duration * args.fs) if args.duration else 0
    failed, lines = verdict(
        recording(record, report, expected, args.namespace, frames_published(logs))
    )
    for line in lines:
        print(f"vs launch: {line}; see the logs in {logs}")
    return failed


def recording(
    bag: str, report: ServoReport, expected: int, namespace: str, published: int | None = None
) -> Recording:
    """What a servo run's bag says for the verdict: its encoder frames and commands, the
    recorder's losses, and the frames the sim published: `published` (its closing line), else
    its last status in the bag (older than the end when the recording fell behind)."""
    from vs_bags.reader import match_topics, recorder_losses, topic_counts
    from vs_common import topics as T

    counts = topic_counts(bag)
    names = match_topics(list(counts), [T.ENCODER.absolute, T.COMMAND.absolute], namespace or None)
    frame_topic = names.get(T.ENCODER.absolute, T.ENCODER.absolute)
    sim = next((v for k, v in report.status.items() if k.rsplit("/", 1)[-1] == "sim"), {})
    if published is None:
        try:
            published = int(sim["frames"])
        except (KeyError, ValueError):
            published = None
    return Recording(
        expected=expected,
        in_bag=counts.get(frame_topic, 0),
        commands=report.commands,
        published=published,
        lost=recorder_losses(bag) or {},
        frame_topic=frame_topic,
        command_topic=names.get(T.COMMAND.absolute, T.COMMAND.absolute),
    )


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


def add(sub: argparse._SubParsersAction) -> None:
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
        " tracker,controller,actuator; 'loop': the frame source, tracker, controller and"
        " actuator (and the experiment), which then deliver to one another in the process",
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
        f" recorder runs below it at 1 (0: all normal, the recorder niced; default"
        f" {LOOP_RT_PRIORITY})",
    )
    la.add_argument("--json", metavar="FILE", help="servo: write the report as JSON")
    la.add_argument(
        "--monitor",
        action="store_true",
        help="servo: the model-health monitor (the excitation on at 2 px unless --excite)",
    )
    la.add_argument(
        "--excite",
        type=float,
        metavar="PX",
        help="servo: a multisine of this peak (px) added to the reference, for the monitor",
    )
    la.set_defaults(func=cmd_launch)
