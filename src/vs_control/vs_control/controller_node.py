"""`controller_node`: /tracker/centroid -> /control/command, designed at start-up from a model.

The command is stamped with the centroid's stamp (the frame that produced it). The reference is
the `reference` parameter (pixels), a /control/reference message, or, when neither is given,
`reference_steps` ([t0, offset0, t1, offset1, ...], s and pixels) relative to the first centroid
taken once the node has listened REFERENCE_SETTLE s and no reference source is on the graph
(a restarted controller waits for the stack's latched reference, its law held).
The reference in force is published on /control/reference_active (latched) whenever it
changes, stamped with the first frame it holds for: the reference at any frame is the latest one
stamped at or before it (one message per step instead of one per frame keeps the loop light).
While /actuator/state says the actuator is stopped or inactive, or none came for ACTUATOR_SILENT
s (the actuator's heartbeat stopped: it died), the law is held (zero commands,
no integration) and restarts bumplessly when it is active again, or newly activated (its
`active_since` changed: a restarted actuator). A centroid stamped more than
one frame period after the last one means frames were missed (a skipped image, a lost message):
the law steps over them with the command the actuator held and the design plant's prediction
(vs_control.servo, up to MAX_MISSED frames; `frames_bridged` on /diagnostics). Centroids
stamped at another rate than `frame_rate` (vs_common.loop_timing.FrameRateCheck) latch a refusal
to servo: zero commands, one error line, an error on /diagnostics, until the node is restarted.
"""

from __future__ import annotations

import json
import math
import time

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PointStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from vs_common import topics as T
from vs_common.callbacks import CommandAnswer
from vs_common.diagnostics import LatencyWindow, StatusPublisher
from vs_common.loop_timing import ACTUATOR_SILENT, STAMP_TOLERANCE, FrameRateCheck
from vs_common.node import VsNode, run
from vs_common.parameters import (
    Parameter,
    ParameterSchema,
    ParameterValues,
    StartupError,
    actuation_delay_parameter,
    qos_parameter,
)
from vs_common.qos import profile
from vs_common.stamps import from_stamp
from vs_model.errors import ModelError
from vs_model.loop import LoopModel
from vs_model.modelfile import dumps, loads
from vs_model.testbed import TESTBED

from .excitation import ServoExcitation, servo_excitation
from .servo import (
    KINDS,
    ServoSettings,
    VisualServo,
    build_controller,
    design_model,
    reference_schedule,
    resolve_kind,
)
from .synthesis import Controller

PARAMETERS = ParameterSchema(
    Parameter(
        "kind",
        "auto",
        "controller (auto: deadbeat up to one frame of actuation delay, else rst with an"
        " integrator)",
        choices=KINDS,
    ),
    Parameter("model", "paper", "design model: file or built-in"),
    Parameter("frame_rate", 100.0, "loop rate, Hz", 1.0, 5000.0),
    Parameter("motor_velocity_gain", TESTBED.motor_velocity_gain, "K_M", 1e-9, 1e9),
    Parameter("interaction_gain", TESTBED.interaction_gain, "K_I, px/rad", 1e-9, 1e9),
    Parameter("reference_kind", "ramp", "deadbeat target", choices=("step", "ramp")),
    Parameter("natural_period", 10.0, "rst: 1/(wn T)", 0.1, 1e4),
    Parameter("integrator", False, "rst: add an integrator"),
    Parameter("threshold", 0.0, "integrate only above |e|, px", 0.0, 1e6),
    Parameter("p_gain", 0.5, "p: u = p_gain e / K", 1e-6, 2.0),
    actuation_delay_parameter(),
    Parameter("reference", math.nan, "reference, px (NaN: use reference_steps)"),
    Parameter(
        "command_limit",
        100.0,
        "|u| bound, remembered (anti-windup); the actuator's default limit",
        1e-9,
        math.inf,
    ),
    Parameter(
        "reference_steps", [0.2, 10.0, 0.7, 0.0], "[t, offset px, ...] after the first centroid"
    ),
    Parameter(
        "excite",
        0.0,
        "a multisine added to the reference, peak px (0: none; vs_control.excitation)",
        0.0,
        1000.0,
    ),
    Parameter(
        "excite_period", 0.0, "excitation period, s (0: from the loop's bandwidth)", 0.0, 600.0
    ),
    Parameter("excite_seed", 0, "excitation phases' seed", 0, 2**31 - 1),
    qos_parameter("command", "best_effort"),
    qos_parameter("reference_active", "latched"),
    qos_parameter("centroid", "best_effort"),
    qos_parameter("reference", "latched"),
)


