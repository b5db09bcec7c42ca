"""The stall study: how long rclpy `publish()` holds a process while peers join and leave.

A publisher process sends a 256x256 mono8 Image at 500 Hz (reliable, keep last 1 as every
topic here), timing each `publish()`; a watchdog thread in it sleeps 1 ms at a time and
records how late it wakes (the main thread holding the interpreter lock shows there). A steady
subscriber records every frame's latency; 3 idle nodes sit in the graph. A newcomer process
(image subscriber, and a 100 Hz publisher timing its own `publish()`) is started every 0.5 s
and ended 1 s after its start, SIGKILL and SIGINT alternately. Compared: transport (shm: the
rmw default under LOCALHOST, shared memory + UDP; udp: the fastdds_udp_loopback.xml profile),
publication mode (RMW_FASTRTPS_PUBLICATION_MODE) and executor (VS_FLOOR_EXECUTOR, every
process); then the floor chain (bench.floor) under each transport and mode. A publisher
that stops making progress is reported as hung, with its native and Python stacks (gdb,
faulthandler), and killed.

`python -m bench.stalls` prints the tables (about 2.5 minutes, domains 158 to 170 by
default); discovery stays on this host and every process is bounded in time.
"""

from __future__ import annotations

import argparse
import array
import faulthandler
import json
import math
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from vs_common.transport import PROFILES_ENV, UDP_LOOPBACK_PROFILE

from .floor import (
    EXECUTOR_ENV,
    SETTLE_S,
    SIZE,
    Stop,
    child_env,
    close,
    measure_floor,
    qos,
    ros_node,
    spin_until,
    test_image,
)

TOPIC = "/stall/image"
PEER_TOPIC = "/stall/peer"
IDLE_TOPIC = "/stall/idle"
UDP_PROFILE = UDP_LOOPBACK_PROFILE
PROFILE_ENV = PROFILES_ENV
MODE_ENV = "RMW_FASTRTPS_PUBLICATION_MODE"
STALL_S = 0.050
CHURN_PERIOD_S, CHURN_LIFE_S = 0.5, 1.0
HANG_S = 10.0  # the publisher counts as hung this long after its run should have ended
N_IDLE = 3  # idle nodes in the graph besides the publisher and its steady subscriber
LAUNCH_PREFIX: dict[str, list[str]] = {}  # role -> command prefix (e.g. strace), diagnosis


def transport_env(transport: str) -> dict[str, str]:
    """Environment for a transport: shm = rmw default; udp = the loopback UDP profile."""
    if transport == "shm":  # an empty profiles file: Fast DDS's own default, even where the
        return {PROFILE_ENV: ""}  # project's default transport is in os.environ
    if transport == "udp":
        return {PROFILE_ENV: str(UDP_PROFILE)}
    raise ValueError(f"unknown transport {transport!r}")


class Watchdog(threading.Thread):
    """Sleeps 1 ms at a time; records how late each wake-up is (GIL holds, scheduling)."""

    def __init__(self, log: Any = None) -> None:
        super().__init__(daemon=True)
        self.late: list[float] = []
        self.events: list[tuple[float, float]] = []  # (wall time, lateness) above 20 ms
        self.running = True
        self.log = log

    def run(self) -> None:
        while self.running:
            t0 = time.perf_counter()
            time.sleep(0.001)
            late = time.perf_counter() - t0 - 0.001
            self.late.append(late)
            if late > 0.020:
                self.events.append((time.time() - late, late))
                if self.log:
                    self.log(f"dog {time.time() - late:.6f} {late:.6f}")


def _stats_ms(xs: list[float] | np.ndarray) -> dict[str, float]:
    """p50, p99, max in ms and the count above STALL_S of values in seconds."""
    a = np.asarray(xs, dtype=float)
    if a.size == 0:
        return {"p50": math.nan, "p99": math.nan, "max": math.nan, "n_stall": 0.0}
    return {
        "p50": float(np.percentile(a, 50) * 1e3),
        "p99": float(np.percentile(a, 99) * 1e3),
        "max": float(a.max() * 1e3),
        "n_stall": float(np.count_nonzero(a > STALL_S)),
    }


