"""`actuator_node`: the hardware boundary, a lifecycle node (wiring over vs_actuator.actuation).

/control/command -> safety -> schedule -> driver: each command takes effect `actuation_delay` s
after its stamp (its image's instant); one arriving later is applied on arrival and counted.
Emergency stop (latched): `true` on /actuator/estop (std_msgs/Bool), the service
/actuator/emergency_stop, a driver fault, or commands stamped at another rate than
`frame_rate`; only the service /actuator/reset (std_srvs/Trigger) clears it, refused while the
topic still asserts a stop, logged with the nodes that are clients of the service. The state
is latched on /actuator/state (diagnostic_msgs/DiagnosticStatus, on each change and every
ACTUATOR_HEARTBEAT s on the steady clock: a controller that hears none holds its law); status on
/diagnostics; the drive applied on /actuator/applied (stamp of the command).

Parameters (vs_actuator.parameters): the limits apply at runtime (validated together; position
limits from the first encoder reading after they are set); the driver's only while
unconfigured; the others are read-only. With `autostart` false (the default, for a lifecycle
manager) the node waits to be configured and activated; `vs launch` sets it true. Inactive, it
drives zero.
"""

from __future__ import annotations

import math
import time

from diagnostic_msgs.msg import DiagnosticStatus
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.subscription import Subscription
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from vs_common import topics as T
from vs_common.callbacks import GuardedCallbacks
from vs_common.diagnostics import StatusPublisher, diagnostic_array
from vs_common.graph import service_clients
from vs_common.intra_process import IntraProcessNode
from vs_common.loop_timing import ACTUATOR_HEARTBEAT
from vs_common.node import run
from vs_common.parameters import StartupError, reject_choices
from vs_common.qos import profile
from vs_common.stamps import from_stamp, to_stamp

from .actuation import Actuation
from .parameters import (
    CONFIGURE_PARAMETERS,
    DRIVERS,
    LIMIT_PARAMETERS,
    PARAMETERS,
    configure_refusal,
    driver_maker,
    limits_from,
)
from .safety import Decision, Limits
from .stop_file import StopFile

Success, Failure = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE


def velocity(stamp: float, name: str, drive: float) -> JointState:
    """A JointState of one joint `name` with velocity `drive`, stamped `stamp` (s)."""
    msg = JointState()
    msg.header.stamp = to_stamp(stamp)
    msg.name = [name]
    msg.velocity = [drive]
    return msg