def stamp_refusal(stamp: float, now: float, last: float | None) -> str | None:
    """Why a centroid stamped `stamp` arriving at `now` (s) after one stamped `last` is not
    servoed on: 'from the future' (more than STAMP_TOLERANCE ahead), 'out of order' (before
    `last` by at most STAMP_TOLERANCE), 'restart' (before it by more: the time base
    restarted, the sequence starts again), or None."""
    if stamp - now > STAMP_TOLERANCE:
        return "from the future"
    if last is not None and stamp < last:
        return "out of order" if last - stamp <= STAMP_TOLERANCE else "restart"
    return None


# s from the node's start before it takes the reference_steps' origin: the latched reference
# of a source already on the graph reaches a restarted controller within it (discovery)
REFERENCE_SETTLE = 0.5


class ControllerNode(VsNode):
    """Visual servo on the x coordinate of the centroid: /tracker/centroid -> /control/command."""

    PARAMETERS = PARAMETERS

    def __init__(self) -> None:
        super().__init__("controller")
        v = PARAMETERS.declare(self)
        self.design_law(v)
        self.wire(v)
        self.started = time.monotonic()
        # the actuator's state: the law is held while it is stopped or inactive
        self.actuator_state = "unknown"
        self.actuator_since = ""  # the actuator's last activation (a restart changes it)
        self.actuator_heard = -math.inf  # steady s: its last state (a heartbeat)
        self.counts = dict.fromkeys(
            (
                "commands",
                "held",
                "lost",
                "at_limit",
                "centroids_refused",
                "references_refused",
                "redesigns",
            ),
            0,
        )
        self.latency = LatencyWindow()  # image stamp to the command published, s
        self.status = StatusPublisher(self, self.diagnostics)
        self.publish_design()
        self.offer: str | None = None  # the last model offered (YAML)
        if self.excitation is not None:
            self.get_logger().info(
                f"exciting the reference: {self.excitation.rms():.3g} px rms on"
                f" {len(self.excitation.plan.lines)} lines of {self.excitation.plan.f0:.3g} Hz"
            )

    def design_law(self, v: ParameterValues) -> None:
        """The settings from the parameters, the design model, the law and its servo."""
        s = ServoSettings(
            kind=v.text("kind"),
            model=v.text("model"),
            frame_rate=v.number("frame_rate"),
            motor_velocity_gain=v.number("motor_velocity_gain"),
            interaction_gain=v.number("interaction_gain"),
            reference=v.text("reference_kind"),
            natural_period=v.number("natural_period"),
            integrator=v.flag("integrator"),
            threshold=v.number("threshold"),
            p_gain=v.number("p_gain"),
            actuation_delay=v.number("actuation_delay"),
        )
        ref = v.number("reference")
        self.limit = limit = v.number("command_limit")
        self.steps = v.sequence("reference_steps")
        asked = s.kind
        self.settings = s = resolve_kind(s)
        try:
            self.design = design_model(s)
            self.controller = build_controller(s, self.design)
            self.servo = VisualServo(self.controller, s.threshold, limit=limit)
            self.excitation = excitation_of(self.controller, v, s.frame_rate)
        except ModelError as exc:
            raise StartupError(str(exc)) from None
        self.excite_origin: float | None = None  # stamp of the excitation's frame 0
        self.fixed_reference = math.isfinite(ref)
        self.base_reference = ref  # the reference without the excitation, px
        if self.fixed_reference:
            self.servo.set_reference(ref)
        self.origin: tuple[float, float] | None = None
        self.published_reference = math.nan
        self.period = 1.0 / s.frame_rate
        self.last_frame: float | None = None  # stamp of the last centroid, s
        self.rate_check = FrameRateCheck(s.frame_rate, max_gap_periods=10.0)
        self.refused = ""  # why the law is held for good (a frame-rate mismatch), latched
        self.get_logger().info(
            ("auto: " if asked == "auto" else "")
            + f"{s.kind} for an actuation delay of {s.actuation_delay * 1e3:.3g} ms:"
            f" {self.controller.difference_equation()}"
        )

    def wire(self, v: ParameterValues) -> None:
        """The node's publishers, subscriptions and service."""
        self.pub = self.create_publisher(JointState, T.COMMAND.name, v.qos("command"))
        self.answer = CommandAnswer(self.pub)
        self.pub_ref = self.create_publisher(
            PointStamped, T.REFERENCE_ACTIVE.name, v.qos("reference_active")
        )
        self.create_subscription(PointStamped, T.CENTROID.name, self.on_centroid, v.qos("centroid"))
        self.reference_sub = self.create_subscription(
            PointStamped, T.REFERENCE.name, self.on_reference, v.qos("reference")
        )
        self.create_subscription(
            DiagnosticStatus, T.ACTUATOR_STATE.name, self.on_actuator_state, profile("latched")
        )
        self.pub_excitation = self.create_publisher(String, T.EXCITATION.name, profile("latched"))
        self.pub_design = self.create_publisher(String, T.DESIGN_MODEL.name, profile("latched"))
        self.create_subscription(String, T.MODEL_OFFER.name, self.on_offer, profile("latched"))
        self.create_service(Trigger, T.LOAD_OFFERED_MODEL, self.on_load_offered_model)

    # The design model: published, offered, replaced on request.
    def publish_design(self) -> None:
        """The model the law is designed on, as model-file YAML (latched)."""
        self.pub_design.publish(String(data=dumps(self.design)))

    def on_offer(self, msg: String) -> None:
        self.offer = msg.data
        self.get_logger().info(
            f"a model is offered on {T.MODEL_OFFER.name}: {T.LOAD_OFFERED_MODEL} redesigns on it"
        )

    def on_load_offered_model(
        self, request: Trigger.Request, response: Trigger.Response
    ) -> Trigger.Response:
        """Redesign on the offered model and switch bumplessly (the operator's decision)."""
        del request
        try:
            if self.offer is None:
                raise ModelError(f"no model offered on {T.MODEL_OFFER.name}")
            model = offered_model(self.offer)
            controller = build_controller(self.settings, model)
        except ModelError as exc:
            response.success, response.message = False, str(exc)
            self.get_logger().warn(f"not redesigned: {exc}")
            return response
        self.servo.switch(controller)
        self.controller, self.design = controller, model.with_frame_rate(self.settings.frame_rate)
        self.publish_design()
        self.counts["redesigns"] += 1
        response.success = True
        response.message = f"redesigned on {model.describe()}: {controller.difference_equation()}"
        self.get_logger().info(response.message + " (switched bumplessly)")
        return response

    def on_actuator_state(self, msg: DiagnosticStatus) -> None:
        values = {kv.key: kv.value for kv in msg.values}
        state = values.get("state", "invalid")  # a state without one holds the law too
        since = values.get("active_since", "")
        silent = self.actuator_silent()
        self.actuator_heard = time.monotonic()
        if (state, since) == (self.actuator_state, self.actuator_since) and not silent:
            return
        if state == "active" and self.actuator_state != "unknown":
            # active again, or newly activated (a restarted actuator): the law ran against a
            # motor that did not move, so it starts again from the next centroid
            self.servo.hold()
            self.get_logger().info(
                "actuator active: the law restarts from the next centroid (bumpless)"
            )
        elif state != "active":  # once a second per state: a stray publisher may flood it
            self.report("warn", f"actuator {msg.message}: law held, commanding 0", key=state)
        self.actuator_state, self.actuator_since = state, since

    def actuator_silent(self) -> bool:
        """An actuator was heard, but not for ACTUATOR_SILENT s (steady clock): gone."""
        return (
            self.actuator_state != "unknown"
            and time.monotonic() - self.actuator_heard > ACTUATOR_SILENT
        )

    @property
    def held(self) -> bool:
        """The actuator is known and not active, or silent (gone): the law is held."""
        if self.actuator_silent():
            if self.actuator_state != "silent":
                self.servo.hold()
                self.get_logger().warn(
                    f"actuator silent for {ACTUATOR_SILENT:g} s (gone?): law held, commanding 0"
                )
                self.actuator_state = "silent"
            return True
        return self.actuator_state not in ("active", "unknown")

    def diagnostics(self) -> tuple[str, str, dict[str, object]]:
        """Level, message and values of this node's /diagnostics status."""
        if self.refused:
            level, message = "error", f"refusing to servo: {self.refused}"
        else:
            level, message = (
                ("warn", f"law held: actuator {self.actuator_state}")
                if self.held
                else (("warn", "marker lost") if self.servo.lost else ("ok", "servoing"))
            )
        values = {
            **self.counts,
            "frames_bridged": self.servo.bridged,
            "reference_px": f"{self.servo.reference:.3f}",
            "actuator_state": self.actuator_state,
            "stamp_rate_hz": f"{self.rate_check.measured:.4g}",
            **self.latency.summary(),
        }
        return level, message, values

    def check_rate(self, stamp: float) -> None:
        """Latch a refusal to servo once the centroids' stamps disagree with frame_rate: a law
        designed for another frame period would drive the loop unstable."""
        if self.refused:
            return
        why = self.rate_check.add(stamp)
        if why:
            self.refused = why
            self.get_logger().error(f"refusing to servo, commanding 0: {why}")

    def awaiting_reference(self) -> bool:
        """Before the reference_steps' origin is taken: a controller started into a running
        graph (restarted) first listens REFERENCE_SETTLE s for the stack's reference, and
        waits for it while a reference source is on the graph, its law held."""
        if time.monotonic() - self.started < REFERENCE_SETTLE:
            return True
        topic = self.reference_sub.topic_name
        if self.count_publishers(topic) == 0:
            return False
        self.report(
            "warn",
            f"waiting for the reference on {topic} (a publisher is on the"
            " graph): law held, commanding 0",
            period=10.0,
        )
        return True

    def on_reference(self, msg: PointStamped) -> None:
        if math.isfinite(msg.point.x):
            self.servo.set_reference(msg.point.x)
            self.base_reference = msg.point.x
            self.fixed_reference = True
        else:
            self.counts["references_refused"] += 1
            self.report("warn", "ignoring a non-finite reference")

    def on_centroid(self, msg: PointStamped) -> None:
        t = from_stamp(msg.header.stamp)
        if self.answer.repeated(t):  # a resent frame: answered again, the law unchanged
            return
        refused = stamp_refusal(t, self.get_clock().now().nanoseconds * 1e-9, self.last_frame)
        if refused == "restart":  # the time base restarted (sim time from 0 again)
            self.last_frame = None
        elif refused is not None:  # no command: the actuator holds, its watchdog is the bound
            self.counts["centroids_refused"] += 1
            self.report("warn", f"centroid stamped {t:.6f} s: {refused}: ignored", key=refused)
            return
        x = msg.point.x
        waiting = False
        if not self.fixed_reference and math.isfinite(x):
            waiting = self.origin is None and self.awaiting_reference()
            if not waiting:
                if self.origin is None:
                    self.origin = (t, x)
                self.base_reference = reference_schedule(
                    self.steps, self.origin[1], t - self.origin[0]
                )
        if self.excitation is not None and math.isfinite(self.base_reference):
            self.servo.set_reference(self.base_reference + self.excitation_at(t))
        elif not self.fixed_reference and math.isfinite(x) and not waiting:
            self.servo.set_reference(self.base_reference)
        missed = 0
        if self.last_frame is not None and t > self.last_frame:
            missed = max(round((t - self.last_frame) / self.period) - 1, 0)
        self.last_frame = t if self.last_frame is None else max(t, self.last_frame)
        self.check_rate(t)
        hold = self.held or self.refused or waiting
        out = self.servo.hold() if hold else self.servo.update(x, missed)
        if out.status == "lost":
            self.report("warn", "marker lost: commanding the safe output (0) until it returns")
        elif out.status == "recovered":
            self.get_logger().info("marker back: control resumed from rest")
        cmd = JointState()
        cmd.header = msg.header
        cmd.name = ["arm"]
        cmd.velocity = [out.command]
        self.answer.send(cmd)
        self.latency.add(self.get_clock().now().nanoseconds * 1e-9 - t)
        c = self.counts
        c["commands"] += 1
        c["held"] += out.status == "held"
        c["lost"] += out.status == "lost"
        c["at_limit"] += abs(out.command) >= self.limit
        if self.servo.reference != self.published_reference:  # a change (NaN: none yet)
            ref = PointStamped()
            ref.header = msg.header
            ref.point.x = self.published_reference = self.servo.reference
            self.pub_ref.publish(ref)

    def excitation_at(self, t: float) -> float:
        """The excitation at the frame stamped t (s), px; its frame 0 is the first asked for,
        announced on control/excitation."""
        exc = self.excitation
        assert exc is not None
        if self.excite_origin is None:
            self.excite_origin = t
            meta = {**exc.metadata(), "start_stamp": t}
            self.pub_excitation.publish(String(data=json.dumps(meta)))
        return exc.offset(round((t - self.excite_origin) / self.period))

    def destroy_node(self) -> None:
        c = self.counts
        self.get_logger().info(
            f"{c['commands']} commands: {c['held']} with the law held, {c['lost']} with the"
            f" marker lost, {c['at_limit']} at the command limit, {self.servo.bridged} frames"
            " bridged" + (f"; refused to servo: {self.refused}" if self.refused else "")
        )
        super().destroy_node()


def excitation_of(
    controller: Controller, v: ParameterValues, fs: float
) -> ServoExcitation | None:
    """The excitation the parameters ask for (None with `excite` 0)."""
    amplitude = v.number("excite")
    if amplitude <= 0.0:
        return None
    period = v.number("excite_period")
    return servo_excitation(
        controller,
        fs,
        amplitude,
        period if period > 0.0 else None,
        v.integer("excite_seed"),
    )


def offered_model(text: str) -> LoopModel:
    """The model of an offer's YAML text (ModelError if it is not a model file)."""
    return loads(text, "offered")


def main(args: list[str] | None = None) -> int:
    """Console script `controller_node`."""
    return run(ControllerNode, args, name="controller_node")


if __name__ == "__main__":
    raise SystemExit(main())
