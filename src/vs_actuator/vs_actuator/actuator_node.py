"""`actuator_node`: the hardware boundary, a lifecycle node.

/control/command -> safety (vs_actuator.safety) -> schedule (vs_actuator.timing) -> driver.
Each command takes effect `actuation_delay` s after its stamp (its image's sampling instant):
the sim driver's board keeps that time itself, for the other drivers this node's timing thread
holds the drive until its instant. A command arriving after its instant is late: applied on
arrival and counted (/diagnostics, the closing line). Emergency stop on /actuator/estop
(std_msgs/Bool, true = stop) and the services /actuator/emergency_stop and /actuator/reset
(std_srvs/Trigger). Status on /diagnostics; the drive applied on /actuator/applied (stamp of the
command). With `autostart` (default) it configures and activates itself; a larger stack sets
autostart:=false and drives the transitions. Inactive, it drives zero.
"""

from __future__ import annotations

import math
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from vs_common.diagnostics import LatencyWindow, diagnostic_array
from vs_common.node import (
    GuardedCallbacks,
    StartupError,
    declare,
    declare_qos,
    from_stamp,
    run,
    to_stamp,
)

from .drivers import Driver, DriverError, NullDriver, SerialDriver, SimDriver
from .safety import ActuatorSafety, Decision, Limits
from .timing import ActuationSchedule


