"""The recorder's own limit: how many of the loop's messages it keeps, how late, at what CPU.

A stand-in for the loop (`source`, real-time where permitted, as the loop's sim) publishes, per
frame k at start + k T, what the live servo loop publishes and the recorder records: the
encoder, the centroid, the command, the applied drive (each stamped with the frame's instant,
frame_id the frame number) and the camera info. It starts once the recorder announces itself
ready (as the sim does) and stops after `seconds`; the bench stops the recorder a second later
(as `vs launch` does) and reads the bag back. The baseline, measured in the same run on the
same topics and QoS: a bare rclpy process with raw subscriptions that only counts what arrives
(`counter`). Printed per rate and load (busy processes at normal priority: the host's other
work): messages kept of those published, the receive lag (log time - stamp; the counter:
receive time - stamp) p50/p99, the CPU per message while the source ran (per thread: DDS's,
the interpreter's), the ratio to the counter.

`--graph RUNS`: the real thing, `vs launch servo --sim --record` (the RST with its
integrator), RUNS rounds per load of the recorder under each scheduling of
RECORDER_POLICIES: frames the sim published and in the bag, the recorder's own count of its
losses, the encoder's recorded lag, the recorder's CPU per message, the launcher's verdict.

    python -m bench.recorder [--fs 1000 2000] [--seconds 6] [--load 0 1] [--domain 51]
    python -m bench.recorder --graph 2 --fs 1000 [--load 0 1]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from bench.floor import Stop, child_env, close, ros_node, spin_until

# the per-frame topics of a live servo recording (relative, in the root namespace)
FRAME_TOPICS = ("actuator/encoder", "tracker/centroid", "control/command", "actuator/applied")
INFO_TOPIC = "camera/camera_info"
READY_TOPIC = "vs/recorder_ready"
TICK = os.sysconf("SC_CLK_TCK")


def _messages() -> dict[str, Any]:
    """One message per topic, filled as the loop's nodes fill them."""
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import CameraInfo, JointState

    enc = JointState(name=["arm"], position=[0.0])
    cmd = JointState(name=["arm"], velocity=[0.0])
    applied = JointState(name=["ok"], velocity=[0.0])
    cen = PointStamped()
    cen.header.frame_id = "camera_optical"
    info = CameraInfo(width=256, height=256, distortion_model="plumb_bob")
    info.header.frame_id = "camera_optical"
    return {
        "actuator/encoder": enc,
        "tracker/centroid": cen,
        "control/command": cmd,
        "actuator/applied": applied,
        INFO_TOPIC: info,
    }


def run_source(rate: float, seconds: float, out: Path, wait_s: float = 30.0) -> int:
    """Publish every topic once per frame for `seconds` once the recorder is ready."""
    from std_msgs.msg import Empty

    from vs_common import topics as T
    from vs_common.qos import profile
    from vs_common.scheduling import RT_PRIORITY_ENV, realtime_priority

    realtime_priority(os.environ.get(RT_PRIORITY_ENV))  # as the loop's sim
    stop = Stop()
    ctx, node, ex = ros_node("recorder_bench_source")
    msgs = _messages()
    pubs = {
        t: node.create_publisher(type(m), t, profile(T.BY_NAME[t].qos)) for t, m in msgs.items()
    }
    ready = node.create_publisher(Empty, READY_TOPIC, 1)
    n, period, sent = int(round(rate * seconds)), 1.0 / rate, 0
    t0_wall = 0.0
    try:
        if not spin_until(
            ex, lambda: stop.done() or ready.get_subscription_count() > 0, time.monotonic() + wait_s
        ):
            print("recorder bench source: the recorder never became ready", file=sys.stderr)
            return 1
        spin_until(ex, stop.done, time.monotonic() + 0.5)
        out.with_suffix(".start").write_text("")  # the recorder is idle here: CPU from now
        t0_mono, t0_wall = time.monotonic() + 0.01, time.time() + 0.01
        for k in range(n):
            if stop.done():
                break
            left = t0_mono + k * period - time.monotonic()
            if left > 0:
                time.sleep(left)
            stamp = t0_wall + k * period
            sec = int(stamp)
            nsec = int(round((stamp - sec) * 1e9)) % 1_000_000_000
            for t, m in msgs.items():
                m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
                if t != INFO_TOPIC:
                    m.header.frame_id = str(k)
                pubs[t].publish(m)
            sent += 1
    finally:
        out.write_text(json.dumps({"frames": sent, "start": t0_wall, "period": period}))
        close(ctx, node, ex)
    return 0


