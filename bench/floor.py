"""The floor: the latency of a bare chain of rclpy processes, nothing of the project in it.

source (256x256 mono8 Image at `rate`, absolute deadlines start + k T, stamp = the frame
instant, wall clock) -> moments (cv2.moments, PointStamped) -> joints (JointState) -> receiver
(receive time - stamp per message, frames missing). Every hop: reliable, keep last 1, on
rclpy.experimental.EventsExecutor (VS_FLOOR_EXECUTOR=single: SingleThreadedExecutor).
Each process is `python -m bench.floor ROLE ...`; `measure_floor` runs the chain.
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
from typing import TYPE_CHECKING, Any

import numpy as np

from vs_common.scheduling import RT_PRIORITY_ENV, realtime_priority

if TYPE_CHECKING:  # rclpy is imported where a node is made
    from rclpy.executors import Executor

IMAGE, POINT, JOINTS = "/floor/image", "/floor/point", "/floor/joints"
SIZE = 256
EXECUTOR_ENV = "VS_FLOOR_EXECUTOR"  # events (default) or single
SETTLE_S = 0.5  # after the source's publisher matched: reliable matching completes both ways


def child_env(domain: int, extra: dict[str, str] | None = None) -> dict[str, str]:
    """os.environ plus `extra`, on `domain`, discovery always on this host only, with the
    repository's root on PYTHONPATH (the bench is not installed: `python -m bench.floor`)."""
    env = {**os.environ, **(extra or {})}
    root = str(Path(__file__).resolve().parent.parent)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH", "")) if p)
    env["ROS_DOMAIN_ID"] = str(domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return env


class Stop:
    """SIGINT/SIGTERM set `requested`; `parent_gone` is true once the starter died."""

    def __init__(self) -> None:
        self.requested = False
        self.parent = os.getppid()
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._on_signal)

    def _on_signal(self, signum: int, frame: object) -> None:
        self.requested = True

    def done(self) -> bool:
        """Asked to stop, or orphaned."""
        return self.requested or os.getppid() != self.parent


def qos() -> Any:
    """Reliable, keep last 1, volatile: every hop of the chain."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE
    )


def ros_node(name: str) -> tuple[Any, Any, Any]:
    """(context, node, executor) with no rclpy signal handlers; the executor from the env."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    ctx = rclpy.Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(name, context=ctx)
    ex: Executor
    if os.environ.get(EXECUTOR_ENV, "events") == "single":
        from rclpy.executors import SingleThreadedExecutor

        ex = SingleThreadedExecutor(context=ctx)
    else:
        from rclpy.experimental import EventsExecutor

        ex = EventsExecutor(context=ctx)
    ex.add_node(node)
    return ctx, node, ex


def close(ctx: Any, node: Any, ex: Any) -> None:
    """Destroy the node, shut the executor and context down."""
    import rclpy

    ex.remove_node(node)
    node.destroy_node()
    ex.shutdown(timeout_sec=1.0)
    rclpy.try_shutdown(context=ctx)


def spin_until(ex: Any, done: Any, deadline: float, step: float = 0.05) -> bool:
    """spin_once until `done()` or the monotonic `deadline`; whether `done()` came true."""
    while not done():
        left = deadline - time.monotonic()
        if left <= 0:
            return False
        ex.spin_once(timeout_sec=min(step, left))
    return True


def test_image() -> np.ndarray:
    """A 256x256 mono8 frame: a Gaussian marker on a dark, slightly noisy background."""
    ys, xs = np.indices((SIZE, SIZE), dtype=np.float64)
    blob = 200.0 * np.exp(-((xs - 120.5) ** 2 + (ys - 130.25) ** 2) / (2 * 6.0**2))
    noise = np.random.default_rng(0).integers(0, 8, (SIZE, SIZE))
    return np.clip(blob + noise, 0, 255).astype(np.uint8)


