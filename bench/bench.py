"""`make bench`: speed figures, each next to a baseline measured in the same run.

1. Tracker: CentroidTracker on a 256x256 blurred-marker frame vs a plain NumPy centre of mass of
   the whole frame; budget: the 1 ms frame period at 1000 frames/s.
2. Sim: SimRig.advance (motion, exposure integration, rendering) vs copying a blank frame.
3. Graph at 500 frames/s, realtime: sim_node -> tracker_node -> a counting peer, for each
   executor (EventsExecutor, SingleThreadedExecutor) and image QoS of the sim's publisher and
   of the tracker's subscription (reliable, best_effort / sensor_data):
   frames lost, image-stamp-to-centroid latency p50/p99.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from vs_common import topics as T
from vs_common.scheduling import LOOP_RT_PRIORITY, RT_PRIORITY_ENV
from vs_model.modelfile import builtin
from vs_sim.render import Sensor, SensorConfig
from vs_sim.rig import SimRig
from vs_tracker.centroid import CentroidTracker

from .cpu import CpuSampler


def _per_call(fn: Callable[[], object], n: int) -> float:
    """Median seconds per call over 5 batches of n calls."""
    times = []
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(n):
            fn()
        times.append((time.perf_counter() - t) / n)
    return float(np.median(times))


def bench_tracker() -> dict[str, float]:
    xs = np.linspace(100.0, 130.0, 64)
    img = Sensor(SensorConfig(), seed=1).render(xs, np.full_like(xs, 120.0))
    tracker = CentroidTracker()
    tracker.update(img)
    follow = _per_call(lambda: tracker.update(img), 2000)
    full = CentroidTracker()
    def from_scratch() -> None:
        full.reset()
        full.update(img)

    whole = _per_call(from_scratch, 1000)
    ys, xg = np.indices(img.shape)

    def numpy_com() -> tuple[float, float]:
        w = np.where(img > 20, img, 0).astype(float)
        s = w.sum()
        return float((w * xg).sum() / s), float((w * ys).sum() / s)

    base = _per_call(numpy_com, 500)
    return {
        "tracker_aoi_us": follow * 1e6,
        "tracker_full_image_us": whole * 1e6,
        "numpy_baseline_us": base * 1e6,
        "aoi_vs_baseline": follow / base,
        "aoi_fraction_of_1ms_frame": follow / 1e-3,
    }


def bench_law() -> dict[str, float]:
    """The controller's per-frame law (RST N = 10 with an integrator at 1000 frames/s,
    VisualServo.update) against a bare Python call of the same arguments."""
    from vs_control.servo import ServoSettings, VisualServo, build_controller

    s = ServoSettings(kind="rst", frame_rate=1000.0, integrator=True)
    servo = VisualServo(build_controller(s), s.threshold, limit=100.0)
    servo.set_reference(10.0)
    law = _per_call(lambda: servo.update(0.5), 5000)
    bare = _per_call(lambda: max(0.5, 0.0), 5000)
    return {
        "law_us": law * 1e6,
        "bare_call_us": bare * 1e6,
        "law_fraction_of_1ms_frame": law / 1e-3,
    }


def bench_sim() -> dict[str, float]:
    out = {}
    for fs in (500.0, 1000.0):
        rig = SimRig(builtin("paper", fs).with_loop_gain(1.0), seed=2)

        def step(rig: SimRig = rig) -> None:
            rig.advance()
            rig.respond(30.0 * math.sin(2 * math.pi * 0.05 * rig.k))

        out[f"sim_frame_us_{fs:g}fps"] = _per_call(step, 500) * 1e6
    # a large servo step: 300 units (300 px per frame) for 3 frames, then back; the frames
    # of the step are the longest (their blur crosses the image): the worst frame's median
    commands = [0.0] * 4 + [300.0] * 3 + [-300.0] * 3 + [0.0] * 4
    runs = []
    for seed in range(7):
        rig = SimRig(builtin("paper", 1000.0).with_loop_gain(1.0), seed=seed)
        rig.advance()  # the first frame is a cold start
        times = []
        for u in commands:
            rig.respond(u)
            t = time.perf_counter()
            rig.advance()
            times.append(time.perf_counter() - t)
        runs.append(times)
    out["sim_step_worst_frame_us_1000fps"] = float(np.max(np.median(runs, axis=0))) * 1e6
    blank = Sensor(SensorConfig(), seed=3)
    out["blank_frame_copy_us"] = _per_call(blank.blank, 2000) * 1e6
    out["sim_1000fps_fraction_of_frame"] = out["sim_frame_us_1000fps"] * 1e-6 / 1e-3
    return out


def bench_graph(
    seconds: float, executor: str, image_qos: str, tracker_qos: str, domain: int
) -> dict[str, float]:
    """One realtime run at 500 frames/s; counts come from the stamps."""

    import rclpy
    from geometry_msgs.msg import PointStamped
    from rclpy.qos import qos_profile_sensor_data

    from vs_bringup.processes import Processes

    fs = 500.0
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ["VS_EXECUTOR"] = executor
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("bench_peer", context=ctx)
    from rclpy.experimental import EventsExecutor

    ex = EventsExecutor(context=ctx)
    ex.add_node(node)
    arrivals: dict[int, float] = {}

    def on_centroid(m: PointStamped) -> None:
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        arrivals.setdefault(round(t * fs), time.time() - t)

    sub = node.create_subscription(
        PointStamped, T.CENTROID.absolute, on_centroid, qos_profile_sensor_data
    )
    import re
    import tempfile

    procs = Processes()
    log = Path(tempfile.mkdtemp(prefix="vs-bench-")) / "tracker.log"
    try:
        procs.start("tracker_node", "-p", f"qos.image:={tracker_qos}", log=log)
        deadline = time.monotonic() + 20
        while sub.get_publisher_count() == 0 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        procs.start("sim_node", "-p", f"frame_rate:={fs}", "-p", f"qos.image:={image_qos}")
        t_end = time.monotonic() + seconds + 8.0
        while time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.01)
    finally:
        procs.stop_all()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        os.environ.pop("VS_EXECUTOR", None)
    m = re.search(r"tracked (\d+) images; (\d+) missing", log.read_text())
    at_tracker = (100.0 * int(m[2]) / (int(m[1]) + int(m[2]))) if m else math.nan
    if len(arrivals) < 10:
        return {"frames": 0.0}
    ks = np.array(sorted(arrivals))
    # skip the first and last second (start-up, discovery, shutdown)
    lo, hi = ks[0] + int(fs), ks[-1] - int(fs)
    inner = ks[(ks >= lo) & (ks <= hi)]
    expected = hi - lo + 1
    lat = np.array([arrivals[k] for k in inner])
    return {
        "frames": float(expected),
        "lost_percent": 100.0 * (1 - inner.size / expected),
        "lost_at_tracker_percent": at_tracker,
        "latency_p50_ms": float(np.percentile(lat, 50) * 1e3),
        "latency_p99_ms": float(np.percentile(lat, 99) * 1e3),
    }


LIVE_CASES = {  # frame rate -> controller (--set) of the live-loop bench
    100.0: ["controller.kind=deadbeat"],  # Fig. 10
    500.0: ["controller.kind=rst", "controller.integrator=true"],  # Fig. 12
    1000.0: ["controller.kind=rst", "controller.integrator=true"],
}


LOOP_CONTAINER = ["tracker", "controller", "actuator"]  # `vs launch --compose` of the bench
# layout: (the nodes in one process, the loop's real-time priority, the frame rates it runs at);
# the floor runs at each priority a layout uses (like with like)
LAYOUTS: dict[str, tuple[list[str], int, tuple[float, ...]]] = {
    "processes": ([], LOOP_RT_PRIORITY, (100.0, 500.0, 1000.0)),
    "container": (LOOP_CONTAINER, LOOP_RT_PRIORITY, (100.0, 500.0, 1000.0)),
    # the frame source in the container: its nodes deliver within it (vs_common.intra_process)
    "grabber": (["sim", "tracker"], LOOP_RT_PRIORITY, (100.0, 500.0, 1000.0)),
    "loop": (["loop"], LOOP_RT_PRIORITY, (100.0, 500.0, 1000.0)),
    "normal": ([], 0, (500.0,)),  # a process per node, normal scheduling: what FIFO buys
}
DEFAULT_LAYOUTS = ("processes", "container", "grabber", "normal")  # `--layout loop` adds it


def per_frame(cpu: CpuSampler, fs: float) -> dict[str, float]:
    """{process: its steady CPU time (user + system) per frame at `fs` frames/s, us}."""
    return {name: 1e6 * rate / fs for name, rate in cpu.steady_rates().items()}


def bench_live_loop(
    fs: float,
    seconds: float,
    domain: int,
    record: bool = True,
    compose: list[str] | None = None,
    rt_priority: int = LOOP_RT_PRIORITY,
) -> dict:
    """`vs launch servo --sim --clock realtime` at `fs`: per-hop latency from the bag (image
    stamp to the command's receipt at the actuator, as the actuator measured it: three
    processes like the floor's chain; the recorder's receipt of the command and of the applied
    drive), frames without a command and without an on-time one (the simulated board's
    counts), frames dropped, settling of the two steps."""
    import tempfile

    from vs_bringup.cli.launch import recording
    from vs_bringup.launch import build_graph, composed_names, frames_published, launch
    from vs_bringup.launch import compose as into_container
    from vs_experiments.servo_report import servo_report

    os.environ["ROS_DOMAIN_ID"] = str(domain)
    bag = Path(tempfile.mkdtemp(prefix="vs-bench-live-")) / "bag"
    nodes = build_graph(
        "servo", True, "realtime", fs, seconds, str(bag), LIVE_CASES[fs], rt_priority=rt_priority
    )
    logs = bag.parent / "logs"
    with CpuSampler() as cpu:
        names = composed_names(nodes, ",".join(compose or []))
        launch(into_container(nodes, names, logs), seconds, logs, quiet=True)
    if not bag.exists():
        return {"frames": 0.0}
    rep = servo_report(str(bag))
    kept = recording(str(bag), rep, int(seconds * fs), "", frames_published(logs))
    made = kept.made()
    nan3 = (math.nan,) * 3
    shares = rep.command_shares()
    sim = next((v for k, v in rep.status.items() if k.endswith("sim")), {})
    tracker = next((v for k, v in rep.status.items() if k.endswith("tracker")), {})
    received = rep.node_hops_ms().get("command received (actuator)", nan3)
    return {
        "frames": float(rep.frames),
        # the comparable hop to the floor's (its third process's receipt), as the actuator
        # measured it: the recorder runs below the loop, its receipt times lag at overload
        "command_p50_ms": received[0],
        "command_p99_ms": received[1],
        "recorded_command_p50_ms": rep.hops_ms.get("command", nan3)[0],
        "recorded_command_p99_ms": rep.hops_ms.get("command", nan3)[1],
        "applied_p50_ms": rep.hops_ms.get("applied", nan3)[0],
        "applied_p99_ms": rep.hops_ms.get("applied", nan3)[1],
        "without_command_percent": shares.get("without_command_percent", math.nan),
        "without_on_time_command_percent": shares.get("without_on_time_command_percent", math.nan),
        "frames_dropped": float(sim.get("frames_dropped", "nan")),
        # images the tracker never saw that the sim did publish: skipped (newest wins)
        "images_skipped": max(
            float(tracker.get("images_missing", "nan")) - float(sim.get("frames_dropped", "nan")),
            0.0,
        ),
        # the frames the sim made that the bag holds, and the messages the recorder counted lost
        "recorded_percent": 100.0 * kept.in_bag / made if made else math.nan,
        "recorder_lost": float(sum(kept.lost.values())),
        "settling_s": [st.settling for st in rep.steps],
        "cpu_us_per_frame": per_frame(cpu, fs),
    }


# domain ids the live runs cycle through from their first (Fast DDS takes 0 to 232 on Linux: the
# ports of a higher one do not exist, and its nodes never start)
DOMAINS = 60
LIVE_DOMAIN = 170  # the first
# consecutive runs per rate (issue 24: every one of ten at 500 frames/s, five at 1000)
RUNS = {100.0: 3, 500.0: 10, 1000.0: 5}
# the targets each run of a layout at real-time priority is held to, at 500 and 1000 frames/s
TARGET_P99_VS_FLOOR = 1.5
TARGET_WITHOUT_DRIVE_PERCENT = 0.1
TARGET_RECORDED_PERCENT = 99.9


def misses(run: dict, floor_p99_ms: float) -> list[str]:
    """The targets `run` misses against a floor of `floor_p99_ms`, as short phrases."""
    out = []
    ratio = run.get("command_p99_ms", math.nan) / floor_p99_ms
    if not ratio <= TARGET_P99_VS_FLOOR:
        out.append(f"p99 x{ratio:.2f}")
    without = run.get("without_command_percent", math.nan)
    if not without <= TARGET_WITHOUT_DRIVE_PERCENT:
        out.append(f"{without:.2f} % without a drive")
    kept = run.get("recorded_percent", math.nan)
    if not kept >= TARGET_RECORDED_PERCENT:
        out.append(f"bag {kept:.2f} %")
    return out


def bench_live(
    seconds: float,
    rounds: int | None,
    domain: int,
    rates: list[float] | None = None,
    only: list[str] | None = None,
) -> dict[str, dict]:
    """The floor chain and the live servo loop in each process layout (LAYOUTS) at 100, 500
    and 1000 frames/s, alternating, `rounds` times each (None: RUNS); every run kept, the
    medians over the rounds, and each run's p99 against the floor of its round at its
    scheduling."""
    from .floor import measure_floor

    def med(rows: list[dict], k: str) -> float:
        return float(np.nanmedian([row.get(k, math.nan) for row in rows]))

    domains = itertools.cycle(range(domain, domain + DOMAINS))  # a fresh one for each run
    out: dict[str, dict] = {}
    chosen = only or DEFAULT_LAYOUTS
    for fs in rates or list(LIVE_CASES):
        layouts = {k: v for k, v in LAYOUTS.items() if fs in v[2] and k in chosen}
        priorities = sorted({v[1] for v in layouts.values()}, reverse=True)
        floors: dict[int, list[dict]] = {p: [] for p in priorities}
        loops: dict[str, list[dict]] = {k: [] for k in layouts}
        n = rounds or RUNS[fs]
        for _ in range(n):
            for p in priorities:
                with CpuSampler() as cpu:
                    env = {RT_PRIORITY_ENV: str(p)}
                    floor = measure_floor(fs, seconds, next(domains), env)
                floor["cpu_us_per_frame"] = per_frame(cpu, fs)
                floors[p].append(floor)
            for layout, (names, p, _fs) in layouts.items():
                run = bench_live_loop(fs, seconds, next(domains), compose=names, rt_priority=p)
                loops[layout].append(run)
        floor_of: dict[int, dict[str, Any]] = {}
        for p, rows in floors.items():
            floor_of[p] = {k: med(rows, k) for k in ("p50_ms", "p99_ms", "max_ms")}
            floor_of[p]["lost_percent"] = float(
                np.median([100.0 * f["lost"] / max(f["sent"], 1) for f in rows])
            )
            floor_of[p]["runs"] = rows
        row: dict[str, object] = {"rounds": n}
        for layout, runs in loops.items():
            p = layouts[layout][1]
            keys = [k for k in runs[0] if isinstance(runs[0][k], float)]
            medians = {k: med(runs, k) for k in keys}
            for run, floor in zip(runs, floors[p]):  # each run against its round's floor
                run["misses"] = (
                    misses(run, floor["p99_ms"]) if run.get("frames") else ["did not run"]
                )
            row[layout] = {
                **medians,
                "runs": runs,
                "settling_s": [run.get("settling_s") for run in runs],
                "rt_priority": p,
                "floor": floor_of[p],
                "p99_vs_floor": medians.get("command_p99_ms", math.nan) / floor_of[p]["p99_ms"],
            }
        out[f"{fs:g}"] = row
    return out


def bench_analysis(minutes: float, fs: float = 500.0) -> dict[str, float | str]:
    """`vs analyze compare` and `diagnose` on a long recording without images.

    The recording is the encoder-loop identification of a rig with a hidden 0.4 ms delay,
    simulated sample by sample (integrator motor, 2000-count encoder, camera eq. (1) with the
    delay, 0.02 px centroid noise) and written as a bag. Baseline: reading the bag's series
    with rosbags' per-message deserialisation; the project's read decodes the fixed-layout
    messages in bulk (and must give identical arrays)."""
    import shutil
    import tempfile

    from scipy.signal import lfilter

    from vs_analysis.compare import compare, measure
    from vs_analysis.diagnose import diagnose
    from vs_bags.reader import read_series
    from vs_control.identification import SteppedSine, encoder_loop_gain
    from vs_experiments.offline import IdentRun, write_bag
    from vs_model.effects import TransportDelay
    from vs_model.modelfile import builtin

    freqs = tuple(float(f) for f in np.linspace(0.01, 0.2, 20) * fs)
    per = minutes * 60.0 / len(freqs)
    plan = SteppedSine(fs, freqs, (0.1,), 2.0, 1.0, min_measure_s=per)
    r = plan.reference()
    n, q, kp = r.size, 2 * np.pi / 2000, encoder_loop_gain(1.0 / fs)
    x, enc, u = np.zeros(n), np.zeros(n), np.zeros(n)
    pos = 0.0
    for k in range(n):
        x[k] = pos
        enc[k] = np.floor(pos / q + 0.5) * q
        u[k] = kp * (r[k] - enc[k])
        pos += u[k] / fs
    cam = builtin("paper", fs).with_effect(TransportDelay(seconds=4e-4)).camera()
    rng = np.random.default_rng(0)
    c = 128.0 + 100.0 * lfilter(cam.num, cam.den, x) + rng.normal(0, 0.02, n)
    tmp = Path(tempfile.mkdtemp(prefix="vs-bench-"))
    try:
        t0 = time.perf_counter()
        write_bag(IdentRun(np.arange(n) / fs, r, enc, u, c), tmp / "bag")
        t_write = time.perf_counter() - t0
        wanted = {
            T.ENCODER.absolute: "position[0]",
            T.CENTROID.absolute: "point.x",
            T.COMMAND.absolute: "velocity[0]",
            T.IDENT_REFERENCE.absolute: "position[0]",
        }
        t0 = time.perf_counter()
        full = read_series(tmp / "bag", wanted, bulk=False)  # rosbags, message by message
        t_rosbags = time.perf_counter() - t0
        t0 = time.perf_counter()
        fast = read_series(tmp / "bag", wanted)  # bulk CDR decoding (vs_bags.cdr)
        t_read = time.perf_counter() - t0
        same = all(
            np.array_equal(getattr(fast[k], f), getattr(full[k], f), equal_nan=True)
            for k in wanted
            for f in ("stamp", "received", "value")
        )
        messages = sum(len(v) for v in fast.values())
        del full, fast
        t0 = time.perf_counter()
        m = measure(tmp / "bag")
        compare(m, builtin("paper", fs))
        t_compare = time.perf_counter() - t0
        t0 = time.perf_counter()
        result = diagnose(m, builtin("paper", fs))
        t_diag = time.perf_counter() - t0
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    best = result.candidates[0] if result.candidates else None
    found = f"{best.effect} {best.params}" if best else "none {}"
    return {
        "minutes": n / fs / 60.0,
        "frames": float(n),
        "write_s": t_write,
        "messages": float(messages),
        "read_rosbags_s": t_rosbags,
        "read_s": t_read,
        "read_vs_rosbags": t_read / t_rosbags,
        "read_identical": float(same),
        "compare_s": t_compare,
        "diagnose_s": t_diag,
        "compare_vs_read": t_compare / t_read,
        "diagnose_vs_read": t_diag / t_read,
        "found": found,
    }


def print_components(args: argparse.Namespace, results: dict[str, object]) -> None:
    """Tracker, rig and analysis speed, each next to its baseline."""
    print("tracker (256x256, blurred marker):")
    results["tracker"] = t = bench_tracker()
    print(
        f"  following area of interest {t['tracker_aoi_us']:.1f} us, whole image "
        f"{t['tracker_full_image_us']:.1f} us; NumPy baseline {t['numpy_baseline_us']:.1f} us "
        f"(ratio {t['aoi_vs_baseline']:.3f}); {100 * t['aoi_fraction_of_1ms_frame']:.1f} % "
        "of a 1 ms frame"
    )
    print("control law (RST with an integrator, VisualServo.update):")
    results["law"] = w = bench_law()
    print(
        f"  {w['law_us']:.1f} us an update against a bare call's {w['bare_call_us']:.2f} us;"
        f" {100 * w['law_fraction_of_1ms_frame']:.1f} % of a 1 ms frame (np.roll in its"
        " histories cost 32 us)"
    )
    print("simulated rig:")
    results["sim"] = s = bench_sim()
    print(
        f"  frame at 500 fps {s['sim_frame_us_500fps']:.0f} us, at 1000 fps "
        f"{s['sim_frame_us_1000fps']:.0f} us (worst frame of a 300-unit step"
        f" {s['sim_step_worst_frame_us_1000fps']:.0f} us); blank-frame copy"
        f" {s['blank_frame_copy_us']:.1f} us; {100 * s['sim_1000fps_fraction_of_frame']:.0f} %"
        " of a 1 ms frame"
    )
    print(f"analysis of a {args.minutes:g}-minute recording at 500 frames/s (no images):")
    results["analysis"] = a = bench_analysis(args.minutes)
    print(
        f"  {a['frames']:.0f} frames, {a['messages']:.0f} messages: read"
        f" {a['read_s']:.1f} s against rosbags' per-message deserialisation"
        f" {a['read_rosbags_s']:.1f} s ({a['read_vs_rosbags']:.2f}x, identical arrays:"
        f" {bool(a['read_identical'])}; target 10 s); compare {a['compare_s']:.1f} s"
        f" ({a['compare_vs_read']:.2f}x the read), diagnose {a['diagnose_s']:.1f} s"
        f" ({a['diagnose_vs_read']:.2f}x; target 30 s); found {a['found']}"
    )


def print_qos(args: argparse.Namespace, results: dict[str, object]) -> None:
    """Sim and tracker alone at 500 frames/s, per executor and image QoS."""
    print(f"graph at 500 frames/s, realtime, {args.seconds:g} s per run:")
    runs = {}
    cases = [
        ("events", "reliable", "newest"),
        ("events", "reliable", "reliable"),
        ("events", "reliable", "sensor_data"),
        ("events", "best_effort", "sensor_data"),
        ("single", "reliable", "newest"),
    ]
    for i, (executor, qos, tqos) in enumerate(cases):
        r = bench_graph(args.seconds, executor, qos, tqos, 160 + i)
        runs[f"{executor}/{qos}/{tqos}"] = r
        label = f"{executor:6s} executor, image {qos:11s} -> tracker {tqos:11s}"
        if r.get("frames"):
            print(
                f"  {label}: images lost before the tracker "
                f"{r['lost_at_tracker_percent']:.3f} %, centroids lost at the consumer "
                f"{r['lost_percent']:.3f} % of {r['frames']:.0f}; "
                f"image to centroid p50 {r['latency_p50_ms']:.2f} ms, "
                f"p99 {r['latency_p99_ms']:.2f} ms"
            )
        else:
            print(f"  {label}: no centroids received")
    results["graph"] = runs


def _live_row(label: str, f: dict, lp: dict) -> str:
    """One printed line of the live table: a run, or a layout's medians (`f`: its floor)."""
    if not lp.get("frames"):
        return f"  {label} | the loop did not run"
    return (
        f"  {label} | {f['p50_ms']:6.2f} {f['p99_ms']:5.2f} | {lp['command_p50_ms']:6.2f}"
        f" {lp['command_p99_ms']:5.2f} {lp['command_p99_ms'] / f['p99_ms']:7.2f} |"
        f" {lp['applied_p50_ms']:6.2f} {lp['applied_p99_ms']:5.2f} |"
        f" {lp['without_command_percent']:7.2f} {lp['without_on_time_command_percent']:7.2f}"
        f" {lp['frames_dropped']:7.0f} {lp.get('images_skipped', math.nan):7.0f} |"
        f" {lp.get('recorded_percent', math.nan):7.2f}"
    )