def run_counter(out: Path, max_s: float = 120.0) -> int:
    """Raw subscriptions to the recorder's topics, with its QoS; count and time each message."""
    from vs_common import topics as T
    from vs_common.qos import deep, profile
    from vs_recorder.recorder_node import DEPTH, READY_TOPIC, header_stamp, message_class

    stop = Stop()
    ctx, node, ex = ros_node("recorder_bench_counter")
    lags: dict[str, list[float]] = {t: [] for t in (*FRAME_TOPICS, INFO_TOPIC)}

    def on_message(topic: str, data: bytes) -> None:
        lags[topic].append(time.time() - header_stamp(data))

    for t in lags:
        topic = T.BY_NAME[t]
        node.create_subscription(
            message_class(topic.msgtype),
            t,
            lambda d, t=t: on_message(t, d),
            deep(profile(topic.qos), DEPTH),
            raw=True,
        )
    from std_msgs.msg import Empty

    node.create_subscription(Empty, READY_TOPIC, lambda _m: None, 1)
    try:
        spin_until(ex, stop.done, time.monotonic() + max_s, 0.1)
    finally:
        out.write_text(json.dumps(lags))
        close(ctx, node, ex)
    return 0


def _thread_cpu_s(pid: int) -> dict[str, float]:
    """utime + stime (s) of each thread of a running process, by thread name (summed)."""
    out: dict[str, float] = {}
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            st = (task / "stat").read_text()
        except OSError:
            continue  # the thread ended
        name = st[st.index("(") + 1 : st.rindex(")")].split(".")[0]
        f = st.rsplit(")", 1)[1].split()
        out[name] = out.get(name, 0.0) + (int(f[11]) + int(f[12])) / TICK
    return out


def _stats(frames: int, lags_s: dict[str, np.ndarray], cpu_s: float) -> dict[str, float]:
    """Kept fraction (worst per-frame topic), lag p50/p99 (ms), CPU per message (us)."""
    per_topic = [len(lags_s.get(t, ())) for t in FRAME_TOPICS]
    every = np.concatenate([np.asarray(v, float) for v in lags_s.values()] or [np.zeros(0)])
    received = int(sum(len(v) for v in lags_s.values()))
    published = frames * (len(FRAME_TOPICS) + 1)
    pct = (lambda q: float(np.percentile(every, q)) * 1e3) if every.size else (lambda q: math.nan)
    return {
        "published": float(published),
        "received": float(received),
        "kept_min": min(per_topic) / frames if frames else math.nan,
        "lag_p50_ms": pct(50),
        "lag_p99_ms": pct(99),
        "cpu_us_per_msg": cpu_s / received * 1e6 if received else math.nan,
        "cpu_s": cpu_s,
    }


RECORDER_POLICIES = {  # the recorder's scheduling: (VS_RT_PRIORITY, niceness)
    "fifo 1": ("1", "0"),  # what vs launch gives it under a real-time loop
    "nice 0": ("0", "0"),
    "nice 10": ("0", "10"),  # vs launch's before issue 24
}


def _busy(n: int, seconds: float) -> list[subprocess.Popen]:
    """`n` processes that spin for `seconds` at normal priority: the host's other work."""
    spin = f"import time\nend = time.monotonic() + {seconds}\nwhile time.monotonic() < end: pass"
    return [subprocess.Popen([sys.executable, "-c", spin]) for _ in range(n)]


