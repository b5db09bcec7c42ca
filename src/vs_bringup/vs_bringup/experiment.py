"""Start an experiment node (ident, calibrate) and read its result the way a stack does: a call
of its `<name>/start` service (std_srvs/Trigger), its JSON on the latched `<name>/result`.

`vs launch ident|calibrate` uses this client; a stack's own node does the same.
"""

from __future__ import annotations

import json
import os
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from std_msgs.msg import String


class ExperimentClient:
    """In its own rclpy context and thread: starts `name` once its service is up, keeps the
    result when it comes. `close()` ends the thread and the context."""

    def __init__(self, name: str, namespace: str = "", timeout: float = 60.0) -> None:
        import rclpy
        from rclpy.signals import SignalHandlerOptions
        from std_msgs.msg import String
        from std_srvs.srv import Trigger

        from vs_common.qos import profile
        from vs_common.transport import default_transport

        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        default_transport(os.environ)
        self.name, self.timeout = name, timeout
        self.result: dict | None = None
        self.started: str | None = None  # the start service's answer
        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(
            f"vs_launch_{name}", namespace=namespace or "/", context=self.context
        )
        self.node.create_subscription(String, f"{name}/result", self.on_result, profile("latched"))
        self.client = self.node.create_client(Trigger, f"{name}/start")
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self.run, daemon=True)
        self.thread.start()

    def on_result(self, msg: String) -> None:
        try:
            self.result = json.loads(msg.data)
        except ValueError:
            self.result = {"ok": False, "error": "the result was not JSON"}

    def run(self) -> None:
        from std_srvs.srv import Trigger

        deadline = time.monotonic() + self.timeout
        future = None
        while not self.stop.is_set() and self.context.ok():
            self.executor.spin_once(timeout_sec=0.05)
            if future is None and self.client.service_is_ready():
                future = self.client.call_async(Trigger.Request())
            elif future is None and time.monotonic() > deadline:
                self.started = "no start service appeared"
            if future is not None and future.done() and self.started is None:
                res = future.result()
                self.started = "started" if res.success else f"refused: {res.message}"

    def wait_result(self, timeout: float) -> dict | None:
        """The result, waiting up to `timeout` s for it (it may still be in flight)."""
        deadline = time.monotonic() + timeout
        while self.result is None and time.monotonic() < deadline:
            time.sleep(0.05)
        return self.result

    def close(self) -> None:
        self.stop.set()
        self.thread.join(timeout=2.0)
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def launch_experiment(
    graph: str, run: Callable[[], int], namespace: str = ""
) -> tuple[int, dict | None, str | None]:
    """Run a graph with an experiment node (`run()` starts it and returns its exit status)
    while a client starts the experiment through its service and keeps its result:
    (exit status, the result or None, what the start service answered)."""
    client = ExperimentClient(graph, namespace)
    try:
        code = run()
        return code, client.wait_result(3.0), client.started
    finally:
        client.close()
