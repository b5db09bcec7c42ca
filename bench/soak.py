"""`make soak` (python -m bench.soak): the live loop for minutes, with recording, the floor
chain as long (the host's own minute-to-minute scatter), then a long multisine
identification, each judged on what a long run breaks.

Per run: each node process's resident memory (VmRSS, every few seconds; growth from the end
of the warm-up to the end), the loop's latency p99 minute by minute at the actuator (its
/diagnostics) and the recorded command's latency (its receipt at the recorder minus the image
stamp) p99 in the first and the last minute, the frame instants without a drive (encoder
frames with no applied drive of their stamp), and whether the bag holds every frame the sim
published (the recorder's own loss count and the sim's closing line). Targets (issue 22):
memory growth under 5 %, the last minute's p99 within 20 % of the first's, the bag complete.
The figures are printed; nothing here is a unit test.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from .cpu import child_cpu
from .floor import child_env

SAMPLE_S = 5.0
WARM_UP_S = 60.0


def children(pid: int) -> dict[str, int]:
    """The node processes started by the launcher `pid`: node name -> pid."""
    return {name: child for child, (name, _, _) in child_cpu(pid).items()}


def rss_kib(pid: int) -> float:
    """VmRSS of a process, KiB (NaN once it ended)."""
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return float("nan")
    found = re.search(r"VmRSS:\s+(\d+) kB", text)
    return float(found[1]) if found else float("nan")


def run_graph(argv: list[str], seconds: float, domain: int) -> tuple[dict, str, Path]:
    """`vs launch ARGV` sampled every SAMPLE_S: per node [(t, RSS KiB)], its output, logs."""
    logs = Path(tempfile.mkdtemp(prefix="vs-soak-")) / "logs"
    cmd = [str(Path(sys.executable).parent / "vs"), *argv, "--logs", str(logs)]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=child_env(domain)
    )
    samples: dict[str, list[tuple[float, float]]] = {}
    t0 = time.monotonic()
    while proc.poll() is None and time.monotonic() - t0 < seconds + 120.0:
        for name, pid in children(proc.pid).items():
            samples.setdefault(name, []).append((time.monotonic() - t0, rss_kib(pid)))
        time.sleep(SAMPLE_S)
    if proc.poll() is None:
        proc.terminate()
    out, _ = proc.communicate(timeout=60.0)
    return samples, out, logs


def memory_growth(samples: list[tuple[float, float]], warm_up: float) -> tuple[float, float]:
    """(RSS at the end of the warm-up, growth from there to the last sample, %)."""
    rows = [(t, r) for t, r in samples if np.isfinite(r)]
    warm = next((r for t, r in rows if t >= warm_up), rows[0][1] if rows else float("nan"))
    last = rows[-1][1] if rows else float("nan")
    return warm, 100.0 * (last - warm) / warm


def node_latency_minutes(
    bag: Path, start: float, end: float, node: str = "/actuator"
) -> list[float]:
    """The loop's latency at a node, minute by minute from `start` to `end` (wall s): the
    median of the latency_p99_ms its /diagnostics status carried in each minute (its recent
    window, ms; at the actuator, the image stamp to the command's receipt: no recorder lag in
    it). The last entry is the last full minute's."""
    from vs_experiments.servo_report import statuses

    rows = [
        (t, float(values["latency_p99_ms"]))
        for t, name, values in statuses(str(bag))
        if name == node and "latency_p99_ms" in values and start <= t < end
    ]
    if not rows:
        return []
    t, v = np.array(rows).T
    minute = ((t - start) // 60.0).astype(int)
    full = int((end - start) // 60.0)
    return [float(np.median(v[minute == m])) for m in range(full) if (minute == m).any()]


def bag_figures(bag: Path) -> dict[str, float]:
    """The recorded command's latency p99 in the first and last minute (ms), the encoder
    frames without an applied drive of their stamp (%), the recorder's counted losses."""
    from rosbags.highlevel import AnyReader

    from vs_bags.reader import read_series, recorder_losses

    lat: list[tuple[float, float]] = []
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == "/control/command"]
        for conn, logtime, raw in reader.messages(connections=conns):
            msg: Any = reader.deserialize(raw, conn.msgtype)
            stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            lat.append((stamp, logtime * 1e-9 - stamp))
    t, d = (np.array(x) for x in zip(*lat)) if lat else (np.zeros(0), np.zeros(0))
    first = d[t < t[0] + 60.0] if t.size else d
    last = d[t > t[-1] - 60.0] if t.size else d
    series = read_series(
        bag, {"/actuator/encoder": "position[0]", "/actuator/applied": "velocity[0]"}
    )
    enc = np.round(series["/actuator/encoder"].stamp * 1e6)
    applied = set(np.round(series["/actuator/applied"].stamp * 1e6).tolist())
    without = float(np.mean([s not in applied for s in enc.tolist()])) if enc.size else float("nan")
    losses = recorder_losses(bag)
    return {
        "first_minute_p99_ms": float(np.percentile(first, 99) * 1e3)
        if first.size
        else float("nan"),
        "last_minute_p99_ms": float(np.percentile(last, 99) * 1e3) if last.size else float("nan"),
        "frames": float(enc.size),
        "first_stamp": float(t[0]) if t.size else float("nan"),
        "last_stamp": float(t[-1]) if t.size else float("nan"),
        "without_drive_percent": 100.0 * without,
        "recorder_lost": float(sum(losses.values())) if losses else 0.0,
    }


def soak(name: str, argv: list[str], seconds: float, domain: int) -> dict[str, object]:
    """One run and its figures, printed."""
    bag = Path(tempfile.mkdtemp(prefix="vs-soak-bag-")) / "bag"
    samples, out, logs = run_graph([*argv, "--record", str(bag)], seconds, domain)
    warm = min(WARM_UP_S, 0.2 * seconds)
    print(f"\n{name}: {' '.join(argv)}")
    for node, rows in sorted(samples.items()):
        at, growth = memory_growth(rows, warm)
        flag = "ok" if growth < 5.0 else "OVER 5 %"
        print(
            f"  {node:10s} RSS {at / 1024:7.1f} MiB after {warm:g} s,"
            f" {growth:+6.2f} % by the end  {flag}"
        )
    figures = bag_figures(bag) if bag.exists() else {}
    published = (
        re.search(r"(\d+) frames published", (logs / "sim.log").read_text())
        if (logs / "sim.log").is_file()
        else None
    )
    minutes = (
        node_latency_minutes(bag, figures["first_stamp"], figures["last_stamp"])
        if figures
        else []
    )
    if len(minutes) > 1:
        print(
            "  loop latency p99 at the actuator, per minute (ms): "
            + " ".join(f"{x:.2f}" for x in minutes)
            + f"; the last x{minutes[-1] / minutes[0]:.2f} the first (target at most 1.2)"
        )
    if figures:
        ratio = figures["last_minute_p99_ms"] / figures["first_minute_p99_ms"]
        print(
            "  recorded command latency p99 (the recorder's receipt): first minute"
            f" {figures['first_minute_p99_ms']:.2f} ms, last"
            f" {figures['last_minute_p99_ms']:.2f} ms (x{ratio:.2f}, target at most 1.2)"
        )
        sent = int(published[1]) if published else -1
        print(
            f"  frames in the bag {figures['frames']:.0f} of {sent} published; the recorder counted"
            f" {figures['recorder_lost']:.0f} lost; instants without a drive"
            f" {figures['without_drive_percent']:.3f} %"
        )
    print("  " + "\n  ".join(line for line in out.splitlines() if line.startswith("  ")))
    return {"samples": samples, **figures}


def soak_floor(seconds: float, fs: float, domain: int) -> list[float]:
    """The floor chain for as long: its own minute-to-minute scatter of the latency p99 on
    this host, the baseline for the loop's."""
    from vs_common.scheduling import LOOP_RT_PRIORITY, RT_PRIORITY_ENV

    from .floor import measure_floor

    print(f"\nfloor: the bare relay chain at {fs:g} Hz for {seconds:g} s", flush=True)
    res = measure_floor(fs, seconds, domain, {RT_PRIORITY_ENV: str(LOOP_RT_PRIORITY)})
    minutes: list[float] = res["minute_p99_ms"]
    if len(minutes) > 1:
        print(
            "  latency p99 at the receiver, per minute (ms): "
            + " ".join(f"{x:.2f}" for x in minutes)
            + f"; the last x{minutes[-1] / minutes[0]:.2f} the first, the largest"
            f" x{max(minutes) / min(minutes):.2f} the smallest"
        )
    print(f"  {res['lost']:.0f} of {res['sent']:.0f} frames lost", flush=True)
    return minutes


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.soak", description=__doc__)
    p.add_argument("--minutes", type=float, default=10.0, help="each run's length")
    p.add_argument("--fs", type=float, default=500.0, help="frame rate, Hz")
    p.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "77")))
    p.add_argument(
        "--only", choices=RUNS, action="append", help="this run only (repeatable; default all)"
    )
    args = p.parse_args(argv)
    seconds = 60.0 * args.minutes
    fs = f"{args.fs:g}"
    runs = args.only or list(RUNS)
    if "servo" in runs:
        soak_servo(fs, seconds, args.domain)
    if "floor" in runs:
        soak_floor(seconds, args.fs, args.domain + 2)
    if "ident" in runs:
        soak_ident(fs, seconds, args.domain + 1)
    return 0


RUNS = ("servo", "floor", "ident")


def soak_servo(fs: str, seconds: float, domain: int) -> None:
    """The live servo loop, recorded."""
    soak(
        "servo",
        [
            "launch",
            "servo",
            "--sim",
            "--fs",
            fs,
            "--duration",
            f"{seconds:g}",
            "--set",
            "controller.kind=rst",
            "--set",
            "controller.integrator=true",
        ],
        seconds,
        domain,
    )


def soak_ident(fs: str, seconds: float, domain: int) -> None:
    """A multisine identification as long, recorded."""
    period_s = 100 / float(fs)  # the multisine's period: f_min 0.01 fs
    realisations = max(1, int(seconds / (period_s * 102)))
    soak(
        "ident",
        [
            "launch",
            "ident",
            "--sim",
            "--fs",
            fs,
            "--signal",
            "multisine",
            "--set",
            "ident.periods=100",
            "--set",
            f"ident.realisations={realisations}",
        ],
        seconds,
        domain,
    )


if __name__ == "__main__":
    raise SystemExit(main())
