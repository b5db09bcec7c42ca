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
import json
import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from vs_model.modelfile import builtin
from vs_sim.render import Sensor, SensorConfig
from vs_sim.rig import SimRig
from vs_tracker.centroid import CentroidTracker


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
    whole = _per_call(lambda: (full.reset(), full.update(img)), 1000)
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
    import os

    import rclpy
    from geometry_msgs.msg import PointStamped
    from rclpy.qos import qos_profile_sensor_data

    from .processes import Processes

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
        PointStamped, "/tracker/centroid", on_centroid, qos_profile_sensor_data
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


def bench_servo_latency(
    seconds: float, domain: int, actuator_publication: str | None = None
) -> dict[str, float]:
    """Latency from the image stamp to the actuator's applied drive, from a recorded run;
    `actuator_publication` (SYNCHRONOUS, ASYNCHRONOUS) sets the actuator's Fast DDS mode."""
    import os
    import tempfile

    from .launch import PUBLICATION_MODE, build_graph, launch
    from .servo_report import servo_report

    os.environ["ROS_DOMAIN_ID"] = str(domain)
    bag = Path(tempfile.mkdtemp(prefix="vs-bench-servo-")) / "bag"
    nodes = build_graph(
        "servo",
        True,
        "realtime",
        500.0,
        seconds,
        str(bag),
        ["controller.kind=rst", "controller.integrator=true"],
    )
    if actuator_publication:
        for n in nodes:
            if n.name == "actuator":
                n.env[PUBLICATION_MODE] = actuator_publication
    launch(nodes, seconds, bag.parent / "logs", quiet=True)
    rep = servo_report(str(bag))
    med, p99 = rep.latency_ms or (math.nan, math.nan)
    return {"median_ms": med, "p99_ms": p99, "frames": float(rep.frames)}


def bench_analysis(minutes: float, fs: float = 500.0) -> dict[str, float]:
    """`vs analyze compare` and `diagnose` on a long recording without images.

    The recording is the encoder-loop identification of a rig with a hidden 0.4 ms delay,
    simulated sample by sample (integrator motor, 2000-count encoder, camera eq. (1) with the
    delay, 0.02 px centroid noise) and written as a bag; baseline: reading the bag's series.
    """
    import shutil
    import tempfile

    from scipy.signal import lfilter

    from vs_analysis.bag import read_series
    from vs_analysis.compare import compare, measure
    from vs_analysis.diagnose import diagnose
    from vs_control.identification import SteppedSine, encoder_loop_gain
    from vs_model.effects import TransportDelay
    from vs_model.modelfile import builtin

    from .offline import IdentRun, write_bag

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
        t0 = time.perf_counter()
        read_series(
            tmp / "bag",
            {
                "/actuator/encoder": "position[0]",
                "/tracker/centroid": "point.x",
                "/control/command": "velocity[0]",
                "/ident/reference": "position[0]",
            },
        )
        t_read = time.perf_counter() - t0
        t0 = time.perf_counter()
        m = measure(tmp / "bag")
        compare(m, builtin("paper", fs))
        t_compare = time.perf_counter() - t0
        t0 = time.perf_counter()
        result, _ = diagnose(m, builtin("paper", fs))
        t_diag = time.perf_counter() - t0
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    best = result["candidates"][0] if result["candidates"] else {"effect": "none", "params": {}}
    return {
        "minutes": n / fs / 60.0,
        "frames": float(n),
        "write_s": t_write,
        "read_s": t_read,
        "compare_s": t_compare,
        "diagnose_s": t_diag,
        "compare_vs_read": t_compare / t_read,
        "diagnose_vs_read": t_diag / t_read,
        "found": f"{best['effect']} {best['params']}",
    }


def main(argv: list[str] | None = None) -> int:
    """Run the benchmarks and print their figures; `--json FILE` keeps them."""
    ap = argparse.ArgumentParser(prog="vs-bench")
    ap.add_argument("--seconds", type=float, default=10.0, help="length of each graph run")
    ap.add_argument("--json", help="write the figures to this file")
    ap.add_argument("--no-graph", action="store_true", help="skip the ROS graph runs")
    ap.add_argument("--minutes", type=float, default=30.0, help="length of the analysed bag")
    args = ap.parse_args(argv)
    results: dict[str, object] = {}
    print("tracker (256x256, blurred marker):")
    results["tracker"] = t = bench_tracker()
    print(
        f"  following area of interest {t['tracker_aoi_us']:.1f} us, whole image "
        f"{t['tracker_full_image_us']:.1f} us; NumPy baseline {t['numpy_baseline_us']:.1f} us "
        f"(ratio {t['aoi_vs_baseline']:.3f}); {100 * t['aoi_fraction_of_1ms_frame']:.1f} % "
        "of a 1 ms frame"
    )
    print("simulated rig:")
    results["sim"] = s = bench_sim()
    print(
        f"  frame at 500 fps {s['sim_frame_us_500fps']:.0f} us, at 1000 fps "
        f"{s['sim_frame_us_1000fps']:.0f} us; blank-frame copy {s['blank_frame_copy_us']:.1f} us;"
        f" {100 * s['sim_1000fps_fraction_of_frame']:.0f} % of a 1 ms frame"
    )
    print(f"analysis of a {args.minutes:g}-minute recording at 500 frames/s (no images):")
    results["analysis"] = a = bench_analysis(args.minutes)
    print(
        f"  {a['frames']:.0f} frames: read {a['read_s']:.1f} s (baseline), compare "
        f"{a['compare_s']:.1f} s ({a['compare_vs_read']:.2f}x the read), diagnose "
        f"{a['diagnose_s']:.1f} s ({a['diagnose_vs_read']:.2f}x); found {a['found']}"
    )
    if not args.no_graph:
        print(f"graph at 500 frames/s, realtime, {args.seconds:g} s per run:")
        runs = {}
        cases = [
            ("events", "reliable", "reliable"),
            ("events", "reliable", "sensor_data"),
            ("events", "best_effort", "sensor_data"),
            ("single", "reliable", "reliable"),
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
        print("servo loop at 500 frames/s, realtime (vs launch servo --report-latency):")
        results["servo_latency"] = lat = bench_servo_latency(args.seconds, 170)
        print(
            f"  image stamp to applied drive: median {lat['median_ms']:.2f} ms, "
            f"p99 {lat['p99_ms']:.2f} ms ({lat['frames']:.0f} frames)"
        )
        # the actuator's publication mode (README, "Stalls in the DDS layer"): alternate runs,
        # synchronous the baseline; the run-to-run scatter here is large, hence three each
        print("actuator publication, servo loop at 500 frames/s (3 alternating runs each):")
        medians: dict[str, list[float]] = {"SYNCHRONOUS": [], "ASYNCHRONOUS": []}
        for i in range(3):
            for j, mode in enumerate(medians):
                r = bench_servo_latency(args.seconds, 171 + 2 * i + j, mode)
                medians[mode].append(r["median_ms"])
        sync, asyn = (float(np.median(v)) for v in medians.values())
        results["actuator_publication"] = {"runs_median_ms": medians, "ratio": asyn / sync}
        print(
            f"  median of run medians: synchronous {sync:.2f} ms (baseline), asynchronous"
            f" {asyn:.2f} ms ({asyn / sync:.2f}x)"
        )
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
