"""Node plumbing: ranged parameters, per-topic QoS parameters, stamps, and a clean `main`."""

from __future__ import annotations

import gc
import math
import os
import signal
import sys
import threading
from collections.abc import Callable, Sequence

import rclpy
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node

from .qos import PROFILES, profile
from .scheduling import RT_PRIORITY_ENV, realtime_priority


class StartupError(Exception):
    """A node cannot start (bad parameter, missing device); main() prints it and exits 2."""


def declare(
    node: Node,
    name: str,
    default: object,
    description: str,
    lo: float | None = None,
    hi: float | None = None,
    choices: Sequence[str] | None = None,
    read_only: bool = True,
) -> object:
    """Declare a parameter with a descriptor (range or choices) and return its value.

    Read-only unless the node applies changes at runtime (read_only=False: the node's
    on-set-parameters callback validates and applies them; list them in the node's
    RUNTIME_PARAMETERS): no parameter is accepted and then ignored. Out-of-range or unknown
    values given at start-up raise StartupError with one line.
    """
    desc = ParameterDescriptor(description=description, read_only=read_only)
    if choices:
        desc.additional_constraints = "one of: " + ", ".join(choices)
    if lo is not None and hi is not None:
        if isinstance(default, bool):
            pass
        elif isinstance(default, int):
            desc.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
        elif isinstance(default, float):
            desc.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]
    try:
        value = node.declare_parameter(name, default, desc).value
    except Exception as exc:  # rclpy raises several exception types here
        raise StartupError(f"parameter '{name}': {str(exc).splitlines()[0]}") from None
    if choices and value not in choices:
        raise StartupError(f"parameter '{name}' must be one of {', '.join(choices)}, got '{value}'")
    return value


def warn_unknown_parameters(node: Node) -> list[str]:
    """Log, once at start-up, every parameter override this node did not declare."""
    overrides = getattr(node, "_parameter_overrides", {}) or {}
    unknown = sorted(k for k in overrides if not node.has_parameter(k))
    for name in unknown:
        node.get_logger().warn(
            f"unknown parameter '{name}' ignored (not a parameter of {node.get_name()})"
        )
    return unknown


def declare_qos(node: Node, key: str, default: str) -> object:
    """A `qos.<key>` parameter naming a profile; returns the QoSProfile."""
    name = declare(
        node,
        f"qos.{key}",
        default,
        f"QoS profile of the {key} topic",
        choices=PROFILES,
        read_only=True,
    )
    return profile(str(name))


def reject_choices(
    params: Sequence[rclpy.parameter.Parameter], allowed: dict[str, Sequence[str]]
) -> SetParametersResult:
    """Runtime check of choice parameters (ranges are checked by rclpy itself)."""
    for p in params:
        if p.name in allowed and p.value not in allowed[p.name]:
            return SetParametersResult(
                successful=False,
                reason=f"{p.name} must be one of {', '.join(allowed[p.name])}",
            )
    return SetParametersResult(successful=True)


def to_stamp(seconds: float) -> Time:
    """builtin_interfaces/Time from seconds."""
    sec = math.floor(seconds)
    return Time(sec=int(sec), nanosec=int(round((seconds - sec) * 1e9)) % 1_000_000_000)


def from_stamp(stamp: Time) -> float:
    """Seconds from builtin_interfaces/Time."""
    return stamp.sec + stamp.nanosec * 1e-9


