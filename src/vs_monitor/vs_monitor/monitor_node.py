"""`monitor_node`: does the controller's design model still fit the running loop?

Reads /tracker/centroid, /actuator/encoder and /control/command, and the servo's excitation
announced on control/excitation (vs_control.excitation: its lines and first frame's stamp);
keeps, over a sliding `window` (s, whole periods, moved by one period), the camera and motor
responses at the excited lines and their error against the design model, in the noise units
the diagnosis uses (vs_analysis.monitor_live); a window in which control/reference_active
steps (not the excitation alone) is left out. The design model is the controller's, from
control/design_model (or the `model` parameter), with the `effects` the rig is known to have
added. The verdict goes on /diagnostics (status `<namespace>/monitor`: fits, noise_ratio,
window_s and, once the model no longer fits, effect and param.<name>). A window that does not
fit is diagnosed (vs_analysis.diagnose, in a process of its own: vs_monitor.worker) and
the improved model is offered on monitor/model_offer (latched model-file YAML, and written to
`offer_file` when set). Nothing adapts by itself: the controller redesigns on the offer only
when control/load_offered_model is called. A new design model on control/design_model is
judged from the window a period after it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import replace
from pathlib import Path

from geometry_msgs.msg import PointStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from vs_analysis.frequency import AnalysisError
from vs_analysis.monitor import DEFAULT_WINDOW_S, ExcitedLines, WindowJudge, WindowVerdict
from vs_analysis.monitor_live import LiveMonitor, new_judge
from vs_common import topics as T
from vs_common.diagnostics import StatusPublisher
from vs_common.node import VsNode, run, timer_clock
from vs_common.parameters import Parameter, ParameterSchema, StartupError, qos_parameter
from vs_common.qos import deep, profile
from vs_common.stamps import from_stamp
from vs_model.effects import parse_effect
from vs_model.errors import ModelError
from vs_model.loop import LoopModel
from vs_model.modelfile import load

from .status import model_of_yaml, model_yaml, verdict_status
from .worker import judged, judging_process

QUEUE = 200  # messages kept per loop topic

PARAMETERS = ParameterSchema(
    Parameter("frame_rate", 100.0, "loop rate, Hz", 1.0, 5000.0),
    Parameter("window", DEFAULT_WINDOW_S, "window, s (whole periods, at least 2)", 0.01, 600.0),
    Parameter("model", "", "design model: file or built-in ('': the controller's)"),
    Parameter(
        "effects",
        [""],
        "effects the rig is known to have, added to the design model (NAME:PARAM=VALUE)",
    ),
    Parameter("offer_file", "", "also write the offered model here ('': only publish it)"),
    qos_parameter("centroid", "sensor_data"),
    qos_parameter("encoder", "sensor_data"),
    qos_parameter("command", "sensor_data"),
)


class MonitorNode(VsNode):
    """The model-health monitor: verdicts on /diagnostics, offers on monitor/model_offer."""

    PARAMETERS = PARAMETERS

    def __init__(self) -> None:
        super().__init__("monitor")
        v = PARAMETERS.declare(self)
        self.fs = v.number("frame_rate")
        self.window = v.number("window")
        self.extra = [s for s in (e.strip() for e in v.sequence("effects")) if s]
        self.offer_file = v.text("offer_file")
        try:
            for spec in self.extra:
                parse_effect(spec)
            own = v.text("model")
            self.own_model = load(own, self.fs) if own else None
        except ModelError as exc:
            raise StartupError(str(exc)) from None
        self.model: LoopModel | None = None
        self.live: LiveMonitor | None = None
        self.judge: WindowJudge | None = None
        self.model_version = 0  # the models judged against: a verdict on an old one is dropped
        self.worker = judging_process()
        self.pending: tuple[int, Future[tuple[WindowVerdict | str, WindowJudge]]] | None = None
        self.verdict: WindowVerdict | None = None
        self.counts = {"windows": 0, "alarms": 0, "offers": 0, "left_out": 0}
        self.latest_stamp = math.nan
        self.offered = ""  # the model on offer (YAML)
        if self.own_model is not None:
            self.set_model(self.own_model)
        for topic, field, qos in (
            (T.CENTROID, "centroid", v.qos("centroid")),
            (T.ENCODER, "encoder", v.qos("encoder")),
            (T.COMMAND, "command", v.qos("command")),
        ):
            kind = PointStamped if field == "centroid" else JointState
            self.create_subscription(kind, topic.name, self._sample(field), deep(qos, QUEUE))
        latched = profile("latched")
        self.create_subscription(  # every frame's while excited: the windows it steps in
            PointStamped, T.REFERENCE_ACTIVE.name, self._sample("reference"), deep(latched, QUEUE)
        )
        self.create_subscription(String, T.EXCITATION.name, self.on_excitation, latched)
        self.create_subscription(String, T.DESIGN_MODEL.name, self.on_design_model, latched)
        self.pub_offer = self.create_publisher(String, T.MODEL_OFFER.name, latched)
        self.status = StatusPublisher(self, self.diagnostics)
        self.create_timer(0.1, self.tick, clock=timer_clock(self))

    # Inputs.
    def _sample(self, role: str) -> Callable[[PointStamped | JointState], None]:
        def on(msg: PointStamped | JointState) -> None:
            if isinstance(msg, PointStamped):
                value = msg.point.x
                if role == "centroid":
                    self.latest_stamp = from_stamp(msg.header.stamp)
            elif role == "encoder":
                value = msg.position[0] if len(msg.position) else math.nan
            else:
                value = msg.velocity[0] if len(msg.velocity) else math.nan
            if self.live is not None:
                self.live.add(role, from_stamp(msg.header.stamp), float(value))

        return on

    def on_excitation(self, msg: String) -> None:
        try:
            meta = json.loads(msg.data)
            lines = ExcitedLines.from_metadata(meta)
            lines = replace(lines, start=0)
            self.live = LiveMonitor(self.fs, lines, float(meta["start_stamp"]), self.window)
        except (ValueError, KeyError, TypeError, AssertionError, AnalysisError) as exc:
            self.report("error", f"unusable excitation on {T.EXCITATION.name}: {exc}")
            return
        self.get_logger().info(
            f"excitation: {len(lines.lines)} lines of {self.fs / lines.period:.3g} Hz;"
            f" windows of {self.live.window_s:g} s every {lines.period / self.fs:g} s"
        )

    def on_design_model(self, msg: String) -> None:
        if self.own_model is not None:
            return
        try:
            model = model_of_yaml(msg.data, "design")
        except ModelError as exc:
            self.report("error", f"unusable design model on {T.DESIGN_MODEL.name}: {exc}")
            return
        self.set_model(model)
        if self.live is not None and math.isfinite(self.latest_stamp):
            self.live.restart_after(self.latest_stamp)
        self.get_logger().info(f"judging against {self.model.describe()}")  # type: ignore[union-attr]

    def set_model(self, model: LoopModel) -> None:
        """The model the windows are judged against: `model` with the rig's known effects."""
        for spec in self.extra:
            model = model.with_effect(parse_effect(spec))
        self.model = model
        self.judge = None  # a new judge at the next window (tick)
        self.model_version += 1

    # The verdicts.
    def tick(self) -> None:
        """Take a finished verdict, then give the worker the next due window."""
        if self.pending is not None:
            version, future = self.pending
            if not future.done():
                return
            self.pending = None
            verdict, judge = future.result()
            if version == self.model_version:  # else judged against a model since replaced
                self.judge = judge
                self.take(verdict)
        if self.live is None or self.model is None:
            return
        due = self.live.due()
        if due is None:
            return
        if self.judge is None:
            self.judge = new_judge(self.model, self.fs)
        future = self.worker.submit(judged, self.judge, due, self.live.lines)
        self.pending = (self.model_version, future)

    def take(self, verdict: WindowVerdict | str) -> None:
        """A window's verdict (or why it was left out): the status, the log, an offer."""
        if isinstance(verdict, str):
            self.counts["left_out"] += 1
            self.report("warn", f"a window left out: {verdict}", period=10.0)
            return
        self.counts["windows"] += 1
        was, self.verdict = self.verdict, verdict
        self.counts["alarms"] += not verdict.fits
        self.status.publish()
        changed = was is None or (was.fits, was.effect) != (verdict.fits, verdict.effect)
        if changed:
            level, message, _ = self.diagnostics()
            self.report("info" if level == "ok" else "warn", message, period=0.0)
        if verdict.diagnosis is not None:
            self.offer(verdict.diagnosis.improved)

    def offer(self, model: LoopModel) -> None:
        """Offer the improved model (latched; and to `offer_file`) unless it is the one on
        offer (a window judged by the last diagnosis)."""
        text = model_yaml(model)
        if text == self.offered:
            return
        self.offered = text
        self.pub_offer.publish(String(data=text))
        self.counts["offers"] += 1
        where = T.MODEL_OFFER.name
        if self.offer_file:
            try:
                Path(self.offer_file).write_text(text)
                where += f" and in {self.offer_file}"
            except OSError as exc:
                self.report("error", f"cannot write {self.offer_file}: {exc}")
        self.get_logger().info(
            f"offered {model.describe()} on {where}: call {T.LOAD_OFFERED_MODEL} to redesign"
        )

    def diagnostics(self) -> tuple[str, str, dict[str, object]]:
        """Level, message and values of this node's /diagnostics status."""
        if self.live is None:
            waiting = f"waiting for the excitation on {T.EXCITATION.name}"
        elif self.model is None:
            waiting = f"waiting for the design model on {T.DESIGN_MODEL.name}"
        else:
            waiting = "collecting the first window"
        window = self.live.window_s if self.live is not None else self.window
        level, message, values = verdict_status(self.verdict, window, waiting)
        live = self.live
        skipped, refused = (live.skipped, live.refused) if live is not None else (0, 0)
        return level, message, {**values, **self.counts, "skipped": skipped, "refused": refused}

    def destroy_node(self) -> None:
        self.worker.shutdown(wait=True, cancel_futures=True)
        c = self.counts
        self.get_logger().info(
            f"{c['windows']} windows judged, {c['alarms']} not fitting, {c['offers']} models"
            f" offered, {c['left_out']} left out"
        )
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Console script `monitor_node`."""
    return run(MonitorNode, args, name="monitor_node")


if __name__ == "__main__":
    raise SystemExit(main())