def _cpu_line(runs: list[dict], fs: float) -> str:
    """Each process's CPU per frame (median over `runs`, us) and their sum against what the
    host's cores give a frame."""
    names = sorted({n for run in runs for n in run.get("cpu_us_per_frame", {})})
    if not names:
        return "no CPU figures"
    ran = [r["cpu_us_per_frame"] for r in runs if r.get("frames", r.get("sent"))]
    med = {n: float(np.median([r.get(n, 0.0) for r in ran])) for n in names}
    budget = 1e6 / fs * (os.cpu_count() or 1)
    total = sum(med.values())
    return (
        ", ".join(f"{n} {v:.0f}" for n, v in med.items())
        + f"; total {total:.0f} us of the {budget:.0f} us {os.cpu_count()} cores give a frame"
        f" ({100 * total / budget:.0f} %)"
    )


def print_live(args: argparse.Namespace, results: dict[str, object]) -> None:
    """The live loop against the floor at 100, 500 and 1000 frames/s, run by run."""
    print(
        f"the live loop against the floor (alternating runs of {args.seconds:g} s: "
        + ", ".join(f"{RUNS[fs]} at {fs:g}" for fs in LIVE_CASES)
        + " frames/s unless --rounds): the floor is a bare rclpy relay chain (image ->"
        " moments -> JointState -> receiver); the loop's comparable hop is image -> the"
        " command at the actuator (sim, tracker, controller), as the actuator measured it;"
        " 'applied' is the recorder's receipt of the applied drive (the recorder runs below"
        " the loop); 'dropped': frames the sim missed the instant of; 'skipped': images it"
        " published that the tracker never saw; 'bag %': the sim's frames the bag holds"
    )
    results["live"] = live = bench_live(
        args.seconds, args.rounds, LIVE_DOMAIN, args.fps, args.layout
    )
    print(
        "  layouts: 'processes' runs a process per node; 'container' runs "
        + ", ".join(LOOP_CONTAINER)
        + " in one process (vs launch --compose), the sim and the recorder in their own;"
        " 'grabber' runs the sim and the tracker in one process, 'loop' the sim, tracker,"
        " controller and actuator (--compose loop), both delivering within the process;"
        f" all at real-time priority {LOOP_RT_PRIORITY} (SCHED_FIFO, the recorder normal);"
        " 'normal' is a process per node under normal scheduling; each row's floor ran at its"
        " scheduling"
    )
    print(
        "   fps layout    run | floor p50  p99 | cmd p50   p99 x floor | appl p50  p99 |"
        " no drv %  late %  dropped skipped |   bag %"
    )
    for fs, row in live.items():
        floor_runs = next(lp["floor"]["runs"] for k, lp in row.items() if k in LAYOUTS)
        print(f"  {fs:>4} floor    : CPU per frame, us: {_cpu_line(floor_runs, float(fs))}")
        for layout in LAYOUTS:
            if layout not in row:
                continue
            lp = row[layout]
            floors = lp["floor"]["runs"]
            for k, run in enumerate(lp["runs"]):
                verdict = "ok" if not run.get("misses") else "MISS " + ", ".join(run["misses"])
                label = f"{fs:>4} {layout:9} {k + 1:3d}"
                print(_live_row(label, floors[k], run) + f"  {verdict}")
            met = sum(1 for run in lp["runs"] if run.get("frames") and not run["misses"])
            print(_live_row(f"{fs:>4} {layout:9} med", lp["floor"], lp))
            if float(fs) in (500.0, 1000.0) and lp["rt_priority"]:
                print(
                    f"  {fs:>4} {layout:9}: {met} of {len(lp['runs'])} runs meet the targets"
                    f" (p99 at most {TARGET_P99_VS_FLOOR:g} x its round's floor, at most"
                    f" {TARGET_WITHOUT_DRIVE_PERCENT:g} % of the instants without a drive,"
                    f" the bag at least {TARGET_RECORDED_PERCENT:g} %)"
                )
            print(f"  {fs:>4} {layout:9}: CPU per frame, us: {_cpu_line(lp['runs'], float(fs))}")
            print(
                f"  {fs:>4} {layout:9}: settling s "
                + "; ".join(
                    ",".join("-" if x is None else f"{x:.3f}" for x in runs or []) or "-"
                    for runs in lp["settling_s"]
                )
            )


