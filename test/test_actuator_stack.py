"""The actuator as a stack drives it: each stop source latches, only a reset clears it,
parameters set through rclpy's parameter services are applied or refused with a reason, and
the lifecycle (configure, activate, cleanup, configure again, a driver fault)."""

from __future__ import annotations

import contextlib
import os
import pty
import threading
from collections.abc import Iterator

import pytest

TIMEOUT = 20.0


class Stack:
    """A peer that drives one actuator_node process: commands, stops, resets, parameters,
    lifecycle transitions, and what the actuator applies and reports."""

    def __init__(self, peer, processes, log, *params: str) -> None:
        from diagnostic_msgs.msg import DiagnosticStatus
        from lifecycle_msgs.srv import ChangeState, GetState
        from rcl_interfaces.srv import SetParametersAtomically
        from rclpy.qos import qos_profile_sensor_data
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Bool
        from std_srvs.srv import Trigger

        from vs_common.qos import profile

        args = [a for p in ("max_command_age:=1000.0", *params) for a in ("-p", p)]
        self.proc = processes.start("actuator_node", *args, log=log)
        self.log, self.peer, node = log, peer, peer.node
        self.applied: list = []
        self.states: list = []
        node.create_subscription(
            JointState, "/actuator/applied", self.applied.append, qos_profile_sensor_data
        )
        node.create_subscription(
            DiagnosticStatus, "/actuator/state", self.states.append, profile("latched")
        )
        self.cmd = node.create_publisher(JointState, "/control/command", qos_profile_sensor_data)
        self.estop_pub = node.create_publisher(Bool, "/actuator/estop", 10)
        self.clients = {
            "stop": node.create_client(Trigger, "/actuator/emergency_stop"),
            "reset": node.create_client(Trigger, "/actuator/reset"),
            "params": node.create_client(
                SetParametersAtomically, "/actuator/set_parameters_atomically"
            ),
            "change": node.create_client(ChangeState, "/actuator/change_state"),
            "get": node.create_client(GetState, "/actuator/get_state"),
        }
        for c in self.clients.values():
            assert c.wait_for_service(timeout_sec=30), c.srv_name
        assert peer.spin_until(lambda: self.cmd.get_subscription_count() > 0, 30.0)
        assert peer.spin_until(lambda: self.estop_pub.get_subscription_count() > 0, 30.0)
        peer.spin_until(lambda: False, 0.3)

    def call(self, name: str, request):
        fut = self.clients[name].call_async(request)
        assert self.peer.spin_until(fut.done, TIMEOUT), name
        return fut.result()

    def trigger(self, name: str):
        from std_srvs.srv import Trigger

        return self.call(name, Trigger.Request())

    def send(self, u: float, stamp=None):
        """Publish a command until the actuator answers on /actuator/applied; that answer."""
        from sensor_msgs.msg import JointState

        n = len(self.applied)
        m = JointState()
        m.header.stamp = stamp or self.peer.node.get_clock().now().to_msg()
        m.velocity = [u]
        for _ in range(10):
            self.cmd.publish(m)
            if self.peer.spin_until(lambda: len(self.applied) > n, 0.5):
                break
        assert len(self.applied) > n, "no answer on /actuator/applied"
        out = self.applied[-1]
        return out.name[0], out.velocity[0]

    def estop_topic(self, value: bool) -> None:
        from std_msgs.msg import Bool

        self.estop_pub.publish(Bool(data=value))
        self.peer.spin_until(lambda: False, 0.3)

    def state(self) -> str:
        self.peer.spin_until(lambda: False, 0.2)
        assert self.states, "no /actuator/state"
        return next(kv.value for kv in self.states[-1].values if kv.key == "state")

    def set(self, **values):
        """Set parameters in one atomic call (rclpy's parameter service); (ok, reason)."""
        from rcl_interfaces.srv import SetParametersAtomically
        from rclpy.parameter import Parameter

        req = SetParametersAtomically.Request()
        req.parameters = [Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
        result = self.call("params", req).result
        return (result.successful, result.reason)

    def transition(self, label: str) -> bool:
        from lifecycle_msgs.msg import Transition
        from lifecycle_msgs.srv import ChangeState

        ids = {
            "configure": Transition.TRANSITION_CONFIGURE,
            "activate": Transition.TRANSITION_ACTIVATE,
            "deactivate": Transition.TRANSITION_DEACTIVATE,
            "cleanup": Transition.TRANSITION_CLEANUP,
        }
        return self.call(
            "change", ChangeState.Request(transition=Transition(id=ids[label]))
        ).success

    def lifecycle(self) -> str:
        from lifecycle_msgs.srv import GetState

        return self.call("get", GetState.Request()).current_state.label

    def text(self) -> str:
        return self.log.read_text()


@pytest.fixture
def stack(processes, peer, tmp_path):
    return Stack(peer, processes, tmp_path / "actuator.log", "autostart:=true")


def test_each_stop_source_latches_and_only_a_reset_clears_it(stack):
    """README table "Emergency stop": source, what latches, what clears, what is logged."""
    assert stack.send(3.0) == ("ok", 3.0) and stack.state() == "active"
    # a pendant asserting the stop on the topic
    stack.estop_topic(True)
    assert stack.send(3.0) == ("estop", 0.0) and stack.state() == "stopped"
    refused = stack.trigger("reset")  # still asserted: refused, nothing changes
    assert not refused.success and "still asserted" in refused.message
    stack.estop_topic(False)  # the pendant released: clears nothing
    assert stack.send(3.0) == ("estop", 0.0) and stack.state() == "stopped"
    before = stack.peer.node.get_clock().now().to_msg()  # decided before the reset
    assert stack.trigger("reset").success
    assert stack.send(3.0, stamp=before) == ("before_reset", 0.0)  # not a fresh command
    assert stack.send(2.0) == ("ok", 2.0) and stack.state() == "active"
    # the service
    assert stack.trigger("stop").success
    stack.estop_topic(False)  # a GUI that publishes its idle state periodically
    assert stack.send(3.0) == ("estop", 0.0)
    assert stack.trigger("reset").success and stack.send(1.0) == ("ok", 1.0)
    log = stack.text()
    assert "EMERGENCY STOP (topic)" in log and "EMERGENCY STOP (service)" in log
    assert "reset refused (a client of it: /test_peer)" in log
    assert (
        "RESET by a client of the reset service (/test_peer): cleared the stop from the topic"
        in log
    )


def test_parameters_set_at_runtime_are_applied_or_refused_with_a_reason(stack):
    assert stack.set(command_limit=2.0) == (True, "")
    assert stack.send(5.0) == ("clipped", 2.0)  # applied from the next command on
    ok, why = stack.set(command_limit=-1.0)  # out of its range
    assert not ok and why
    ok, why = stack.set(position_min=1.0, position_max=0.0)  # together invalid: neither set
    assert not ok and "position_min must be below position_max" in why
    assert stack.set(position_min=-1.0) == (True, "")  # subscribes to the encoder now
    ok, why = stack.set(driver="sim")  # read at configure
    assert not ok and "read at configure" in why
    ok, why = stack.set(driver="bogus")
    assert not ok and "driver must be one of null, sim, serial" in why
    for name, value in (("frame_rate", 500.0), ("actuation_delay", 0.0), ("autostart", False)):
        ok, why = stack.set(**{name: value})
        assert not ok and "read-only" in why.lower(), (name, why)
    # position limits and no encoder reading: no drive at all (it used to pass)
    assert stack.send(5.0) == ("no_position", 0.0)
    assert stack.set(position_min=float("-inf")) == (True, "")  # none again
    assert stack.send(5.0) == ("clipped", 2.0)  # the refused sets changed nothing
    assert stack.set(command_limit=float("inf")) == (True, "")  # unlimited: an explicit choice
    assert stack.send(500.0) == ("ok", 500.0)


def test_position_limits_set_while_servoing_act_from_the_next_encoder_reading(stack):
    """The README's "limits apply from the next command" for the position limits too: set on
    an active node without limits, the encoder subscription is made then, and a drive further
    out of [position_min, position_max] is refused once the encoder is read."""
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState

    node = stack.peer.node
    enc = node.create_publisher(JointState, "/actuator/encoder", qos_profile_sensor_data)
    assert stack.send(1.0) == ("ok", 1.0)
    assert stack.set(position_min=-0.5, position_max=0.5) == (True, "")
    assert stack.peer.spin_until(lambda: enc.get_subscription_count() > 0, 10.0)
    # the encoder at the frame rate (a reading older than the watchdog's window is none)
    node.create_timer(0.01, lambda: enc.publish(JointState(position=[0.6])))
    stack.peer.spin_until(lambda: False, 0.2)
    assert stack.send(1.0) == ("position_limit", 0.0)  # further out: refused
    assert stack.send(-1.0) == ("ok", -1.0)  # back towards the travel: allowed
    assert "limits now position_max 0.5, position_min -0.5" in stack.text()


def test_a_lifecycle_manager_configures_activates_and_reconfigures_it(processes, peer, tmp_path):
    stack = Stack(peer, processes, tmp_path / "actuator.log")  # autostart false: the default
    assert stack.lifecycle() == "unconfigured" and stack.state() == "inactive"
    assert stack.set(driver="sim") == (True, "")  # unconfigured: taken at the next configure
    assert stack.transition("configure") and stack.transition("activate")
    assert stack.lifecycle() == "active" and stack.state() == "active"
    assert "configured with the sim driver" in stack.text()
    assert stack.send(1.5) == ("ok", 1.5)
    assert stack.transition("deactivate") and stack.state() == "inactive"
    assert stack.transition("cleanup")
    assert stack.set(driver="null", position_min=-1.0, position_max=1.0) == (True, "")
    assert stack.transition("configure") and stack.transition("activate")
    assert "configured with the null driver" in stack.text()
    assert stack.send(1.0) == ("no_position", 0.0)  # position limits, and no encoder


@contextlib.contextmanager
def serial_board(answer=None) -> Iterator[int]:
    """A pseudo-terminal for the serial driver (its slave end yielded), with a motor board
    answering each line with `answer()` when given; closed at the end."""
    master, slave = pty.openpty()
    if answer is not None:
        answering_board(master, answer)
    try:
        yield slave
    finally:
        os.close(master)
        os.close(slave)


def answering_board(master: int, answer) -> None:
    """A motor board on the pseudo-terminal's `master` end: each line it reads gets
    `answer()`; it ends when the test closes the terminal."""

    def serve() -> None:
        buf = b""
        while True:
            try:
                chunk = os.read(master, 64)
                if not chunk:
                    return
                buf += chunk
                while b"\n" in buf:
                    _, buf = buf.split(b"\n", 1)
                    os.write(master, answer())
            except OSError:  # the test closed the terminal
                return

    threading.Thread(target=serve, daemon=True).start()


def serial_stack(peer, processes, tmp_path, slave: int, *params: str) -> Stack:
    """An actuator on the serial driver, its board a pseudo-terminal (no board watchdog)."""
    return Stack(
        peer,
        processes,
        tmp_path / "actuator.log",
        *("driver:=serial", f"port:={os.ttyname(slave)}", "board_watchdog_periods:=0", *params),
    )


def test_the_serial_driver_needs_explicit_soft_limits(processes, peer, tmp_path):
    with serial_board() as slave:
        stack = serial_stack(peer, processes, tmp_path, slave)
        assert not stack.transition("configure")
        assert "the serial driver needs explicit soft limits" in stack.text()
        assert stack.lifecycle() == "unconfigured"


def test_a_driver_fault_latches_the_stop(processes, peer, tmp_path):
    """The board stops acknowledging: the stop latches with the driver as its source and the
    state says so; the zero drive is still tried on each command; the board's recovery clears
    nothing; a reset does."""
    answers = {"ok": True}
    with serial_board(lambda: b"OK\n" if answers["ok"] else b"FAULT overcurrent\n") as slave:
        stack = serial_stack(
            peer,
            processes,
            tmp_path,
            slave,
            *("expect_ack:=true", "position_min:=-.inf", "position_max:=.inf", "autostart:=true"),
        )
        assert stack.send(1.0) == ("ok", 1.0)
        answers["ok"] = False
        assert stack.send(1.0) == ("driver_error", 0.0)
        assert stack.state() == "stopped"
        assert "emergency stop from the driver" in stack.states[-1].message
        assert stack.send(1.0) == ("driver_error", 0.0)  # zero still tried, and failing
        answers["ok"] = True  # the board answers again: the stop stays latched
        assert stack.send(1.0) == ("estop", 0.0)
        assert stack.trigger("reset").success
        assert stack.send(1.0) == ("ok", 1.0)


def test_a_board_that_fails_at_activation_sends_the_node_through_on_error(
    processes, peer, tmp_path
):
    """Activation sends a zero drive first; a board that answers an error fails the transition:
    on_error closes the driver and the node is back to unconfigured, ready to configure again."""
    with serial_board(lambda: b"FAULT\n") as slave:
        stack = serial_stack(
            peer,
            processes,
            tmp_path,
            slave,
            *("expect_ack:=true", "position_min:=-1.0", "position_max:=1.0"),
        )
        assert stack.transition("configure")
        assert not stack.transition("activate")
        assert stack.lifecycle() == "unconfigured"
        assert "not activated" in stack.text() and "error processing" in stack.text()