def measure(
    fs: float, seconds: float, domain: int, who: str, load: int = 0, policy: str = "fifo 1"
) -> dict[str, float]:
    """One run of the source (real-time, as the loop's sim) against the recorder (`who` =
    recorder, scheduled by `policy`: RECORDER_POLICIES) or the counter (normal scheduling),
    beside `load` busy processes."""
    from vs_bringup.processes import BIN, node_environment
    from vs_common.scheduling import LOOP_RT_PRIORITY

    tmp = Path(tempfile.mkdtemp(prefix="vs-recbench-"))
    env = child_env(domain)
    src_out = tmp / "source.json"
    if who == "recorder":
        bag = tmp / "bag"
        topics = ",".join(f"'{t}'" for t in (*FRAME_TOPICS, INFO_TOPIC))
        ready = ",".join(f"'{t}'" for t in FRAME_TOPICS)
        cmd = [str(BIN / "recorder_node"), "--ros-args", "-p", f"bag:={bag}"]
        cmd += ["-p", f"topics:=[{topics}]", "-p", f"ready_when_matched:=[{ready}]"]
        priority, niceness = RECORDER_POLICIES[policy]
        cmd += ["-p", f"niceness:={niceness}"]
        rec_env = {**env, "VS_RT_PRIORITY": priority}
    else:
        cmd = [sys.executable, "-m", "bench.recorder", "counter", "--out", str(tmp / "lags.json")]
        rec_env = env
    log = (tmp / f"{who}.log").open("w")
    rec = subprocess.Popen(cmd, env=node_environment(rec_env), stdout=log, stderr=subprocess.STDOUT)
    src = subprocess.Popen(
        [sys.executable, "-m", "bench.recorder", "source", "--fs", str(fs)]
        + ["--seconds", str(seconds), "--out", str(src_out)],
        env=node_environment(env, {"VS_RT_PRIORITY": str(LOOP_RT_PRIORITY)}),
        stderr=(tmp / "source.log").open("w"),
    )
    busy = _busy(load, seconds + 40.0)
    cpu0: dict[str, float] | None = None
    cpu1: dict[str, float] = {}
    try:
        deadline = time.monotonic() + seconds + 60.0
        while src.poll() is None and time.monotonic() < deadline:
            if cpu0 is None and src_out.with_suffix(".start").exists():
                cpu0 = _thread_cpu_s(rec.pid)
            time.sleep(0.01)
        time.sleep(1.0)  # as vs launch: the last messages reach the recorder
        cpu1 = _thread_cpu_s(rec.pid)
    finally:
        for p in busy:
            p.kill()
        for p in (src, rec):
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        src.wait(timeout=10)
        for p in busy:
            p.wait(timeout=10)
        try:
            rec.wait(timeout=20)
        except subprocess.TimeoutExpired:
            rec.kill()
            rec.wait(timeout=5)
    threads = {k: v - (cpu0 or {}).get(k, 0.0) for k, v in cpu1.items()}
    sent = json.loads(src_out.read_text()) if src_out.is_file() else {"frames": 0}
    frames = int(sent["frames"])
    if who == "recorder":
        lags = _bag_lags(tmp / "bag")
        stamps = _bag_stamps(tmp / "bag", FRAME_TOPICS[0])
    else:
        lags = {k: np.asarray(v) for k, v in json.loads((tmp / "lags.json").read_text()).items()}
    res: dict[str, Any] = _stats(frames, lags, sum(threads.values()))
    if who == "recorder" and stamps.size:  # which frames of the encoder the bag holds
        k = np.round((stamps - sent["start"]) / sent["period"]).astype(int)
        res["frames_kept"] = f"{k.min()} to {k.max()} of 0 to {frames - 1}"
    res.update({f"cpu_s {k}": v for k, v in threads.items()})
    if who == "recorder":
        closing = [x for x in (tmp / "recorder.log").read_text().splitlines() if "bag closed" in x]
        res["closing"] = closing[-1].split("bag closed: ")[-1] if closing else "(no closing line)"
    shutil.rmtree(tmp, ignore_errors=True)
    return res