def _stamp(msg: Any, t: float) -> None:
    """header.stamp = wall time t."""
    msg.header.stamp.sec = int(t)
    msg.header.stamp.nanosec = int(round((t - int(t)) * 1e9)) % 1_000_000_000


def run_pub(rate: float, duration: float, out: Path, wait_s: float = 30.0) -> int:
    """Publish images at `rate` for `duration` once the steady subscriber matched, timing
    publish(); subscribes to the newcomers' topic too. Prints "go" when the timed part
    starts; writes the figures to `out`."""
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import Image

    stop = Stop()
    faulthandler.register(signal.SIGUSR1, all_threads=True)  # the study asks when hung
    ctx, node, ex = ros_node("stall_pub")
    pub = node.create_publisher(Image, TOPIC, qos())
    node.create_subscription(PointStamped, PEER_TOPIC, lambda m: None, qos())
    msg = Image(height=SIZE, width=SIZE, encoding="mono8", is_bigendian=0, step=SIZE)
    msg.data = array.array("B", test_image().tobytes())
    dog = Watchdog()
    took: list[float] = []
    slow: list[tuple[float, float]] = []
    try:
        if not spin_until(
            ex, lambda: stop.done() or pub.get_subscription_count() > 0, time.monotonic() + wait_s
        ):
            return 1
        spin_until(ex, stop.done, time.monotonic() + SETTLE_S)
        dog.start()
        period = 1.0 / rate
        t0_mono, t0_wall = time.monotonic() + 0.01, time.time() + 0.01
        print("go", flush=True)
        for k in range(int(round(rate * duration))):
            if stop.done():
                break
            if k % 50 == 0:
                print(f"at {k}", flush=True)  # progress, for the study to see a hang
            due = t0_mono + k * period
            while (left := due - time.monotonic()) > 0.002:
                ex.spin_once(timeout_sec=left - 0.001)
            if left > 0:
                time.sleep(left)
            _stamp(msg, t0_wall + k * period)
            msg.header.frame_id = str(k)
            t = time.perf_counter()
            pub.publish(msg)
            dt = time.perf_counter() - t
            took.append(dt)
            if dt > 0.020:
                slow.append((time.time() - dt, dt))
        spin_until(ex, stop.done, time.monotonic() + 0.3)
    finally:
        dog.running = False
        dog.join(timeout=1.0)
        out.write_text(
            json.dumps(
                {
                    "sent": len(took),
                    "publish": _stats_ms(took),
                    "watchdog": _stats_ms(dog.late),
                    "slow_publish": slow,
                    "late_watchdog": dog.events,
                }
            )
        )
        close(ctx, node, ex)
    return 0


def run_sub(out: Path | None, max_s: float, idle: bool = False) -> int:
    """A steady subscriber of the images and of the newcomers' topic until stopped; with
    `out`, the image latencies and frames are written there. `idle`: a subscriber of a topic
    nobody publishes instead."""
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import Image

    stop = Stop()
    ctx, node, ex = ros_node("stall_sub")
    ks: list[int] = []
    lat: list[float] = []

    def on_image(m: Image) -> None:
        now = time.time()
        if out is not None:
            ks.append(int(m.header.frame_id))
            lat.append(now - (m.header.stamp.sec + m.header.stamp.nanosec * 1e-9))

    if idle:  # a node with no traffic but discovery's: its ports sit idle between joins
        node.create_subscription(PointStamped, IDLE_TOPIC, lambda m: None, qos())
    else:
        node.create_subscription(Image, TOPIC, on_image, qos())
        node.create_subscription(PointStamped, PEER_TOPIC, lambda m: None, qos())
    try:
        spin_until(ex, stop.done, time.monotonic() + max_s, 0.1)
    finally:
        if out is not None:
            out.write_text(json.dumps({"k": ks, "latency_s": lat}))
        close(ctx, node, ex)
    return 0