class ActuatorNode(GuardedCallbacks, IntraProcessNode, LifecycleNode):
    """The hardware boundary: limits, watchdog and emergency stop in front of a driver."""

    finished = False
    exit_code = 0
    PARAMETERS = PARAMETERS
    RUNTIME_PARAMETERS = PARAMETERS.runtime

    def __init__(self) -> None:
        super().__init__("actuator")
        v = PARAMETERS.declare(self)
        fs = v.number("frame_rate")
        self.frame_period = 1.0 / fs
        try:
            limits = self.limits_from({})
        except ValueError as exc:
            raise StartupError(str(exc)) from None
        self.autostart = v.flag("autostart")
        self.encoder_sub: Subscription | None = None
        self.pub_state = self.create_publisher(
            DiagnosticStatus, T.ACTUATOR_STATE.name, profile("latched")
        )
        self.published_state: tuple[object, ...] | None = None
        self.pub_applied = self.create_lifecycle_publisher(
            JointState, T.APPLIED.name, v.qos("applied")
        )
        self.pub_drive = self.create_lifecycle_publisher(JointState, T.DRIVE.name, v.qos("drive"))
        self.command_sub = self.create_subscription(
            JointState, T.COMMAND.name, self.on_command, v.qos("command")
        )
        self.encoder_qos = v.qos("encoder")
        self.create_subscription(Bool, T.ESTOP.name, self.on_estop, 10)
        self.create_service(Trigger, T.EMERGENCY_STOP, self.srv_estop)
        self.create_service(Trigger, T.RESET, self.srv_reset)
        self.add_on_set_parameters_callback(self.on_parameters)
        sim_time = bool(self.get_parameter("use_sim_time").value)
        self.act = Actuation(
            limits,
            v.number("actuation_delay"),
            fs,
            self.now,
            self,
            StopFile(v.text("stop_file")),
            steady=self.now if sim_time else time.monotonic,  # sim time stands still in lockstep
        )
        self.act.start()
        self.status = StatusPublisher(
            self, self.status_values, period=0.5, hardware_id=lambda: self.act.driver_name
        )
        self.act.restore_stop()  # a stop latched before a restart
        self.publish_state()
        # the state again on the steady clock (sim time may stand still): a heartbeat
        self.create_timer(
            ACTUATOR_HEARTBEAT,
            lambda: self.publish_state(again=True),
            clock=Clock(clock_type=ClockType.STEADY_TIME),
        )
        if self.autostart:
            self.trigger_configure()
            if self.act.configured:
                self.trigger_activate()
        else:
            self.get_logger().info(
                "unconfigured: waiting for a lifecycle manager to configure and activate it"
                " (or start it with autostart:=true); drive 0"
            )

    def limits_from(self, changes: dict[str, object]) -> Limits:
        """Limits from the parameters with `changes` over them (ValueError if invalid)."""
        values = {n: changes.get(n, self.get_parameter(n).value) for n in LIMIT_PARAMETERS}
        return limits_from(values, self.frame_period)

    def on_parameters(self, params: list) -> SetParametersResult:
        """Limits: validated together and applied at once; driver parameters: only while
        unconfigured (read at the next configure)."""
        ok = reject_choices(params, {"driver": DRIVERS})
        if not ok.successful:
            return ok
        refused = configure_refusal([p.name for p in params], self.act.configured)
        if refused is not None:
            return SetParametersResult(successful=False, reason=refused)
        changes = {p.name: p.value for p in params if p.name in LIMIT_PARAMETERS}
        if not changes:
            return SetParametersResult(successful=True)
        try:
            limits = self.limits_from(changes)
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        if limits.bounded:
            self.subscribe_encoder()
        self.act.set_limits(limits)
        self.get_logger().info(
            "limits now " + ", ".join(f"{k} {v}" for k, v in sorted(changes.items()))
        )
        return SetParametersResult(successful=True)

    # Lifecycle.
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        par = {n: self.get_parameter(n).value for n in (*CONFIGURE_PARAMETERS, *LIMIT_PARAMETERS)}
        name = str(par["driver"])
        make = driver_maker(par, self.frame_period, self.send_sim, self.now)
        unset = [n for n in ("position_min", "position_max") if math.isnan(par[n])]
        error = self.act.configure(name, make, unset)
        if error is not None:
            self.get_logger().error(error)
            return Failure
        if self.act.limits.bounded:
            self.subscribe_encoder()
        self.get_logger().info(f"configured with the {name} driver")
        self.publish_state()
        return Success

    def subscribe_encoder(self) -> None:
        """The encoder subscription, made when position limits are first set (at start or at
        runtime): without limits it would be one more callback a frame for nothing. The limits
        act from the first reading after it."""
        if self.encoder_sub is None:
            self.encoder_sub = self.create_subscription(
                JointState, T.ENCODER.name, self.on_encoder, self.encoder_qos
            )

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        error = self.act.activate()
        if error is not None:
            self.get_logger().error(error)
            return TransitionCallbackReturn.ERROR
        ret = super().on_activate(state)
        self.publish_state()
        return ret

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.act.deactivate()
        ret = super().on_deactivate(state)
        self.publish_state()
        return ret

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.act.close_driver()
        self.publish_state()
        return Success

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.act.active = False
        self.act.close_driver()
        self.publish_state()
        return Success

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """A transition failed on the driver: close it (drive zero where the link allows),
        back to unconfigured; configure again to recover."""
        self.act.fail()
        self.get_logger().error("error processing: driver closed; configure again to recover")
        self.publish_state()
        return Success

    # Data.
    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def send_sim(self, drive: float, at: float) -> None:
        self.pub_drive.publish(velocity(at, "arm", drive))  # stamped: the board applies it then

    def publish_applied(self, decision: Decision, stamp: float) -> None:
        self.pub_applied.publish(velocity(stamp, decision.reason, decision.output))

    def on_encoder(self, msg: JointState) -> None:
        self.act.encoder(msg.position[0] if msg.position else math.nan)  # empty: refused

    def on_command(self, msg: JointState) -> None:
        if not self.act.active:
            self.report("warn", "inactive: commands ignored until the node is activated")
            return
        u = msg.velocity[0] if msg.velocity else math.nan
        self.act.command(u, from_stamp(msg.header.stamp))

    def on_estop(self, msg: Bool) -> None:
        """`true` latches a stop; `false` only withdraws the request (the latch stays)."""
        self.act.stop_topic(bool(msg.data))

    def srv_estop(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.act.stop("service")
        response.success, response.message = True, "stopped"
        return response

    def srv_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = self.act.reset(service_clients(self, T.RESET))
        return response

    def publish_state(self, again: bool = False) -> None:
        """/actuator/state (latched) when it changes, or `again` (the heartbeat): active,
        inactive or stopped, and why."""
        st, hardware = self.act.state(), self.act.driver_name
        if (st, hardware) == self.published_state and not again:
            return
        self.published_state = (st, hardware)
        fqn = self.get_fully_qualified_name()
        msg = diagnostic_array(fqn, st.message, st.values(), level=st.level).status[0]
        msg.hardware_id = hardware
        self.pub_state.publish(msg)

    def status_values(self) -> tuple[str, str, dict[str, object]]:
        """The actuation's status, and how many nodes publish commands: more than one (a
        stray controller, a bag played into the graph) is a warning."""
        level, message, values = self.act.status()
        n = self.count_publishers(self.command_sub.topic_name)
        values["command_publishers"] = n
        if n > 1:
            self.report("warn", f"{n} publishers on {self.command_sub.topic_name}", 10.0)
            if level == "ok":
                level, message = "warn", f"{n} publishers on {self.command_sub.topic_name}"
        return level, message, values

    def publish_status(self) -> None:
        self.status.publish()

    def destroy_node(self) -> None:
        self.act.stop_timing()
        try:
            self.act.driver.close()  # zero drive; best effort once the context is shut down
        except Exception as exc:  # noqa: BLE001 - the graph may already be gone
            print(f"actuator: final stop not delivered ({type(exc).__name__})", flush=True)
        print(self.act.closing_line(), flush=True)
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