def _bag_lags(bag: Path) -> dict[str, np.ndarray]:
    """Per recorded topic: log time - header stamp (s) of each message, read with rosbags."""
    from rosbags.rosbag2 import Reader

    from vs_recorder.recorder_node import header_stamp

    out: dict[str, list[float]] = {}
    with Reader(bag) as r:
        for conn, t_ns, raw in r.messages():
            out.setdefault(conn.topic.lstrip("/"), []).append(t_ns * 1e-9 - header_stamp(raw))
    return {k: np.asarray(v) for k, v in out.items()}


def print_recorder(
    rates: list[float], seconds: float, domain: int, loads: tuple[int, ...] = (0, 1)
) -> dict[str, Any]:
    """The counter and the recorder at each rate and load, printed; the figures by rate, load
    and who. The recorder scheduled as vs launch schedules it below a real-time loop
    (RECORDER_POLICIES' first); the source real-time where permitted, as the loop's sim."""
    print(
        "the recorder (real-time priority 1) against a bare raw subscriber (the counter),"
        f" {len(FRAME_TOPICS) + 1} topics per frame, {seconds:g} s per run, beside 0 or 1"
        " busy processes (python -m bench.recorder):"
    )
    print(
        "    fs load who       | published  kept(worst topic)  lag p50/p99 ms  CPU us/msg"
        "  | ratio to counter: CPU   per thread us/msg"
    )
    out: dict[str, Any] = {}
    for fs in rates:
        for load in loads:
            base = measure(fs, seconds, domain, "counter", load)
            rec = measure(fs, seconds, domain + 1, "recorder", load)
            out[f"{fs:g} load {load}"] = {"counter": base, "recorder": rec}
            for who, r in (("counter", base), ("recorder", rec)):
                ratio = r["cpu_us_per_msg"] / base["cpu_us_per_msg"]
                print(
                    f"  {fs:>5.0f} {load:4d} {who:9} | {r['published']:9.0f}"
                    f"  {100 * r['kept_min']:8.2f} %"
                    f"        {r['lag_p50_ms']:7.2f} / {r['lag_p99_ms']:7.2f}"
                    f"  {r['cpu_us_per_msg']:8.1f}"
                    f"  | {ratio:.2f}   "
                    + ", ".join(
                        f"{k[6:]} {v / r['received'] * 1e6:.1f}"
                        for k, v in sorted(r.items())
                        if k.startswith("cpu_s ") and v > 0
                    )
                )
            print(f"        recorder's closing line: {rec['closing']}")
            print(f"        the encoder's frames in the bag: {rec.get('frames_kept', 'none')}")
    return out


def _bag_stamps(bag: Path, topic: str) -> np.ndarray:
    """The header stamps (s) of one topic's messages in the bag."""
    from vs_bags.reader import read_series

    return read_series(bag, {"/" + topic: "position[0]"})["/" + topic].stamp


