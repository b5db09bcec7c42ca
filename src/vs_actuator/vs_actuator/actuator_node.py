"""`actuator_node`: the hardware boundary, a lifecycle node.

/control/command -> safety (vs_actuator.safety) -> schedule (vs_actuator.timing) -> driver.
Each command takes effect `actuation_delay` s after its stamp (its image's sampling instant):
the sim driver's board keeps that time itself, for the other drivers this node's timing thread
holds the drive until its instant. A command arriving after its instant is late: applied on
arrival and counted (/diagnostics, the closing line).

Emergency stop (latched, vs_actuator.safety): `true` on /actuator/estop (std_msgs/Bool), the
service /actuator/emergency_stop, a driver fault, or commands stamped at another rate than
`frame_rate` (vs_common.loop_timing.FrameRateCheck: a loop designed for another period); only
the service /actuator/reset (std_srvs/Trigger) clears it, refused while the topic still asserts
a stop, logged with the nodes that are clients of the service. The state (active, inactive,
stopped and why) is latched on /actuator/state (diagnostic_msgs/DiagnosticStatus, published on
each change); status on /diagnostics; the drive applied on /actuator/applied (stamp of the
command).

Parameters: the limits apply at runtime (validated together, atomically; position limits from
the first encoder reading after they are set); the driver's (driver, port, expect_ack,
board_watchdog_periods) are read in on_configure and can be set only while unconfigured; the
others are read-only. Lifecycle: with `autostart` false (the default, for a lifecycle manager)
the node waits to be configured and activated; `vs launch` sets it true. Inactive, it drives
zero.
"""

from __future__ import annotations

import math
import threading
import time

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.subscription import Subscription
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from vs_common import topics as T
from vs_common.callbacks import GuardedCallbacks
from vs_common.diagnostics import LatencyWindow, StatusPublisher
from vs_common.loop_timing import FrameRateCheck
from vs_common.node import run
from vs_common.parameters import (
    Parameter,
    ParameterSchema,
    ParameterValues,
    StartupError,
    actuation_delay_parameter,
    qos_parameter,
    reject_choices,
)
from vs_common.qos import profile
from vs_common.stamps import from_stamp, to_stamp

from .drivers import Driver, DriverError, NullDriver, SerialDriver, SimDriver
from .safety import DEFAULT_LIMITS, ActuatorSafety, Decision, Limits
from .timing import ActuationSchedule

DRIVERS = ("null", "sim", "serial")
# read in on_configure: settable while unconfigured only
CONFIGURE_PARAMETERS = ("driver", "port", "expect_ack", "board_watchdog_periods")
# applied at runtime, validated together (vs_actuator.safety.Limits)
LIMIT_PARAMETERS = (
    "command_limit",
    "rate_limit",
    "position_min",
    "position_max",
    "watchdog_periods",
    "max_command_age",
)


LIM = DEFAULT_LIMITS
PARAMETERS = ParameterSchema(
    Parameter("driver", "null", "motor driver (read at configure)", choices=DRIVERS, runtime=True),
    Parameter("port", "", "serial: device path (read at configure)", runtime=True),
    Parameter("expect_ack", False, "serial: wait for OK after each line", runtime=True),
    Parameter(
        "board_watchdog_periods",
        10,
        "serial: the board's own watchdog, frame periods (0: the board has none)",
        0,
        100000,
        runtime=True,
    ),
    Parameter("frame_rate", 100.0, "loop rate, Hz (watchdog unit)", 1.0, 5000.0),
    actuation_delay_parameter(),
    Parameter(
        "command_limit",
        LIM.command_limit,
        "|drive| max (.inf: none)",
        1e-9,
        math.inf,
        runtime=True,
    ),
    Parameter(
        "rate_limit",
        LIM.rate_limit,
        "drive change per s (.inf: none)",
        1e-9,
        math.inf,
        runtime=True,
    ),
    Parameter(
        "position_min", math.nan, "soft limit, rad or m (-.inf: none; NaN: unset)", runtime=True
    ),
    Parameter(
        "position_max", math.nan, "soft limit, rad or m (.inf: none; NaN: unset)", runtime=True
    ),
    Parameter(
        "watchdog_periods",
        LIM.watchdog_periods,
        "frames without command",
        1,
        10000,
        runtime=True,
    ),
    Parameter(
        "max_command_age",
        LIM.max_command_age,
        "older commands refused, s",
        1e-6,
        1e3,
        runtime=True,
    ),
    Parameter(
        "autostart",
        False,
        "configure and activate at start (false: a lifecycle manager drives it)",
    ),
    qos_parameter("applied", "best_effort"),
    qos_parameter("drive", "best_effort"),
    qos_parameter("command", "best_effort"),
    qos_parameter("encoder", "best_effort"),
)