def run_source(rate: float, duration: float, out: Path, wait_s: float = 30.0) -> int:
    """Publish rate*duration frames at start + k T once a subscriber matched; write counts."""
    import array

    from sensor_msgs.msg import Image

    stop = Stop()
    ctx, node, ex = ros_node("floor_source")
    pub = node.create_publisher(Image, IMAGE, qos())
    msg = Image(height=SIZE, width=SIZE, encoding="mono8", is_bigendian=0, step=SIZE)
    msg.data = array.array("B", test_image().tobytes())
    n = int(round(rate * duration))
    period = 1.0 / rate
    sent, late = 0, []
    try:
        if not spin_until(
            ex, lambda: stop.done() or pub.get_subscription_count() > 0, time.monotonic() + wait_s
        ):
            print("floor source: no subscriber", file=sys.stderr)
            return 1
        spin_until(ex, stop.done, time.monotonic() + SETTLE_S)
        t0_mono, t0_wall = time.monotonic() + 0.01, time.time() + 0.01
        for k in range(n):
            if stop.done():
                break
            due = t0_mono + k * period
            left = due - time.monotonic()
            if left > 0:
                time.sleep(left)
            stamp = t0_wall + k * period
            msg.header.stamp.sec = int(stamp)
            msg.header.stamp.nanosec = int(round((stamp - int(stamp)) * 1e9)) % 1_000_000_000
            msg.header.frame_id = str(k)
            late.append(time.monotonic() - due)
            pub.publish(msg)
            sent += 1
        # the last sample may need a reliable resend: linger before leaving
        spin_until(ex, stop.done, time.monotonic() + 0.5)
    finally:
        lat = np.array(late or [math.nan]) * 1e3
        out.write_text(
            json.dumps(
                {
                    "sent": sent,
                    "late_p99_ms": float(np.percentile(lat, 99)),
                    "late_max_ms": float(np.max(lat)),
                }
            )
        )
        close(ctx, node, ex)
    return 0


def run_relay(role: str, wait_s: float = 30.0, max_s: float = 120.0) -> int:
    """moments: Image -> PointStamped (cv2.moments); joints: PointStamped -> JointState.

    The subscription is made only after the publisher matched its consumer, so a source
    that sees a subscriber sees a connected chain downstream."""
    import cv2
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import Image, JointState

    stop = Stop()
    ctx, node, ex = ros_node(f"floor_{role}")
    end = time.monotonic() + max_s
    try:
        if role == "moments":
            pub = node.create_publisher(PointStamped, POINT, qos())

            def on_image(m: Image) -> None:
                img = np.frombuffer(m.data, np.uint8).reshape(m.height, m.step)
                mo = cv2.moments(img)
                out = PointStamped(header=m.header)
                if mo["m00"] > 0:
                    out.point.x, out.point.y = mo["m10"] / mo["m00"], mo["m01"] / mo["m00"]
                pub.publish(out)

            in_type, in_topic, cb = Image, IMAGE, on_image
        else:
            pub = node.create_publisher(JointState, JOINTS, qos())

            def on_point(m: PointStamped) -> None:
                pub.publish(JointState(header=m.header, position=[m.point.x, m.point.y]))

            in_type, in_topic, cb = PointStamped, POINT, on_point
        if not spin_until(
            ex, lambda: stop.done() or pub.get_subscription_count() > 0, time.monotonic() + wait_s
        ):
            return 1
        node.create_subscription(in_type, in_topic, cb, qos())
        spin_until(ex, stop.done, end, 0.1)
    finally:
        close(ctx, node, ex)
    return 0


def run_receiver(out: Path, max_s: float = 120.0) -> int:
    """Record (frame, receive time - stamp) for each JointState until stopped; write them."""
    from sensor_msgs.msg import JointState

    stop = Stop()
    ctx, node, ex = ros_node("floor_receiver")
    ks: list[int] = []
    lat: list[float] = []

    def on_joints(m: JointState) -> None:
        now = time.time()
        ks.append(int(m.header.frame_id))
        lat.append(now - (m.header.stamp.sec + m.header.stamp.nanosec * 1e-9))

    node.create_subscription(JointState, JOINTS, on_joints, qos())
    try:
        spin_until(ex, stop.done, time.monotonic() + max_s, 0.1)
    finally:
        out.write_text(json.dumps({"k": ks, "latency_s": lat}))
        close(ctx, node, ex)
    return 0


def _stop(procs: list[subprocess.Popen], grace: float = 5.0) -> None:
    """SIGINT each still running, SIGKILL after `grace` s; stale Fast DDS files removed."""
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    deadline = time.monotonic() + grace
    killed = False
    for p in procs:
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5.0)
            killed = True
    if killed:
        from vs_bringup.shm import remove_stale

        remove_stale()