class GuardedCallbacks:
    """Mixin for nodes: every subscription, timer and service callback is guarded.

    An exception in a callback is logged in one line (at most once a second per text) and the
    node keeps running. Without this, rclpy's EventsExecutor (7.1) hangs the process at full CPU
    on a callback exception, deaf even to SIGTERM.
    """

    def _guard(self, callback: Callable, what: str, service: bool = False) -> Callable:
        def guarded(*args: object) -> object:
            try:
                return callback(*args)
            except Exception as exc:  # noqa: BLE001 - the boundary where errors become logs
                self.report("error", f"{what} failed: {type(exc).__name__}: {exc}")
                return args[-1] if service else None  # a service answers its default response

        return guarded

    def create_subscription(self, msg_type, topic, callback, *args, **kw):  # noqa: ANN001, ANN201
        return super().create_subscription(  # type: ignore[misc]
            msg_type, topic, self._guard(callback, f"callback on {topic}"), *args, **kw
        )

    def create_timer(self, period, callback, *args, **kw):  # noqa: ANN001, ANN201
        return super().create_timer(  # type: ignore[misc]
            period, self._guard(callback, "timer"), *args, **kw
        )

    def create_service(self, srv_type, name, callback, *args, **kw):  # noqa: ANN001, ANN201
        return super().create_service(  # type: ignore[misc]
            srv_type, name, self._guard(callback, f"service {name}"), *args, **kw
        )

    def report(self, level: str, text: str, period: float = 1.0, key: str | None = None) -> None:
        """Log `text` at most once per `period` s for each distinct `key` (default: the text)."""
        import time

        last = self.__dict__.setdefault("_reported", {})
        now = time.monotonic()
        key = text if key is None else key
        if now - last.get(key, -math.inf) >= period:
            last[key] = now
            getattr(self.get_logger(), level)(text)  # type: ignore[attr-defined]


class CommandAnswer:
    """Publishes commands stamped with their frame, and answers a frame the lockstep sim
    resends (same stamp: its command was lost) with the command already sent for it."""

    def __init__(self, publisher: object) -> None:
        self.publisher = publisher
        self.last: object | None = None

    def send(self, msg: object) -> None:
        """Publish `msg` (header.stamp = its frame's) and remember it."""
        self.publisher.publish(msg)  # type: ignore[attr-defined]
        self.last = msg

    def repeated(self, stamp: float) -> bool:
        """True, and the command sent again, when `stamp` is the last command's frame."""
        if self.last is None or from_stamp(self.last.header.stamp) != stamp:  # type: ignore[attr-defined]
            return False
        self.publisher.publish(self.last)  # type: ignore[attr-defined]
        return True


class VsNode(GuardedCallbacks, Node):
    """A node that can end its own run: call `finish(code)` from any callback."""

    finished: bool = False
    exit_code: int = 0

    def finish(self, code: int = 0) -> None:
        """Stop spinning after this callback; `run` returns `code`."""
        self.exit_code = code
        self.finished = True


class StopSignals:
    """SIGINT and SIGTERM end the spin loop instead of shutting the ROS context down.

    rclpy's own handlers shut the context down inside the signal, so a node's last messages
    (the actuator's final zero drive) could not be sent any more. Here the first signal only
    sets `requested`: the loop returns, the nodes are destroyed with the context still up, then
    the context is shut down. A second signal while spinning raises KeyboardInterrupt (a node
    stuck in a callback); once `closing` is set (the nodes are being destroyed) signals are
    ignored, so a Ctrl-C that reaches a node twice (from the terminal and from the launcher)
    cannot cut its final stop short. The launcher's SIGKILL after its grace period is the last
    resort.
    """

    def __init__(self) -> None:
        self.requested = threading.Event()
        self.closing = False

    def install(self) -> None:
        """Take SIGINT and SIGTERM (main thread only)."""
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handle)

    def _handle(self, signum: int, frame: object) -> None:
        if self.requested.is_set() and not self.closing:
            raise KeyboardInterrupt
        self.requested.set()


def init_ros(args: Sequence[str] | None) -> StopSignals:
    """rclpy.init without rclpy's signal handlers (ours are installed first), on the project's
    default transport (vs_common.transport) unless the environment chose one; returns them."""
    from rclpy.signals import SignalHandlerOptions

    from .transport import default_transport

    default_transport(os.environ)

    stop = StopSignals()
    stop.install()
    rclpy.init(
        args=list(args) if args is not None else sys.argv,
        signal_handler_options=SignalHandlerOptions.NO,
    )
    return stop