def run_peer(out: Path, rate: float, max_s: float) -> int:
    """A newcomer: joins (node, image subscription, a publisher of its own), publishes a
    PointStamped at `rate` from the start timing each publish(), with a watchdog thread.
    Lines go to `out` as they happen (it may be SIGKILLed): "init <s>", "joined <wall>",
    "pub|dog <wall> <s>" above 20 ms, "max <publish s> <watchdog s>" on a clean stop."""
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import Image

    t_start = time.perf_counter()
    stop = Stop()
    f = out.open("w", buffering=1)
    lock = threading.Lock()

    def log(line: str) -> None:
        with lock:
            f.write(line + "\n")

    ctx, node, ex = ros_node("stall_peer")
    pub = node.create_publisher(PointStamped, PEER_TOPIC, qos())
    node.create_subscription(Image, TOPIC, lambda m: None, qos())
    log(f"init {time.perf_counter() - t_start:.6f}")
    log(f"joined {time.time():.6f}")
    dog = Watchdog(log)
    dog.start()
    msg = PointStamped()
    worst = 0.0
    period = 1.0 / rate
    t0 = time.monotonic()
    try:
        k = 0
        while not stop.done() and time.monotonic() - t0 < max_s:
            due = t0 + k * period
            while (left := due - time.monotonic()) > 0.002:
                ex.spin_once(timeout_sec=left - 0.001)
            if left > 0:
                time.sleep(left)
            _stamp(msg, time.time())
            t = time.perf_counter()
            pub.publish(msg)
            dt = time.perf_counter() - t
            worst = max(worst, dt)
            if dt > 0.020:
                log(f"pub {time.time() - dt:.6f} {dt:.6f}")
            k += 1
    finally:
        dog.running = False
        dog.join(timeout=1.0)
        log(f"max {worst:.6f} {max(dog.late, default=0.0):.6f}")
        f.close()
        close(ctx, node, ex)
    return 0


def _end(p: subprocess.Popen, sig: int, grace: float = 3.0) -> None:
    """Send `sig` to one process we started; SIGKILL if it is still there after `grace`."""
    if p.poll() is None:
        p.send_signal(sig)
    try:
        p.wait(timeout=grace)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait(timeout=5.0)


def _read_line(p: subprocess.Popen, timeout: float) -> str:
    """One line of a child's stdout, or "" after `timeout` s."""
    if p.stdout is None:
        raise ValueError("the child's stdout is not a pipe")
    ready, _, _ = select.select([p.stdout], [], [], timeout)
    return p.stdout.readline().strip() if ready else ""


def _attribute(t: float, events: list[tuple[float, str]]) -> str:
    """The churn events last before wall time `t`, one of each kind, as 'kind+ms'."""
    last: dict[str, float] = {}
    for te, kind in events:
        if te <= t + 0.005:
            last[kind] = te
    return (
        "/".join(
            f"{k}+{(t - te) * 1e3:.0f}"
            for k, te in sorted(last.items(), key=lambda kv: -kv[1])
            if t - te < 2.0
        )
        or "no churn event"
    )


def _read_peer(log: Path) -> dict[str, Any]:
    """A newcomer's log: init s, join time, publish()/watchdog events above 20 ms, maxima."""
    r: dict[str, Any] = {"init": math.nan, "joined": None, "pub": [], "dog": [], "max": None}
    try:
        lines = log.read_text().splitlines()
    except OSError:
        return r
    for line in lines:
        w = line.split()
        try:
            if w[0] == "init":
                r["init"] = float(w[1])
            elif w[0] == "joined":
                r["joined"] = float(w[1])
            elif w[0] in ("pub", "dog"):
                r[w[0]].append((float(w[1]), float(w[2])))
            elif w[0] == "max":
                r["max"] = (float(w[1]), float(w[2]))
        except (IndexError, ValueError):  # a line cut short by SIGKILL
            continue
    return r