def graph_run(fs: float, seconds: float, domain: int, load: int, policy: str) -> dict[str, Any]:
    """`vs launch servo --sim --record` (the RST with its integrator) beside `load` busy
    processes: the frames the sim published and those in the bag, the recorder's own count of
    its losses, the recorded lag (log time - stamp) of the encoder, the recorder's CPU per
    message (its closing line), the verdict."""
    import re

    from vs_bags.reader import recorder_losses, topic_counts
    from vs_bringup.cli.launch import recording
    from vs_bringup.launch import build_graph, launch
    from vs_bringup.verdict import verdict
    from vs_experiments.servo_report import servo_report

    os.environ["ROS_DOMAIN_ID"] = str(domain)
    tmp = Path(tempfile.mkdtemp(prefix="vs-recbench-graph-"))
    bag, logs = tmp / "bag", tmp / "logs"
    rst = ["controller.kind=rst", "controller.integrator=true"]
    nodes = build_graph("servo", True, "realtime", fs, seconds, str(bag), rst)
    rec = next(n for n in nodes if n.name == "recorder")
    rec.env["VS_RT_PRIORITY"], rec.params["niceness"] = RECORDER_POLICIES[policy]
    busy = _busy(load, seconds + 60.0)
    try:
        launch(nodes, seconds, logs, quiet=True)
    finally:
        for p in busy:
            p.kill()
            p.wait(timeout=10)
    out: dict[str, Any] = {"published": math.nan, "in_bag": 0.0}
    sim_log = (logs / "sim.log").read_text() if (logs / "sim.log").is_file() else ""
    m = re.search(r"(\d+) frames published", sim_log)
    rec_log = (logs / "recorder.log").read_text() if (logs / "recorder.log").is_file() else ""
    cpu = re.search(r"([\d.]+) us per message", rec_log)
    out["cpu_us_per_msg"] = float(cpu.group(1)) if cpu else math.nan
    if m:
        out["published"] = float(m.group(1))
    if bag.exists():
        counts = topic_counts(bag)
        out["in_bag"] = float(counts.get("/actuator/encoder", 0))
        out["lost_counted"] = float((recorder_losses(bag) or {}).get("/actuator/encoder", 0))
        lag = _bag_lags(bag).get("actuator/encoder", np.zeros(0)) * 1e3
        out["lag_p50_ms"] = float(np.percentile(lag, 50)) if lag.size else math.nan
        out["lag_p99_ms"] = float(np.percentile(lag, 99)) if lag.size else math.nan
        report = servo_report(str(bag))
        out["no_drive_pct"] = report.command_shares().get("without_command_percent", math.nan)
        made = int(out["published"]) if m else None
        _, lines = verdict(recording(str(bag), report, int(fs * seconds), "", made))
        out["verdict"] = lines[0] if lines else "complete"
    shutil.rmtree(tmp, ignore_errors=True)
    return out


def print_graph(fs: float, seconds: float, domain: int, runs: int, loads: tuple[int, ...]) -> None:
    """`runs` rounds of servo graphs per load, one per recorder scheduling (RECORDER_POLICIES)
    in turn, printed one line each."""
    print(
        f"vs launch servo --sim --fs {fs:g} --duration {seconds:g} --record (RST, integrator),"
        " beside busy processes:"
    )
    print(
        "  load recorder | published  in bag  kept     counted lost  lag p50/p99 ms  CPU us/msg"
        "  loop: instants without a drive"
    )
    for load in loads:
        for _ in range(runs):
            for policy in RECORDER_POLICIES:
                domain += 1
                r = graph_run(fs, seconds, domain, load, policy)
                kept = 100.0 * r["in_bag"] / r["published"] if r["published"] else math.nan
                print(
                    f"  {load:4d} {policy:8} | {r['published']:9.0f} {r['in_bag']:7.0f}"
                    f" {kept:7.2f} % {r.get('lost_counted', math.nan):8.0f}"
                    f"      {r.get('lag_p50_ms', math.nan):7.2f} /"
                    f" {r.get('lag_p99_ms', math.nan):7.2f}"
                    f"  {r['cpu_us_per_msg']:8.1f}  {r.get('no_drive_pct', math.nan):6.2f} %"
                    f"   {r.get('verdict', '')}",
                    flush=True,
                )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.recorder", description=__doc__.split(".")[0])
    ap.add_argument("role", nargs="?", default="bench", choices=("bench", "source", "counter"))
    ap.add_argument("--fs", type=float, nargs="+", default=[1000.0, 2000.0])
    ap.add_argument("--seconds", type=float, default=6.0)
    ap.add_argument("--load", type=int, nargs="+", default=[0, 1], help="busy processes")
    ap.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0")))
    ap.add_argument("--out", type=Path)
    ap.add_argument("--graph", type=int, default=0, metavar="RUNS", help="vs launch runs")
    args = ap.parse_args(argv)
    if args.role == "source":
        return run_source(args.fs[0], args.seconds, args.out)
    if args.role == "counter":
        return run_counter(args.out)
    if args.graph:
        print_graph(args.fs[0], args.seconds, args.domain, args.graph, tuple(args.load))
        return 0
    print_recorder(args.fs, args.seconds, args.domain, tuple(args.load))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
