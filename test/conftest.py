"""Graph-test helpers: node processes with bounded lifetimes, always stopped, on a private
DDS domain per test, and an in-process rclpy peer to publish and collect messages."""

from __future__ import annotations

import itertools
import os
import time
from collections.abc import Callable, Iterator

import pytest

from vs_bringup.processes import BIN, Processes

__all__ = ["BIN", "Processes"]
_domains = itertools.count(int(os.environ.get("ROS_DOMAIN_ID", "1")) % 50 + 110)


@pytest.fixture
def ros_domain(monkeypatch) -> int:
    """A DDS domain of this test alone (ids 110-159; LOCALHOST discovery)."""
    domain = next(_domains) % 50 + 110
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return domain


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
