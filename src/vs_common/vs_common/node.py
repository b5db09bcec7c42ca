"""A node's process: the node base that ends its own run, signals, bounded spinning, a clean
`main` and `--help`. Parameters: vs_common.parameters; stamps: vs_common.stamps; callbacks:
vs_common.callbacks."""

from __future__ import annotations

import gc
import os
import signal
import sys
import threading
from collections.abc import Callable, Sequence

import rclpy
from rclpy.node import Node

from .callbacks import GuardedCallbacks
from .intra_process import IntraProcessNode
from .parameters import StartupError, warn_unknown_parameters
from .scheduling import RT_PRIORITY_ENV, realtime_priority


class VsNode(GuardedCallbacks, IntraProcessNode, Node):
    """A node that can end its own run (call `finish(code)` from any callback) and, composed
    in a process that turned it on, delivers within the process (vs_common.intra_process)."""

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


def timer_clock(node: Node) -> rclpy.clock.Clock:
    """The clock of a node's timers that measure wall durations (polls, status, the end of a
    run): the steady clock, so that a step of the wall clock neither holds nor hurries them;
    the node's own under `use_sim_time` (lockstep: its time waits for the computation, and so
    do they)."""
    from rclpy.clock import Clock, ClockType

    if node.get_parameter("use_sim_time").value:
        return node.get_clock()
    return Clock(clock_type=ClockType.STEADY_TIME)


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


def asks_for_help(args: Sequence[str] | None) -> bool:
    """-h or --help before any --ros-args."""
    argv = list(sys.argv[1:] if args is None else args)
    head = argv[: argv.index("--ros-args")] if "--ros-args" in argv else argv
    return "-h" in head or "--help" in head


def help_text(make: Callable[[], Node], name: str) -> str:
    """The node's usage and its parameter table (the class's PARAMETERS), without starting
    ROS: nothing is declared, nothing is published."""
    schema = getattr(make, "PARAMETERS", None)
    summary = (getattr(make, "__doc__", "") or "").strip().splitlines()[0:1]
    if schema is None:
        return f"usage: {name} [--ros-args ...]"
    return schema.help_text(name, summary[0] if summary else "")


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
    if asks_for_help(args):
        print(help_text(make, name))
        return 0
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
