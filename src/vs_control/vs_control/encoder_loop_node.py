"""Nodes that drive the arm from the encoder: `ident_node` (the paper's Fig. 5 experiment) and
`calibrate_node` (the preliminary K_M, K_I procedure). Both publish /control/command stamped with
the encoder sample, collect /tracker/centroid by stamp, and publish their result as JSON on the
latched topic `<name>/result` (std_msgs/String; also printed) before they finish.

A stack starts them when it is ready: with `wait_for_start` true the node listens to the
encoder only from a call of its `<name>/start` service (std_srvs/Trigger), so a sim that waits
for its encoder readers (`wait_for`, as `vs launch` sets it) holds frame 0 until then; otherwise
it starts on the first encoder sample. A start while running, or after the end, is refused
with the reason.

The experiment's frames follow from the stamps: it starts at the first frame it receives once
the camera is seen (a centroid), announces its last frame on `vs/last_frame` (latched; a sim
ends the run with that frame) and answers that frame with a zero command (the arm stops). On
sim time (`use_sim_time`: a lockstep sim, which waits for each command) the first frame waits
for its own centroid before it is answered, so a run's frames do not depend on which message
came first; on the live clock each frame without a centroid yet is answered with zero. After
the last frame the node waits up to CENTROID_WAIT_S wall s for the tracker's centroids to
reach it, then publishes its result and finishes.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import yaml
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PointStamped
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.subscription import Subscription
from sensor_msgs.msg import JointState
from std_msgs.msg import Header, String
from std_srvs.srv import Trigger

from vs_common import topics as T
from vs_common.callbacks import CommandAnswer
from vs_common.node import VsNode, run
from vs_common.parameters import Parameter, ParameterSchema, StartupError, qos_parameter
from vs_common.qos import deep, profile
from vs_common.stamps import from_stamp, to_stamp
from vs_model.bla import Layout, bla
from vs_model.errors import ModelError
from vs_model.sine import phasor, ratio_db_deg
from vs_model.testbed import TESTBED

from .calibration import calibration_commands, estimate
from .frame_record import FrameSeries, SampleRecord
from .identification import Segment, SteppedSine, encoder_loop_gain, format_result
from .multisine import Multisine, odd_multisine

CENTROID_WAIT_S = 5.0  # the longest an experiment holds still for the tracker's centroids
RESULT_ACK_S = 2.0  # s the result may wait for its subscribers' acknowledgement
CENTROID_QUEUE = 2000  # centroids the subscription keeps when they come in a burst


ENCODER_LOOP = ParameterSchema(
    Parameter("frame_rate", 100.0, "frame rate, Hz", 1.0, 5000.0),
    Parameter("motor_velocity_gain", TESTBED.motor_velocity_gain, "K_M, rad/s per unit", 1e-9, 1e9),
    Parameter("wait_for_start", False, "command 0 until the node's start service is called"),
    qos_parameter("command", "best_effort"),
    qos_parameter("encoder", "sensor_data"),
    qos_parameter("centroid", "sensor_data"),
)


class EncoderLoopNode(VsNode):
    """Shared plumbing: encoder in, command out, centroids by stamp."""

    def __init__(self, name: str, schema: ParameterSchema) -> None:
        super().__init__(name)
        self.values = v = schema.declare(self)
        self.fs = v.number("frame_rate")
        self.k_m = v.number("motor_velocity_gain")
        self.pub = self.create_publisher(JointState, T.COMMAND.name, v.qos("command"))
        self.answer = CommandAnswer(self.pub)
        self.encoder_qos = v.qos("encoder")
        self.encoder_sub: Subscription | None = None  # made at the start
        # a record of the experiment, not a loop input: a lagging tracker's burst is kept
        centroid_qos = deep(v.qos("centroid"), CENTROID_QUEUE)
        self.create_subscription(PointStamped, T.CENTROID.name, self.on_centroid, centroid_qos)
        self.k = 0  # frames of the experiment answered
        self.length = 1  # frames of the experiment, its last (a stop) included: plan_length
        self.unseen = 0  # frames held still before it, waiting for the first centroid
        self.lockstep = bool(self.get_parameter("use_sim_time").value)
        self.pending: JointState | None = None  # lockstep: a frame, until its centroid is in
        self.hold_for_camera = True  # lockstep: each frame waits for its centroid
        self.pending_since = math.inf  # wall (monotonic) s
        self.last_frame: int | None = None  # frame_of the experiment's last frame
        self.ended_at: float | None = None  # wall (monotonic) s its last frame was answered
        self.pub_last = self.create_publisher(Time, T.LAST_FRAME.name, profile("latched"))
        # wall time: sim time stands still once the sim has ended the run
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.05, self.on_wall_timer, clock=steady)
        self.centroids = FrameSeries(1)  # sized by plan_length
        self.started = not v.flag("wait_for_start")
        self.pub_result = self.create_publisher(String, f"{name}/result", profile("latched"))
        self.create_service(Trigger, f"{name}/start", self.srv_start)
        if self.started:
            self.listen()

    def plan_length(self, frames: int) -> None:
        """The experiment lasts `frames` frames (its last, a stop, included): the record's
        size, allocated now."""
        self.length = frames
        self.centroids = FrameSeries(frames)

    def listen(self) -> None:
        """Subscribe to the encoder: the experiment's frames."""
        if self.encoder_sub is None:
            self.encoder_sub = self.create_subscription(
                JointState, T.ENCODER.name, self.on_encoder, self.encoder_qos
            )

    def srv_start(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        if self.finished:
            response.success, response.message = False, "already finished"
        elif self.started:
            response.success, response.message = False, "already running"
        else:
            self.started = True
            self.listen()
            response.success, response.message = True, "started"
            self.get_logger().info("started by a call of the start service")
        return response

    def on_encoder(self, msg: JointState) -> None:
        """One frame: of the experiment, or held still before or after it."""
        if self.finished or not msg.position or self.resent(msg):
            return
        if self.ended_at is not None:  # a sim that goes on after the last frame: held still
            self.command(msg.header, 0.0)
            self.check_done()
            return
        if self.waiting(msg):
            return
        if self.k == 0:
            self.announce_last_frame(msg)
        self.experiment_frame(msg)
        self.k += 1
        if self.k >= self.length:
            self.ended_at = time.monotonic()
            self.check_done()

    def experiment_frame(self, msg: JointState) -> None:
        """Answer frame `self.k` of the experiment (the node's law)."""
        raise NotImplementedError

    def waiting(self, msg: JointState) -> bool:
        """Before the experiment: True while the camera is not seen (the tracker's side of
        discovery can lag under load, and moves it misses cannot be identified); live, such a
        frame is answered with zero, at most CENTROID_WAIT_S s of frames. On sim time every
        frame is held unanswered until its own centroid is in (`pending`; a frame the sim sent
        instead is answered zero): the tracker keeps up with the encoder loop, so no image is
        lost from its queue and a multisine's periods are whole. A centroid that does not come
        in CENTROID_WAIT_S s ends the holding for the rest of the run."""
        if self.k > 0 and not (self.lockstep and self.hold_for_camera):
            return False
        if not self.lockstep:
            if self.centroids or self.unseen >= CENTROID_WAIT_S * self.fs:
                return False
            self.command(msg.header, 0.0)
            self.unseen += 1
            return True
        frame = self.frame_of(from_stamp(msg.header.stamp))
        if self.centroids.has(frame) or time.monotonic() - self.pending_since > CENTROID_WAIT_S:
            self.pending, self.pending_since = None, math.inf
            return False
        if self.pending is not None and self.pending.header.stamp != msg.header.stamp:
            self.command(self.pending.header, 0.0)  # the sim went on without it
            self.unseen += 1
        if self.pending is None:  # the wait counts from the first frame held
            self.pending_since = time.monotonic()
        self.pending = msg
        return True

    def announce_last_frame(self, msg: JointState) -> None:
        """Latch the stamp of the experiment's last frame on vs/last_frame, from its first."""
        stamp = from_stamp(msg.header.stamp)
        self.centroids.start(self.frame_of(stamp))
        self.last_frame = self.frame_of(stamp) + self.length - 1
        self.pub_last.publish(to_stamp(stamp + (self.length - 1) / self.fs))

    def on_wall_timer(self) -> None:
        if self.finished:
            return
        if self.pending is not None and time.monotonic() - self.pending_since > CENTROID_WAIT_S:
            msg, self.pending = self.pending, None  # waiting() sees the time out and goes on
            frame = self.frame_of(from_stamp(msg.header.stamp))
            self.get_logger().warning(
                f"no centroid of frame {frame} in {CENTROID_WAIT_S:g} s: "
                + (
                    "the experiment starts without the camera"
                    if self.k == 0
                    else "the frames go on without waiting for the camera"
                )
            )
            self.hold_for_camera = self.k == 0  # a camera seen once and lost: wait no more
            self.on_encoder(msg)
        self.check_done()

    def check_done(self) -> None:
        """After the last frame: done once the tracker's centroids reached it (the encoder
        loop can run ahead of the tracker), or CENTROID_WAIT_S s after it."""
        if self.ended_at is None or self.last_frame is None or self.finished:
            return  # (the last frame is announced before the experiment can end)
        latest = self.centroids.latest
        reached = latest is not None and latest >= self.last_frame
        if reached or time.monotonic() - self.ended_at >= CENTROID_WAIT_S:
            self.done()

    def done(self) -> None:
        """Publish the result and finish."""
        raise NotImplementedError

    def publish_result(self, result: Mapping[str, object]) -> None:
        """The result, latched on `<name>/result` as JSON, acknowledged by every subscriber
        matched now (at most RESULT_ACK_S s): the node may end right after, and a message
        still in flight from a process gone is lost (a loaded host lost it)."""
        self.pub_result.publish(String(data=json.dumps(result)))
        if not self.pub_result.wait_for_all_acked(Duration(seconds=RESULT_ACK_S)):
            self.get_logger().warning(
                f"the result was not acknowledged within {RESULT_ACK_S:g} s by every subscriber"
            )

    def frame_of(self, stamp: float) -> int:
        return round(stamp * self.fs)

    def on_centroid(self, msg: PointStamped) -> None:
        frame = self.frame_of(from_stamp(msg.header.stamp))
        self.centroids.add(frame, msg.point.x)
        if self.finished:
            return
        pending = self.pending
        if pending is not None and frame == self.frame_of(from_stamp(pending.header.stamp)):
            self.pending, self.pending_since = None, math.inf
            self.on_encoder(pending)  # its centroid is in
        self.check_done()

    def command(self, header: Header, u: float) -> None:
        out = JointState()
        out.header = header
        out.name = ["arm"]
        out.velocity = [float(u)]
        self.answer.send(out)

    def resent(self, msg: JointState) -> bool:
        """A frame the lockstep sim sent again (its command was lost): answered again."""
        return self.answer.repeated(from_stamp(msg.header.stamp))

    def centroid_series(self, stamps: np.ndarray) -> np.ndarray:
        """The centroid of each stamp's frame, NaN where none came."""
        return self.centroids.at(np.round(stamps * self.fs).astype(np.int64))


IDENT = ENCODER_LOOP + ParameterSchema(
    Parameter("f_min", 0.01, "lowest frequency, fraction of fs", 1e-4, 0.49),
    Parameter("f_max", 0.2, "highest frequency, fraction of fs", 1e-4, 0.49),
    Parameter("frequencies", 20, "number of frequencies", 1, 1000),
    Parameter("amplitudes", [0.1], "amplitudes, rad"),
    Parameter("settle_periods", 2.0, "periods to settle", 0.0, 1e3),
    Parameter("measure_periods", 5.0, "periods to measure", 1.0, 1e4),
    Parameter("bandwidth", 0.5, "encoder-loop pole 1-b", 0.01, 1.9),
    Parameter(
        "signal",
        "stepped_sine",
        "stepped_sine (the paper's: one frequency at a time) or multisine (a random-phase odd"
        " multisine on [f_min, f_max] fs, peak amplitudes[0])",
        choices=("stepped_sine", "multisine"),
    ),
    Parameter("periods", 2, "multisine: measured periods per realisation", 2, 1000),
    Parameter("realisations", 2, "multisine: realisations (new random phases)", 1, 100),
    Parameter("seed", 0, "multisine: the phases' and detection lines' seed", 0, 2**31 - 1),
    qos_parameter("reference", "best_effort"),
)


class IdentNode(EncoderLoopNode):
    """Stepped sines or a multisine on a proportional encoder loop; prints the camera Bode
    table at the end."""

    PARAMETERS = IDENT

    def __init__(self) -> None:
        super().__init__("ident", IDENT)
        v = self.values
        lo, hi, n = v.number("f_min"), v.number("f_max"), v.integer("frequencies")
        amps = [float(a) for a in v.sequence("amplitudes")]
        self.multisine: Multisine | None = None
        try:
            if v.text("signal") == "multisine":
                self.multisine = odd_multisine(
                    self.fs,
                    lo * self.fs,
                    hi * self.fs,
                    amps[0],
                    v.integer("periods"),
                    v.integer("realisations"),
                    seed=v.integer("seed"),
                )
            self.plan = SteppedSine(
                self.fs,
                tuple(np.round(np.linspace(lo, hi, n) * self.fs, 6)),
                tuple(amps),
                v.number("settle_periods"),
                v.number("measure_periods"),
            )
            self.kp = encoder_loop_gain(self.k_m / self.fs, v.number("bandwidth"))
        except ModelError as exc:
            raise StartupError(str(exc)) from None
        if self.multisine is not None:
            self.segments = self.multisine_segments(self.multisine)
            self.reference = self.multisine.reference()
        else:
            self.segments = self.plan.segments()
            self.reference = self.plan.reference()
        self.pub_plan = self.create_publisher(String, T.IDENT_PLAN.name, profile("latched"))
        self.pub_plan.publish(String(data=json.dumps(self.plan_metadata())))
        self.pub_ref = self.create_publisher(JointState, T.IDENT_REFERENCE.name, v.qos("reference"))
        self.seg = -1
        self.plan_length(self.reference.size + 1)  # the plan, then a stop
        self.record = SampleRecord(self.reference.size, 2)  # stamp s, encoder rad
        self.get_logger().info(
            f"identification: {len(self.segments)} segments, {self.reference.size / self.fs:.1f} s"
        )

    @staticmethod
    def multisine_segments(plan: Multisine) -> list[Segment]:
        """One segment a realisation, for the progress lines (frequency 0: all lines)."""
        n = plan.realisation_frames
        return [
            Segment(0.0, plan.amplitude, r * n, r * n + plan.transient, (r + 1) * n)
            for r in range(plan.realisations)
        ]

    def plan_metadata(self) -> dict[str, object]:
        """What the bag records on ident/plan so the analysis need not guess."""
        if self.multisine is not None:
            return self.multisine.metadata()
        return {
            "signal": "stepped_sine",
            "frame_rate": self.fs,
            "f_hz": [s.frequency for s in self.segments],
            "amplitudes_rad": [s.amplitude for s in self.segments],
        }

    def experiment_frame(self, msg: JointState) -> None:
        if self.k >= self.reference.size:  # the last frame: the arm stops
            self.command(msg.header, 0.0)
            return
        r = float(self.reference[self.k])
        seg = next(i for i, s in enumerate(self.segments) if s.start <= self.k < s.stop)
        if seg != self.seg:
            self.seg = seg
            s = self.segments[seg]
            what = (
                f"multisine realisation, {len(self.multisine.lines)} lines"
                if self.multisine is not None
                else f"{s.frequency:g} Hz"
            )
            self.get_logger().info(
                f"[{seg + 1}/{len(self.segments)}] {what}, amplitude {s.amplitude:g} rad"
            )
        self.record.append(from_stamp(msg.header.stamp), msg.position[0])
        self.command(msg.header, self.kp * (r - msg.position[0]))
        ref = JointState()
        ref.header = msg.header
        ref.name = ["arm"]
        ref.position = [r]
        self.pub_ref.publish(ref)

    def done(self) -> None:
        cen, enc = self.centroid_series(self.record.column(0)), self.record.column(1)
        if self.multisine is not None:
            self.done_multisine(enc, cen, self.multisine)
            return
        rows = []
        for s in self.segments:
            sl = slice(s.measure_start, s.stop)
            try:
                pc = phasor(cen[sl], s.frequency, self.fs, s.measure_start)
                pe = phasor(enc[sl], s.frequency, self.fs, s.measure_start)
            except ValueError:
                continue
            rows.append((s.frequency, s.amplitude, *ratio_db_deg(pc, pe)))
        if rows:
            db = rows[0][2]  # K_I in dB (pixels per rad), from the lowest frequency
            result = {
                "ok": True,
                "interaction_gain": 10 ** (db / 20),
                "f_hz": [r[0] for r in rows],
                "amplitude_rad": [r[1] for r in rows],
                "gain_db": [r[2] - db for r in rows],
                "phase_deg": [r[3] for r in rows],
            }
            self.get_logger().info(format_result("ident", result))
            self.publish_result(result)
        else:
            self.get_logger().error("no centroids matched the encoder: is the tracker running?")
            self.publish_result({"ok": False, "error": "no centroids matched the encoder"})
        self.finish(0 if rows else 1)

    def done_multisine(self, enc: np.ndarray, cen: np.ndarray, plan: Multisine) -> None:
        """The camera's best linear approximation at the excited lines (vs_model.bla)."""
        layout = Layout.from_metadata(plan.metadata())
        try:
            camera = bla(enc, cen, layout, self.fs)
        except ModelError as exc:
            self.get_logger().error(f"identification failed: {exc}")
            self.publish_result({"ok": False, "error": str(exc)})
            self.finish(1)
            return
        k_i = abs(complex(camera.frf[0]))
        result = {
            "ok": True,
            "signal": "multisine",
            "interaction_gain": k_i,
            "f_hz": [float(f) for f in camera.f_hz],
            "amplitude_rad": [plan.amplitude] * len(camera.f_hz),
            "gain_db": [float(20 * np.log10(abs(h) / k_i)) for h in camera.frf],
            "phase_deg": [float(np.degrees(np.angle(h))) for h in camera.frf],
            "nonlinearity": camera.nonlinearity(),
        }
        self.get_logger().info(format_result("ident", result))
        self.publish_result(result)
        self.finish(0)


CALIBRATE = ENCODER_LOOP + ParameterSchema(
    Parameter("frames", 20, "frames per move", 3, 100000),
    Parameter("amplitude", 5.0, "command of each move", 1e-9, 1e9),
    Parameter("output", "", "model file to write (optional)"),
)


class CalibrateNode(EncoderLoopNode):
    """Constant-command moves; prints K_M and K_I and writes them to a model file."""

    PARAMETERS = CALIBRATE

    def __init__(self) -> None:
        super().__init__("calibrate", CALIBRATE)
        v = self.values
        frames, amp = v.integer("frames"), v.number("amplitude")
        self.output = v.text("output")
        try:
            self.plan = calibration_commands(frames, amp)
        except ModelError as exc:
            raise StartupError(str(exc)) from None
        self.plan_length(self.plan.size + 2)  # the moves, then two frames still
        # aligned by stamp: a lost message is a gap
        self.encoder_by_frame = FrameSeries(self.length)
        self.command_by_frame = FrameSeries(self.length)

    def experiment_frame(self, msg: JointState) -> None:
        frame = self.frame_of(from_stamp(msg.header.stamp))
        u = float(self.plan[self.k]) if self.k < self.plan.size else 0.0
        self.command(msg.header, u)
        if self.k == 0:
            self.encoder_by_frame.start(frame)
            self.command_by_frame.start(frame)
        self.encoder_by_frame.add(frame, msg.position[0])
        self.command_by_frame.add(frame, u)

    def done(self) -> None:
        have = np.flatnonzero(np.isfinite(self.encoder_by_frame.values))
        frames = slice(int(have[0]), int(have[-1]) + 1)
        enc = self.encoder_by_frame.values[frames]
        u = self.command_by_frame.values[frames]
        cen = self.centroids.values[frames]
        try:
            cal = estimate(u, enc, cen, self.fs)
        except ModelError as exc:
            seen = int(np.count_nonzero(np.isfinite(cen)))
            span = float(np.nanmax(enc) - np.nanmin(enc)) if np.isfinite(enc).any() else 0.0
            self.get_logger().error(
                f"calibration failed: {exc} ({frames.stop - frames.start} frames, {seen} with a"
                f" centroid of the {self.centroids.received} received, encoder range"
                f" {span:.4g} rad)"
            )
            self.publish_result({"ok": False, "error": str(exc)})
            self.finish(1)
            return
        if self.output:
            Path(self.output).write_text(
                yaml.safe_dump(cal.to_model_file(self.fs), sort_keys=False)
            )
        result = {
            "ok": True,
            "motor_velocity_gain": cal.motor_velocity_gain,
            "interaction_gain": cal.interaction_gain,
            "encoder_rms_rad": cal.encoder_rms,
            "image_rms_px": cal.image_rms,
            "actuation_delay_s": cal.actuation_delay,
            "loop_gain": cal.motor_velocity_gain * cal.interaction_gain / self.fs,
            "model_file": self.output or None,
        }
        self.get_logger().info(format_result("calibrate", result))
        self.publish_result(result)
        self.finish(0)


def ident_main(args: list[str] | None = None) -> int:
    """Console script `ident_node`."""
    return run(IdentNode, args, name="ident_node")


def calibrate_main(args: list[str] | None = None) -> int:
    """Console script `calibrate_node`."""
    return run(CalibrateNode, args, name="calibrate_node")