def _read_json(path: Path, default: dict) -> dict:
    """The JSON a chain process wrote, or `default` if it wrote none (or not whole)."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return default


def summarize(sent: int, ks: list[int], latency_s: list[float]) -> dict[str, float]:
    """p50/p99/max latency (ms) over the frames received, lost = frames of 0..sent-1 missing."""
    got = {k for k in ks if 0 <= k < sent}
    lat = np.asarray(latency_s, dtype=float) * 1e3
    pct = (lambda q: float(np.percentile(lat, q))) if lat.size else (lambda q: math.nan)
    return {
        "p50_ms": pct(50),
        "p99_ms": pct(99),
        "max_ms": float(lat.max()) if lat.size else math.nan,
        "lost": float(sent - len(got)),
        "sent": float(sent),
        "received": float(len(ks)),
    }


def minute_p99(ks: list[int], latency_s: list[float], rate_hz: float) -> list[float]:
    """The latency p99 (ms) of each full minute of frames (frame k at k / rate_hz s)."""
    if not ks:
        return []
    minute = np.asarray(ks) // int(60 * rate_hz)
    lat = np.asarray(latency_s, dtype=float) * 1e3
    full = int(max(ks) // int(60 * rate_hz))
    return [float(np.percentile(lat[minute == m], 99)) for m in range(full) if (minute == m).any()]


def measure_floor(
    rate_hz: float, duration_s: float, domain: int, env_extra: dict | None = None
) -> dict:
    """Run the chain on `domain` (discovery on this host only) for `duration_s` at `rate_hz`;
    `env_extra` is added to every process's environment. Returns p50_ms, p99_ms, max_ms,
    lost, sent, received (and the source's own lateness, source_late_p99_ms / _max_ms)."""
    env = child_env(domain, env_extra)
    tmp = Path(tempfile.mkdtemp(prefix="vs-floor-"))
    cmd = [sys.executable, "-m", "bench.floor"]
    max_s = str(duration_s + 60.0)
    procs: list[subprocess.Popen] = []
    src_out, rcv_out = tmp / "source.json", tmp / "receiver.json"

    def start(*args: str) -> subprocess.Popen:
        p = subprocess.Popen(
            [*cmd, *args],
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=(tmp / f"{args[0]}.log").open("w"),
        )
        procs.append(p)
        return p

    try:
        start("receiver", "--out", str(rcv_out), "--max-s", max_s)
        start("joints", "--max-s", max_s)
        start("moments", "--max-s", max_s)
        src = start(
            "source", "--rate", str(rate_hz), "--duration", str(duration_s), "--out", str(src_out)
        )
        src.wait(timeout=duration_s + 45.0)
        time.sleep(0.3)  # the last frames through the relays
    finally:
        _stop(procs)
        sent = _read_json(src_out, {"sent": 0})
        rcv = _read_json(rcv_out, {"k": [], "latency_s": []})
        shutil.rmtree(tmp, ignore_errors=True)
    res: dict[str, Any] = summarize(int(sent["sent"]), rcv["k"], rcv["latency_s"])
    res["minute_p99_ms"] = minute_p99(rcv["k"], rcv["latency_s"], rate_hz)
    res["source_late_p99_ms"] = float(sent.get("late_p99_ms", math.nan))
    res["source_late_max_ms"] = float(sent.get("late_max_ms", math.nan))
    return res


def main(argv: list[str] | None = None) -> int:
    """A chain process (source, moments, joints, receiver), or `measure` to run the chain."""
    ap = argparse.ArgumentParser(prog="python -m bench.floor")
    ap.add_argument("role", choices=["source", "moments", "joints", "receiver", "measure"])
    ap.add_argument("--rate", type=float, default=500.0)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--out", type=Path)
    ap.add_argument("--max-s", type=float, default=120.0, help="a relay's longest life")
    ap.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0")))
    args = ap.parse_args(argv)
    if args.role != "measure":  # the loop's nodes' scheduling, when the bench gives it
        realtime_priority(os.environ.get(RT_PRIORITY_ENV))
    if args.role == "source":
        return run_source(args.rate, args.duration, args.out)
    if args.role in ("moments", "joints"):
        return run_relay(args.role, max_s=args.max_s)
    if args.role == "receiver":
        return run_receiver(args.out, args.max_s)
    print(json.dumps(measure_floor(args.rate, args.duration, args.domain)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