def main(argv: list[str] | None = None) -> int:
    """Run the benchmarks and print their figures; `--json FILE` keeps them."""
    ap = argparse.ArgumentParser(prog="vs-bench")
    ap.add_argument("--seconds", type=float, default=10.0, help="length of each graph run")
    ap.add_argument("--json", help="write the figures to this file")
    ap.add_argument("--no-graph", action="store_true", help="skip the ROS graph runs")
    ap.add_argument("--minutes", type=float, default=30.0, help="length of the analysed bag")
    ap.add_argument(
        "--rounds", type=int, help="alternating runs of the live loop per rate (default RUNS)"
    )
    ap.add_argument("--only-live", action="store_true", help="only the live loop and floor")
    ap.add_argument(
        "--layout",
        action="append",
        choices=list(LAYOUTS),
        help="the live loop in this layout only (repeatable; default all but 'loop')",
    )
    ap.add_argument(
        "--fps",
        type=float,
        action="append",
        choices=list(LIVE_CASES),
        help="the live loop at this frame rate only (repeatable; default all)",
    )
    args = ap.parse_args(argv)

    from vs_common.transport import default_transport

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    default_transport(os.environ)  # the floor and the graphs on the nodes' own transport
    results: dict[str, object] = {}
    if not args.only_live:
        print_components(args, results)
    if not args.no_graph:
        print_live(args, results)
        if not args.only_live:
            print_qos(args, results)
            from .stalls import CHURN_LIFE_S, CHURN_PERIOD_S, HEADER, study

            print(
                "DDS stalls by transport, publication mode and executor: a newcomer joins"
                f" every {CHURN_PERIOD_S} s and leaves {CHURN_LIFE_S} s later, beside a 500 Hz"
                " image publisher (python -m bench.stalls)"
            )
            print(HEADER, flush=True)
            results["stalls"] = study(args.seconds, 5.0, 140)
            from .recorder import print_recorder

            results["recorder"] = print_recorder([1000.0], 6.0, 190)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