class ActuatorNode(GuardedCallbacks, LifecycleNode):
    """Limits, watchdog and emergency stop in front of a driver."""

    finished = False
    exit_code = 0

    def __init__(self) -> None:
        super().__init__("actuator")
        d = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        self.driver_name = str(
            d("driver", "null", "motor driver", choices=("null", "sim", "serial"))
        )
        self.port = str(d("port", "", "serial: device path"))
        self.expect_ack = bool(d("expect_ack", False, "serial: wait for OK after each line"))
        fs = float(d("frame_rate", 100.0, "loop rate, Hz (watchdog unit)", 1.0, 5000.0))
        delay = float(
            d(
                "actuation_delay",
                1.0 / fs,
                "s from a command's stamp (its image's instant) to its taking effect; the"
                " controller's design model must hold the same (default: one frame period)",
                0.0,
                1.0,
                read_only=True,
            )
        )
        try:
            self.limits = Limits(
                command_limit=float(d("command_limit", 1000.0, "|drive| max", 1e-9, 1e12)),
                rate_limit=float(d("rate_limit", math.inf, "drive change per s")),
                position_min=float(d("position_min", -math.inf, "soft limit, rad")),
                position_max=float(d("position_max", math.inf, "soft limit, rad")),
                frame_period=1.0 / fs,
                watchdog_periods=int(d("watchdog_periods", 5, "frames without command", 1, 10000)),
                max_command_age=float(
                    d("max_command_age", 0.1, "older commands refused, s", 1e-6, 1e3)
                ),
            )
        except ValueError as exc:
            raise StartupError(str(exc)) from None
        self.board_periods = int(
            d(
                "board_watchdog_periods",
                10,
                "serial: the board's own watchdog, frame periods (0: the board has none)",
                0,
                100000,
            )
        )
        self.autostart = bool(d("autostart", True, "configure and activate at start"))
        self.safety = ActuatorSafety(self.limits)
        self.schedule = ActuationSchedule(delay)
        self.arrival = LatencyWindow()  # image stamp to the command's arrival here, s
        self.apply_lag_max = 0.0  # s, the latest a held command was applied after its instant
        self.driver: Driver = NullDriver()
        self.active = False
        self.counts: dict[str, int] = {}
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.pub_applied = self.create_publisher(
            JointState, "/actuator/applied", declare_qos(self, "applied", "best_effort")
        )
        self.pub_drive = self.create_publisher(
            JointState, "/sim/drive", declare_qos(self, "drive", "best_effort")
        )
        self.create_subscription(
            JointState,
            "/control/command",
            self.on_command,
            declare_qos(self, "command", "best_effort"),
        )
        encoder_qos = declare_qos(self, "encoder", "best_effort")
        if math.isfinite(self.limits.position_min) or math.isfinite(self.limits.position_max):
            # the soft position limits need the encoder; without them it would be one more
            # callback a frame on the loop's CPU for nothing
            self.create_subscription(JointState, "/actuator/encoder", self.on_encoder, encoder_qos)
        self.create_subscription(Bool, "/actuator/estop", self.on_estop, 10)
        self.create_service(Trigger, "/actuator/emergency_stop", self.srv_estop)
        self.create_service(Trigger, "/actuator/reset", self.srv_reset)
        # The watchdog and the held commands run on their own thread at absolute deadlines: an
        # executor busy with other callbacks, or starved under load, must not delay them.
        self.lock = threading.Lock()  # the safety decisions and the schedule
        self.output_lock = threading.Lock()  # the driver and /actuator/applied, in order
        self.stopping = threading.Event()
        self.wake = threading.Event()  # a command was scheduled
        self.watchdog_late_max = 0.0  # s, the latest a check ran after its deadline
        self.timing = threading.Thread(target=self.timing_loop, name="timing", daemon=True)
        self.timing.start()
        self.create_timer(0.5, self.publish_status)
        self.last_reason = "idle"
        if self.autostart:
            self.trigger_configure()
            self.trigger_activate()

    # Lifecycle.
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            if self.driver_name == "sim":
                self.driver = SimDriver(self.send_sim, self.now)
            elif self.driver_name == "serial":
                self.driver = SerialDriver(
                    self.port,
                    self.expect_ack,
                    board_watchdog=self.board_periods * self.limits.frame_period,
                )
            else:
                self.driver = NullDriver()
        except DriverError as exc:
            self.get_logger().error(str(exc))
            return TransitionCallbackReturn.FAILURE
        self.get_logger().info(f"configured with the {self.driver_name} driver")
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = True
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        with self.lock:
            self.schedule.clear()
        self.apply(Decision(0.0, "inactive"), self.now())
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.driver.close()
        self.driver = NullDriver()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.driver.close()
        return TransitionCallbackReturn.SUCCESS

    # Data.
    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def send_sim(self, drive: float, at: float) -> None:
        msg = JointState()
        msg.header.stamp = to_stamp(at)  # the instant the board applies it
        msg.name = ["arm"]
        msg.velocity = [drive]
        self.pub_drive.publish(msg)

    def on_encoder(self, msg: JointState) -> None:
        if msg.position:
            with self.lock:
                self.safety.encoder(msg.position[0])

    def on_command(self, msg: JointState) -> None:
        if not self.active:
            self.report("warn", "inactive: commands ignored until the node is activated")
            return
        u = msg.velocity[0] if msg.velocity else math.nan
        stamp = from_stamp(msg.header.stamp)
        with self.lock:  # the decision under the lock; publishing outside it
            now = self.now()
            decision = self.safety.command(u, stamp, now)
            at, late = self.schedule.instant(stamp, now)
            self.arrival.add(now - stamp)
            hold = not (late or self.driver.timed)
            if hold:
                self.schedule.push(at, (decision, stamp))
        if hold:
            self.wake.set()
        else:  # a timed board gets it ahead of its instant; a late command goes at once
            self.apply(decision, stamp, at if self.driver.timed else None)
        if late:
            self.report(
                "warn",
                f"command stamped {stamp:.6f} s arrived {(now - at) * 1e3:.1f} ms after its"
                f" instant (actuation_delay {self.schedule.delay * 1e3:.1f} ms): applied on"
                " arrival",
                period=5.0,
                key="late_command",
            )
        if decision.reason not in ("ok", "clipped", "rate"):
            self.report("warn", f"command {u!r} stamped {stamp:.6f} s: {decision.reason}, drive 0")

    def on_tick(self) -> None:
        """One watchdog check: drive zero when commands stopped for watchdog_periods frames."""
        with self.lock:
            d = self.safety.tick(self.now())
        if d is not None:
            self.apply(d, self.now())
            self.get_logger().warn(
                f"watchdog: no command for {self.limits.watchdog_periods} frame periods: drive 0"
            )

    def timing_loop(self) -> None:
        """Held commands at their instants, a watchdog check every frame period (a trip comes
        watchdog_periods to watchdog_periods + 1 periods after the last command)."""
        period = self.limits.frame_period
        deadline = time.monotonic() + period
        while not self.stopping.is_set():
            try:
                with self.lock:
                    due_at = self.schedule.next_due()
                wait = min(deadline - time.monotonic(), due_at - self.now())
                if wait > 0.0:
                    self.wake.wait(wait)
                    self.wake.clear()
                    continue
                self.apply_due()
                late = time.monotonic() - deadline
                if late >= 0.0:
                    self.check_lateness(late)
                    self.on_tick()
                    # next check a period on; after a suspension, from now
                    deadline = max(deadline + period, time.monotonic())
            except Exception as exc:  # noqa: BLE001 - the context may be shutting down
                if not self.stopping.is_set():
                    print(f"actuator: timing thread: {exc}", flush=True)
                    self.stopping.wait(period)

    def apply_due(self) -> None:
        """Apply the held commands whose instant has come."""
        with self.lock:
            now = self.now()
            items = self.schedule.due(now)
        for at, (decision, stamp) in items:
            self.apply_lag_max = max(self.apply_lag_max, now - at)
            self.apply(decision, stamp)

    def check_lateness(self, late: float) -> None:
        """Record how late a watchdog check ran; warn when a whole watchdog window late.

        A Python thread cannot run while another holds the interpreter lock, and rclpy holds it
        through a DDS publish that blocks (Fast DDS shared-memory port checks can take
        hundreds of ms). Such a stall delays the watchdog: it is measured and reported here,
        and the motor board's own watchdog (board_watchdog_periods) is the backstop.
        """
        self.watchdog_late_max = max(self.watchdog_late_max, late)
        if late > self.limits.watchdog_periods * self.limits.frame_period:  # a whole window
            self.report(
                "warn",
                f"watchdog check ran {late * 1e3:.0f} ms late: this process was held"
                " (the motor board's own watchdog is the backstop)",
                key="late",
            )

    def apply(self, decision: Decision, stamp: float, at: float | None = None) -> None:
        """Send to the driver (to take effect at `at`, default now) and publish
        /actuator/applied stamped `stamp`; one thread at a time (a serial board answers each
        line, and two threads must not read its replies at once)."""
        with self.output_lock:
            if self.safety.estopped and decision.output != 0.0:
                decision = Decision(0.0, "estop")  # decided before a stop that came since
            try:
                self.driver.apply(decision.output, self.now() if at is None else at)
            except DriverError as exc:
                self.report("warn", f"driver: {exc}")
                decision = Decision(0.0, "driver_error")
            self.counts[decision.reason] = self.counts.get(decision.reason, 0) + 1
            self.last_reason = decision.reason
            out = JointState()
            out.header.stamp = to_stamp(stamp)
            out.name = [decision.reason]
            out.velocity = [decision.output]
            self.pub_applied.publish(out)

    def on_estop(self, msg: Bool) -> None:
        if msg.data:
            self.estop("topic")
        else:
            self.safety.reset()

    def estop(self, source: str) -> None:
        with self.lock:
            self.schedule.clear()
            self.apply(self.safety.emergency_stop(), self.now())
        try:
            with self.output_lock:
                self.driver.stop()
        except DriverError as exc:
            self.report("warn", f"driver: {exc}")
        self.get_logger().error(f"EMERGENCY STOP ({source}): drive 0 until reset")
        self.publish_status()

    def srv_estop(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.estop("service")
        response.success, response.message = True, "stopped"
        return response

    def srv_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.safety.reset()
        response.success, response.message = True, "emergency stop released"
        return response

    def publish_status(self) -> None:
        if self.safety.estopped:
            level, message = "error", "emergency stop"
        elif self.safety.watchdog_tripped:
            level, message = "warn", "watchdog: no commands"
        elif not self.active:
            level, message = "warn", "inactive"
        else:
            level, message = "ok", self.last_reason
        sch = self.schedule
        values: dict[str, object] = {
            **dict(sorted(self.counts.items())),
            "drive": f"{self.safety.output:.6g}",
            "watchdog_late_max_s": f"{self.watchdog_late_max:.6f}",
            "actuation_delay_s": f"{sch.delay:.6f}",
            "commands_on_time": sch.on_time,
            "commands_late": sch.late,
            "commands_late_max_s": f"{sch.late_max:.6f}",
            "held_apply_lag_max_s": f"{self.apply_lag_max:.6f}",
            # image stamp to the command's arrival: the last 1000 commands
            **self.arrival.summary(),
        }
        arr = diagnostic_array(
            self.get_fully_qualified_name(),
            message,
            values,
            level=level,
            stamp=self.get_clock().now().to_msg(),
        )
        arr.status[0].hardware_id = self.driver_name
        self.pub_diag.publish(arr)

    def destroy_node(self) -> None:
        self.stopping.set()
        self.wake.set()
        self.timing.join(timeout=1.0)
        try:
            self.driver.close()  # zero drive; best effort once the context is shut down
        except Exception as exc:  # noqa: BLE001 - the graph may already be gone
            print(f"actuator: final stop not delivered ({type(exc).__name__})", flush=True)
        print(
            f"actuator stopped; decisions: {self.counts}; commands {self.schedule.on_time} on"
            f" time, {self.schedule.late} late (at most {self.schedule.late_max * 1e3:.1f} ms,"
            f" actuation_delay {self.schedule.delay * 1e3:.2f} ms);"
            f" watchdog checks at most {self.watchdog_late_max * 1e3:.1f} ms late",
            flush=True,
        )
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Console script `actuator_node`.

    Publication stays synchronous (the rmw default, the lowest latency); on the project's
    UDP-loopback transport (vs_common.transport) no publish waits out Fast DDS's shared-memory
    port checks, which held the watchdog for up to 2 s (README, "Stalls in the DDS layer")."""
    return run(ActuatorNode, args, name="actuator_node")


if __name__ == "__main__":
    raise SystemExit(main())
