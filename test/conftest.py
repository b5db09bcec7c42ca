"""Graph-test helpers: node processes with bounded lifetimes, always stopped, on a private
DDS domain per test, and an in-process rclpy peer to publish and collect messages."""

from __future__ import annotations

import itertools
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent
_domains = itertools.count(int(os.environ.get("ROS_DOMAIN_ID", "1")) % 50 + 110)


@pytest.fixture
def ros_domain(monkeypatch) -> int:
    """A DDS domain of this test alone (ids 110-159; LOCALHOST discovery)."""
    domain = next(_domains) % 50 + 110
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return domain


class Processes:
    """Started node processes; every one is stopped (SIGINT, then SIGKILL) at teardown."""

    def __init__(self) -> None:
        self.procs: list[subprocess.Popen] = []

    def start(self, exe: str, *ros_args: str, log: Path | None = None) -> subprocess.Popen:
        cmd = [str(BIN / exe), "--ros-args", *ros_args]
        out = open(log, "w") if log else subprocess.DEVNULL  # noqa: SIM115
        p = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, text=True)
        self.procs.append(p)
        return p

    def stop_all(self) -> None:
        for p in self.procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        deadline = time.monotonic() + 5.0
        for p in self.procs:
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=5.0)


@pytest.fixture
def processes(ros_domain) -> Iterator[Processes]:
    procs = Processes()
    try:
        yield procs
    finally:
        procs.stop_all()


class Peer:
    """An rclpy node in the test process, on its own context."""

    def __init__(self) -> None:
        import rclpy

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("test_peer", context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, done: Callable[[], bool], timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if done():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return done()

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


@pytest.fixture
def peer(ros_domain) -> Iterator[Peer]:
    p = Peer()
    try:
        yield p
    finally:
        p.close()