STOP_WITH_PARENT = "VS_STOP_WITH_PARENT"
GIL_SWITCH_INTERVAL = 2e-4  # s
SPIN_ROUND = 0.05  # s between the spin loop's checks (finish, stop signal, parent)


class ParentWatch:
    """With VS_STOP_WITH_PARENT=1 (set by the launcher and the tests for their nodes), `gone()`
    turns true once the process that started this one has died: an orphaned node stops
    instead of publishing on its DDS domain for ever."""

    def __init__(self) -> None:
        on = os.environ.get(STOP_WITH_PARENT, "") not in ("", "0")
        self.parent = os.getppid() if on else None

    def gone(self) -> bool:
        """The parent died (this process was re-parented)."""
        return self.parent is not None and os.getppid() != self.parent


def spin_until_stopped(
    executor: rclpy.executors.Executor,
    stop: StopSignals,
    finished: Callable[[], bool],
    log: Callable[[str], None],
) -> None:
    """Spin until a node finishes, a stop signal, the context ends or the parent dies.

    Each round lets the executor run every callback due for SPIN_ROUND s in its own loop
    (spin_until_future_complete on a future nobody completes, bounded by its timeout, which
    rclpy 7.1's EventsExecutor honours) rather than one callback per spin_once: the checks
    between rounds cost the loop's callbacks nothing (measured: a tenth of the tracker's
    interpreter time went to the spin_once round trip at 500 frames/s).
    """
    from rclpy.task import Future

    parent = ParentWatch()
    never = Future()
    while rclpy.ok() and not stop.requested.is_set() and not finished():
        executor.spin_until_future_complete(never, timeout_sec=SPIN_ROUND)
        if parent.gone():
            log("the process that started this one is gone: stopping")
            return


def run(
    make: Callable[[], Node],
    args: Sequence[str] | None = None,
    events: bool = True,
    name: str = "node",
) -> int:
    """rclpy.init, build the node, spin until it finishes, Ctrl-C or SIGTERM; clean up.

    Spins with rclpy.experimental.EventsExecutor (lower latency) unless events is False or the
    environment sets VS_EXECUTOR=single (for comparisons in the benchmarks). The
    loop uses spin_once: EventsExecutor's spin() and spin_until_future_complete() (rclpy 7.1)
    do not return when a callback raises SystemExit or completes the future.
    """
    # a thread that wakes (the sim's frame clock, the actuator's timing thread, the executor's
    # callbacks) waits at most this long for the interpreter lock (CPython's default: 5 ms,
    # more than a frame at 500 frames/s)
    sys.setswitchinterval(GIL_SWITCH_INTERVAL)
    sched = realtime_priority(os.environ.get(RT_PRIORITY_ENV))
    stop = init_ros(args)
    node = None
    code = 0
    try:
        node = make()
        warn_unknown_parameters(node)
        node.get_logger().info(sched)
        # what start-up made (modules, the design, the model) stays: out of the collector's
        # reach, a full collection no longer walks it while the loop runs
        gc.collect()
        gc.freeze()
        if events and os.environ.get("VS_EXECUTOR", "events") != "single":
            from rclpy.experimental import EventsExecutor

            executor: rclpy.executors.Executor = EventsExecutor()
        else:
            executor = rclpy.executors.SingleThreadedExecutor()
        executor.add_node(node)
        spin_until_stopped(
            executor,
            stop,
            lambda: bool(getattr(node, "finished", False)),
            node.get_logger().warning,
        )
        code = int(getattr(node, "exit_code", 0))
    except StartupError as exc:
        print(f"{name}: error: {exc}", file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    except Exception as exc:  # noqa: BLE001 - a bug: one line, not a traceback
        print(f"{name}: internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
        code = 1
    finally:
        stop.closing = True
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