def _read_json(path: Path, default: dict) -> dict:
    """A process's JSON figures, or `default` if it wrote none (or not whole)."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return default


def _diagnose_hang(p: subprocess.Popen, tmp: Path, silent_s: float, frame: int) -> dict:
    """The publisher did not finish: its Python stacks (faulthandler, SIGUSR1) and, with gdb,
    the native stack of its main thread; the process is left for the caller to end."""
    p.send_signal(signal.SIGUSR1)
    time.sleep(0.5)
    native = ""
    if shutil.which("gdb"):
        try:
            native = subprocess.run(
                ["gdb", "-p", str(p.pid), "-batch", "-ex", "thread 1", "-ex", "bt 40"],
                capture_output=True,
                text=True,
                timeout=60.0,
                stdin=subprocess.DEVNULL,
            ).stdout
        except subprocess.TimeoutExpired:
            native = "(gdb timed out)"
    frames = [ln for ln in native.splitlines() if ln.startswith("#")]
    dds = [f for f in frames if "eprosima" in f or "fastrtps" in f.lower()]
    (tmp.parent / f"{tmp.name}-hang.txt").write_text(
        native + "\n--- python ---\n" + (tmp / "pub.err").read_text(errors="replace")
    )
    return {
        "silent_s": silent_s,
        "frame": frame,
        "native_top": [" ".join(f.split()[3:5]) if " in " in f else f for f in dds[:6]],
        "dump": str(tmp.parent / f"{tmp.name}-hang.txt"),
    }


def run_config(
    transport: str, mode: str, executor: str, seconds: float, domain: int, n_idle: int = N_IDLE
) -> dict[str, Any]:
    """One configuration: the publisher, a steady subscriber recording latencies, `n_idle`
    idle nodes, and a newcomer started every CHURN_PERIOD_S for `seconds`, each ended
    CHURN_LIFE_S after its start (SIGKILL and SIGINT alternately)."""
    from vs_bringup.shm import remove_stale

    env = child_env(domain, {**transport_env(transport), MODE_ENV: mode, EXECUTOR_ENV: executor})
    tmp = Path(tempfile.mkdtemp(prefix="vs-stalls-"))

    def cmd(role: str) -> list[str]:
        """The command line of a process of the study."""
        return [*LAUNCH_PREFIX.get(role, []), sys.executable, "-m", "bench.stalls", role]

    life = str(seconds + 30.0)
    quiet: dict[str, Any] = {"stdin": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env}
    steady: list[subprocess.Popen] = []
    pub: subprocess.Popen | None = None
    hung: dict[str, Any] | None = None
    churn: list[tuple[float, subprocess.Popen, Path]] = []
    events: list[tuple[float, str]] = []  # (wall time, start / join / kill / int)
    try:
        for j in range(1 + n_idle):
            what = ["--out", str(tmp / "steady.json")] if j == 0 else ["--idle"]
            steady.append(
                subprocess.Popen(
                    [*cmd("sub"), *what, "--max-s", life], stdout=subprocess.DEVNULL, **quiet
                )
            )
        pub_err = (tmp / "pub.err").open("w")
        pub = subprocess.Popen(
            [*cmd("pub"), "--duration", str(seconds), "--out", str(tmp / "pub.json")],
            stdout=subprocess.PIPE,
            text=True,
            stdin=subprocess.DEVNULL,
            stderr=pub_err,
            env=env,
        )
        if _read_line(pub, 40.0) != "go":
            raise RuntimeError(f"{transport}/{mode}/{executor}: the publisher did not start")
        progress = [time.monotonic(), 0]  # when the publisher last reported, and its frame

        def follow(stream: Any) -> None:
            for line in stream:
                if line.startswith("at "):
                    progress[:] = [time.monotonic(), int(line.split()[1])]

        threading.Thread(target=follow, args=(pub.stdout,), daemon=True).start()
        end = time.monotonic() + seconds - 0.3
        n = 0
        while time.monotonic() < end:
            tick = time.monotonic() + CHURN_PERIOD_S
            log = tmp / f"peer{n}.log"
            p = subprocess.Popen(
                [*cmd("peer"), "--out", str(log), "--max-s", "10"],
                stdout=subprocess.DEVNULL,
                **quiet,
            )
            events.append((time.time(), "start"))
            churn.append((time.monotonic(), p, log))
            n += 1
            for i, (started, q, _) in enumerate(churn):
                if q.poll() is None and time.monotonic() - started >= CHURN_LIFE_S:
                    kind = "kill" if i % 2 == 0 else "int"
                    events.append((time.time(), kind))
                    q.send_signal(signal.SIGKILL if kind == "kill" else signal.SIGINT)
            time.sleep(max(0.0, tick - time.monotonic()))
        try:
            pub.wait(timeout=HANG_S + 1.0)
        except subprocess.TimeoutExpired:
            hung = _diagnose_hang(pub, tmp, time.monotonic() - progress[0], int(progress[1]))
    finally:
        for _, q, _ in churn:
            _end(q, signal.SIGINT)
        for proc in (pub, *steady):
            if proc is not None:
                _end(proc, signal.SIGINT, 5.0)
        if pub is not None:
            pub_err.close()
        remove_stale()
    peers = [_read_peer(log) for _, _, log in churn]
    events += [(r["joined"], "join") for r in peers if r["joined"] is not None]
    events.sort()
    res = _read_json(tmp / "pub.json", {})
    rcv = _read_json(tmp / "steady.json", {"k": [], "latency_s": []})
    shutil.rmtree(tmp, ignore_errors=True)
    if hung is not None or not res:  # no figures from the publisher: it was killed
        nan = _stats_ms([])
        res = {"sent": 0, "publish": nan, "watchdog": nan, "slow_publish": [], "late_watchdog": []}
    res["hung"] = hung
    sent = int(res["sent"])
    res["delivery"] = _stats_ms(rcv["latency_s"])
    res["lost"] = sent - len({k for k in rcv["k"] if k < sent})
    res["joins"] = sum(1 for r in peers if r["joined"] is not None)
    res["stall_causes"] = [
        f"{dt * 1e3:.0f}ms@{_attribute(t, events)}"
        for t, dt in res.pop("slow_publish")
        if dt > STALL_S
    ]
    res["late_causes"] = [
        f"{dt * 1e3:.0f}ms@{_attribute(t, events)}"
        for t, dt in res.pop("late_watchdog")
        if dt > STALL_S
    ]
    # newcomers: the maxima of those stopped cleanly, the events above 20 ms of all
    pub_all = [dt for r in peers for _, dt in r["pub"]] + [r["max"][0] for r in peers if r["max"]]
    dog_all = [dt for r in peers for _, dt in r["dog"]] + [r["max"][1] for r in peers if r["max"]]
    res["peers"] = {
        "publish_max": max(pub_all, default=math.nan) * 1e3,
        "publish_n_stall": sum(1 for r in peers for _, dt in r["pub"] if dt > STALL_S),
        "watchdog_max": max(dog_all, default=math.nan) * 1e3,
        "watchdog_n_stall": sum(1 for r in peers for _, dt in r["dog"] if dt > STALL_S),
        "init_median_s": float(np.nanmedian([r["init"] for r in peers] or [math.nan])),
        "init_max_s": float(np.nanmax([r["init"] for r in peers] or [math.nan])),
        "stalls_ms": sorted(
            (round(dt * 1e3) for r in peers for _, dt in r["pub"] if dt > STALL_S), reverse=True
        ),
    }
    return res


CONFIGS = [
    (t, m, e)
    for t in ("shm", "udp")
    for m in ("SYNCHRONOUS", "ASYNCHRONOUS")
    for e in ("events", "single")
]


def study(seconds: float, floor_seconds: float, domain_base: int) -> dict[str, Any]:
    """Every configuration, alternating transports run by run, then the floor chain."""
    results: dict[str, Any] = {"stalls": {}, "floor": {}}
    order = sorted(CONFIGS, key=lambda c: (c[1], c[2], c[0]))  # shm, udp next to each other
    for i, (t, m, e) in enumerate(order):
        try:
            r = run_config(t, m, e, seconds, domain_base + i)
        except RuntimeError as exc:  # a publisher that never started: say so, go on
            results["stalls"][f"{t}/{m}/{e}"] = {"error": str(exc)}
            print(f"{t:9s} {m:12s} {e:8s}   | not measured: {exc}", flush=True)
            continue
        results["stalls"][f"{t}/{m}/{e}"] = r
        _print_stall_row(t, m, e, r)
    print()
    print(
        f"floor chain (bench.floor) at 500 Hz, {floor_seconds:g} s: transport mode "
        "executor, latency p50 / p99 / max ms, lost / sent"
    )
    floors = [(t, m, "events") for m in ("SYNCHRONOUS", "ASYNCHRONOUS") for t in ("shm", "udp")]
    for j, (t, m, e) in enumerate([*floors, ("udp", "SYNCHRONOUS", "single")]):
        env = {**transport_env(t), MODE_ENV: m, EXECUTOR_ENV: e}
        f = measure_floor(500.0, floor_seconds, domain_base + len(order) + j, env)
        results["floor"][f"{t}/{m}/{e}"] = f
        print(
            f"  {t:3s} {m:12s} {e:6s} {f['p50_ms']:6.2f} {f['p99_ms']:7.2f} {f['max_ms']:8.2f}"
            f"   {f['lost']:.0f} / {f['sent']:.0f}",
            flush=True,
        )
    return results


HEADER = (
    "                                  | publisher (500 Hz images)                         "
    "    | newcomers (100 Hz publish)\n"
    "transport mode         executor   | publish() ms p50  p99    max >50ms | watchdog max"
    " >50ms | delivery p99  max  lost | n  publish() max >50ms | watchdog max >50ms | init"
    " max s"
)


def _print_stall_row(t: str, m: str, e: str, r: dict[str, Any]) -> None:
    """One line of the stall table, and the stalls' causes below it."""
    p, w, d, q = r["publish"], r["watchdog"], r["delivery"], r["peers"]
    hung = r.get("hung")
    pmax = f">{hung['silent_s'] * 1e3:.0f}" if hung else f"{p['max']:.0f}"
    print(
        f"{t:9s} {m:12s} {e:8s}   | {p['p50']:15.2f} {p['p99']:4.1f} {pmax:>6s} "
        f"{p['n_stall']:5.0f} | {w['max']:12.0f} {w['n_stall']:5.0f} | {d['p99']:12.1f} "
        f"{d['max']:4.0f} {r['lost']:5d} | {r['joins']:2d} {q['publish_max']:13.0f} "
        f"{q['publish_n_stall']:5d} | {q['watchdog_max']:12.0f} {q['watchdog_n_stall']:5d} | "
        f"{q['init_max_s']:10.2f}",
        flush=True,
    )
    if hung:
        print(
            f"    publisher HUNG: no progress for {hung['silent_s']:.1f} s from frame "
            f"{hung['frame']}, killed; main thread in {' < '.join(hung['native_top'][:4])} "
            f"(stacks: {hung['dump']})"
        )
    causes = r["stall_causes"] + [f"watchdog {c}" for c in r["late_causes"]]
    if causes:
        print(f"    publisher stalls > 50 ms, ms after the last churn events: {', '.join(causes)}")
    if q["stalls_ms"]:
        print(f"    newcomer publish() stalls > 50 ms: {q['stalls_ms']} ms")