class ActuatorNode(GuardedCallbacks, LifecycleNode):
    """The hardware boundary: limits, watchdog and emergency stop in front of a driver."""

    finished = False
    exit_code = 0
    PARAMETERS = PARAMETERS
    RUNTIME_PARAMETERS = PARAMETERS.runtime

    def __init__(self) -> None:
        super().__init__("actuator")
        v = PARAMETERS.declare(self)
        fs = v.number("frame_rate")
        delay = v.number("actuation_delay")
        self.frame_period = 1.0 / fs
        try:
            limits = self.limits_from({})
        except ValueError as exc:
            raise StartupError(str(exc)) from None
        self.autostart = v.flag("autostart")
        self.safety = ActuatorSafety(limits)
        self.schedule: ActuationSchedule[tuple[Decision, float]] = ActuationSchedule(delay)
        # gaps beyond the watchdog's window are pauses: the watchdog stops the motor then
        self.rate_check = FrameRateCheck(fs, max_gap_periods=limits.watchdog_periods)
        self.arrival = LatencyWindow()  # image stamp to the command's arrival here, s
        self.apply_lag_max = 0.0  # s, the latest a held command was applied after its instant
        self.driver: Driver = NullDriver()
        self.driver_name = "null"
        self.configured = False
        self.active = False
        self.encoder_sub: Subscription | None = None
        self.counts: dict[str, int] = {}
        self.pub_state = self.create_publisher(
            DiagnosticStatus, T.ACTUATOR_STATE.name, profile("latched")
        )
        self.published_state: tuple | None = None
        self.pub_applied = self.create_lifecycle_publisher(
            JointState, T.APPLIED.name, v.qos("applied")
        )
        self.pub_drive = self.create_lifecycle_publisher(JointState, T.DRIVE.name, v.qos("drive"))
        self.create_subscription(
            JointState,
            T.COMMAND.name,
            self.on_command,
            v.qos("command"),
        )
        self.encoder_qos = v.qos("encoder")
        self.create_subscription(Bool, T.ESTOP.name, self.on_estop, 10)
        self.create_service(Trigger, T.EMERGENCY_STOP, self.srv_estop)
        self.create_service(Trigger, T.RESET, self.srv_reset)
        self.add_on_set_parameters_callback(self.on_parameters)
        # The watchdog and the held commands run on their own thread at absolute deadlines: an
        # executor busy with other callbacks, or starved under load, must not delay them.
        self.lock = threading.Lock()  # the safety decisions and the schedule
        self.output_lock = threading.Lock()  # the driver and /actuator/applied, in order
        self.stopping = threading.Event()
        self.wake = threading.Event()  # a command was scheduled
        self.watchdog_late_max = 0.0  # s, the latest a check ran after its deadline
        self.timing = threading.Thread(target=self.timing_loop, name="timing", daemon=True)
        self.timing.start()
        self.status = StatusPublisher(
            self, self.diagnostics, period=0.5, hardware_id=lambda: self.driver_name
        )
        self.last_reason = "idle"
        self.publish_state()
        if self.autostart:
            self.trigger_configure()
            if self.configured:
                self.trigger_activate()
        else:
            self.get_logger().info(
                "unconfigured: waiting for a lifecycle manager to configure and activate it"
                " (or start it with autostart:=true); drive 0"
            )

    @property
    def limits(self) -> Limits:
        return self.safety.limits

    def limits_from(self, changes: dict[str, object]) -> Limits:
        """Limits from the parameters with `changes` over them (ValueError if invalid). An
        unset position limit (NaN) is none."""
        v = ParameterValues(
            {n: changes.get(n, self.get_parameter(n).value) for n in LIMIT_PARAMETERS}
        )
        lo, hi = v.number("position_min"), v.number("position_max")
        return Limits(
            command_limit=v.number("command_limit"),
            rate_limit=v.number("rate_limit"),
            position_min=-math.inf if math.isnan(lo) else lo,
            position_max=math.inf if math.isnan(hi) else hi,
            frame_period=self.frame_period,
            watchdog_periods=v.integer("watchdog_periods"),
            max_command_age=v.number("max_command_age"),
        )

    def on_parameters(self, params: list) -> SetParametersResult:
        """Limits: validated together and applied at once; driver parameters: only while
        unconfigured (read at the next configure)."""
        ok = reject_choices(params, {"driver": DRIVERS})
        if not ok.successful:
            return ok
        names = {p.name for p in params}
        early = sorted(names & set(CONFIGURE_PARAMETERS))
        if early and self.configured:
            return SetParametersResult(
                successful=False,
                reason=f"{early[0]} is read at configure: deactivate and clean up the node,"
                " set it, configure again",
            )
        changes = {p.name: p.value for p in params if p.name in LIMIT_PARAMETERS}
        if not changes:
            return SetParametersResult(successful=True)
        try:
            limits = self.limits_from(changes)
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        if limits.bounded:
            self.subscribe_encoder()
        with self.lock:
            self.safety.set_limits(limits)
        self.get_logger().info(
            "limits now " + ", ".join(f"{k} {v}" for k, v in sorted(changes.items()))
        )
        return SetParametersResult(successful=True)

    # Lifecycle.
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        par = lambda name: self.get_parameter(name).value  # noqa: E731
        name = str(par("driver"))
        unset = [n for n in ("position_min", "position_max") if math.isnan(par(n))]
        if name == "serial" and unset:
            self.get_logger().error(
                f"the serial driver needs explicit soft limits: set {unset[0]} to the stage's"
                " travel (rad or m), or to -.inf/.inf for none"
            )
            return TransitionCallbackReturn.FAILURE
        try:
            if name == "sim":
                self.driver = SimDriver(self.send_sim, self.now)
            elif name == "serial":
                self.driver = SerialDriver(
                    str(par("port")),
                    bool(par("expect_ack")),
                    board_watchdog=int(par("board_watchdog_periods")) * self.frame_period,
                )
            else:
                self.driver = NullDriver()
        except DriverError as exc:
            self.get_logger().error(str(exc))
            return TransitionCallbackReturn.FAILURE
        self.driver_name = name
        if self.limits.bounded:
            self.subscribe_encoder()
        self.configured = True
        self.get_logger().info(f"configured with the {name} driver")
        self.publish_state()
        return TransitionCallbackReturn.SUCCESS

    def subscribe_encoder(self) -> None:
        """The encoder subscription, made when position limits are first set (at start or at
        runtime): without limits it would be one more callback a frame for nothing. The limits
        act from the first reading after it."""
        if self.encoder_sub is None:
            self.encoder_sub = self.create_subscription(
                JointState, T.ENCODER.name, self.on_encoder, self.encoder_qos
            )

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:  # a zero drive: the link to the board works before the loop may use it
            with self.output_lock:
                self.driver.apply(0.0, self.now())
        except DriverError as exc:
            self.get_logger().error(f"driver: {exc}: not activated")
            return TransitionCallbackReturn.ERROR
        self.active = True
        ret = super().on_activate(state)
        self.publish_state()
        return ret

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        with self.lock:
            self.schedule.clear()
        self.apply(Decision(0.0, "inactive"), self.now())
        ret = super().on_deactivate(state)
        self.publish_state()
        return ret

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.close_driver()
        self.publish_state()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        self.close_driver()
        self.publish_state()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """A transition failed on the driver: close it (drive zero where the link allows),
        back to unconfigured; configure again to recover."""
        self.active = False
        with self.lock:
            self.schedule.clear()
        self.close_driver()
        self.get_logger().error("error processing: driver closed; configure again to recover")
        self.publish_state()
        return TransitionCallbackReturn.SUCCESS

    def close_driver(self) -> None:
        try:
            with self.output_lock:
                self.driver.close()
        except DriverError as exc:
            self.report("warn", f"driver: {exc}")
        self.driver = NullDriver()
        self.configured = False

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
        mismatch = self.rate_check.add(stamp)
        if mismatch and not self.safety.estopped:
            self.estop("frame_rate", mismatch)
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
            self.report(  # once a second per reason: a held controller sends one per frame
                "warn",
                f"command {u!r} stamped {stamp:.6f} s: {decision.reason}, drive 0",
                key=f"refused:{decision.reason}",
            )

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
        fault = False
        with self.output_lock:
            if self.safety.estopped and decision.output != 0.0:
                decision = Decision(0.0, "estop")  # decided before a stop that came since
            try:
                self.driver.apply(decision.output, self.now() if at is None else at)
            except DriverError as exc:
                self.report("error", f"driver: {exc}: emergency stop latched")
                self.safety.emergency_stop("driver", str(exc))
                decision = Decision(0.0, "driver_error")
                fault = True
            self.counts[decision.reason] = self.counts.get(decision.reason, 0) + 1
            self.last_reason = decision.reason
            out = JointState()
            out.header.stamp = to_stamp(stamp)
            out.name = [decision.reason]
            out.velocity = [decision.output]
            self.pub_applied.publish(out)
        if fault:
            self.publish_state()

    def on_estop(self, msg: Bool) -> None:
        """`true` latches a stop; `false` only withdraws the request (the latch stays)."""
        if msg.data:
            if not self.safety.stop_asserted or not self.safety.estopped:
                self.estop("topic")
            return
        if self.safety.stop_asserted:
            with self.lock:
                self.safety.stop_request(False)
            self.get_logger().warn(
                "stop request withdrawn on the topic: the stop stays latched until a reset"
                " (service reset)"
                if self.safety.estopped
                else "stop request withdrawn"
            )
            self.publish_state()

    def estop(self, source: str, why: str = "") -> None:
        with self.lock:
            self.schedule.clear()
            d = self.safety.stop_request(True, why) if source == "topic" else None
            self.apply(d or self.safety.emergency_stop(source, why), self.now())
        try:
            with self.output_lock:
                self.driver.stop()
        except DriverError as exc:
            self.report("warn", f"driver: {exc}")
        self.get_logger().error(
            f"EMERGENCY STOP ({source}{': ' + why if why else ''}): drive 0 until reset"
        )
        self.publish_state()
        self.status.publish()

    def srv_estop(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.estop("service")
        response.success, response.message = True, "stopped"
        return response

    def reset_callers(self) -> str:
        """The nodes that have a client of this node's reset service (the possible callers:
        a std_srvs/Trigger request does not name its sender)."""
        service = self.resolve_service_name(T.RESET)
        me = self.get_fully_qualified_name()
        found = []
        try:
            for name, ns in self.get_node_names_and_namespaces():
                fq = T.in_namespace(name, ns)
                if fq == me:
                    continue
                clients = self.get_client_names_and_types_by_node(name, ns)
                if any(c == service for c, _ in clients):
                    found.append(fq)
        except Exception as exc:  # noqa: BLE001 - the graph query is best effort
            return f"unknown ({type(exc).__name__})"
        return ", ".join(sorted(found)) or "unknown"

    def srv_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        callers = self.reset_callers()
        with self.lock:
            was = self.safety.state()
            refused = self.safety.reset(self.now())
            if refused is None:
                self.schedule.clear()
        if refused is not None:
            self.get_logger().warn(f"reset refused (a client of it: {callers}): {refused}")
            response.success, response.message = False, refused
            return response
        self.get_logger().warn(
            f"RESET by a client of the reset service ({callers})"
            + (f": cleared the stop from the {was.source}" if was.latched else ": no stop latched")
            + "; the motor moves on the next fresh command"
        )
        self.publish_state()
        response.success = True
        response.message = "emergency stop released: the motor moves on the next fresh command"
        return response

    def publish_state(self) -> None:
        """/actuator/state (latched) when it changes: active, inactive or stopped, and why."""
        st = self.safety.state()
        if st.latched:
            state, level = "stopped", DiagnosticStatus.ERROR
            why = f"emergency stop from the {st.source}" + (f": {st.why}" if st.why else "")
        elif self.active:
            state, level, why = "active", DiagnosticStatus.OK, "driving"
        else:
            state, level = "inactive", DiagnosticStatus.WARN
            why = "configured, not active" if self.configured else "unconfigured"
        key = (state, why, st.asserted, self.driver_name)
        if key == self.published_state:
            return
        self.published_state = key
        msg = DiagnosticStatus(
            level=level,
            name=self.get_fully_qualified_name(),
            message=f"{state}: {why}",
            hardware_id=self.driver_name,
        )
        msg.values = [
            KeyValue(key="state", value=state),
            KeyValue(key="source", value=st.source),
            KeyValue(key="stop_asserted", value=str(st.asserted).lower()),
        ]
        self.pub_state.publish(msg)

    def diagnostics(self) -> tuple[str, str, dict[str, object]]:
        if self.safety.estopped:
            st = self.safety.state()
            why = f": {st.why}" if st.why else ""
            level, message = "error", f"emergency stop ({st.source}{why})"
        elif self.safety.watchdog_tripped:
            level, message = "warn", "watchdog: no commands"
        elif not self.active:
            level, message = "warn", "inactive"
        else:
            level, message = "ok", self.last_reason
        sch = self.schedule
        values: dict[str, object] = {
            **dict(sorted(self.counts.items())),
            "stamp_rate_hz": f"{self.rate_check.measured:.4g}",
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
        return level, message, values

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
    port checks, which held the watchdog for up to 2 s (docs/live-loop.md, "Stalls in the DDS
    layer")."""
    return run(ActuatorNode, args, name="actuator_node")


if __name__ == "__main__":
    raise SystemExit(main())