def main(argv: list[str] | None = None) -> int:
    """The study (default), or one of its processes (pub, sub, peer)."""
    ap = argparse.ArgumentParser(prog="python -m bench.stalls")
    ap.add_argument("role", nargs="?", default="study", choices=["study", "pub", "sub", "peer"])
    ap.add_argument("--seconds", type=float, default=10.0, help="churn per configuration")
    ap.add_argument("--floor-seconds", type=float, default=5.0)
    ap.add_argument("--domain-base", type=int, default=158, help="uses 13 domains from here")
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--rate", type=float, default=500.0)
    ap.add_argument("--out", type=Path)
    ap.add_argument("--max-s", type=float, default=60.0)
    ap.add_argument("--json", type=Path, help="write the study's figures here")
    ap.add_argument("--idle", action="store_true", help="sub: subscribe to an idle topic")
    args = ap.parse_args(argv)
    if args.role == "pub":
        return run_pub(args.rate, args.duration, args.out)
    if args.role == "sub":
        return run_sub(args.out, args.max_s, args.idle)
    if args.role == "peer":
        return run_peer(args.out, 100.0, args.max_s)
    print(
        f"publisher 500 Hz 256x256 mono8, reliable keep last 1, a steady subscriber, {N_IDLE} "
        f"idle nodes; a newcomer started every {CHURN_PERIOD_S} s, ended {CHURN_LIFE_S} s "
        f"later (SIGKILL/SIGINT alternately); {args.seconds:g} s per configuration"
    )
    print(HEADER, flush=True)
    res = study(args.seconds, args.floor_seconds, args.domain_base)
    if args.json:
        args.json.write_text(json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
