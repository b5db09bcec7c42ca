"""Nodes that drive the arm from the encoder: `ident_node` (the paper's Fig. 5 experiment) and
`calibrate_node` (the preliminary K_M, K_I procedure). Both publish /control/command stamped with
the encoder sample, collect /tracker/centroid by stamp, and publish their result as JSON on the
latched topic `<name>/result` (std_msgs/String; also printed) before they finish.

A stack starts them when it is ready: with `wait_for_start` true the node commands zero until
a call of its `<name>/start` service (std_srvs/Trigger); otherwise it starts on the first
encoder sample. A start while running, or after the end, is refused with the reason.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import yaml
from geometry_msgs.msg import PointStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from vs_common import topics as T
from vs_common.node import (
    CommandAnswer,
    StartupError,
    VsNode,
    declare,
    declare_qos,
    from_stamp,
    run,
)
from vs_common.qos import deep, profile
from vs_model.errors import ModelError
from vs_model.sine import phasor, ratio_db_deg

from .calibration import calibration_commands, estimate
from .identification import SteppedSine, encoder_loop_gain, format_result

CENTROID_WAIT_S = 5.0  # the longest an experiment holds still for the tracker's centroids
CENTROID_QUEUE = 2000  # centroids the subscription keeps when they come in a burst


class EncoderLoopNode(VsNode):
    """Shared plumbing: encoder in, command out, centroids by stamp."""

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.fs = float(declare(self, "frame_rate", 100.0, "frame rate, Hz", 1.0, 5000.0))
        self.k_m = float(
            declare(self, "motor_velocity_gain", 1.0, "K_M, rad/s per unit", 1e-9, 1e9)
        )
        self.pub = self.create_publisher(
            JointState, T.COMMAND.name, declare_qos(self, "command", "best_effort")
        )
        self.answer = CommandAnswer(self.pub)
        self.create_subscription(
            JointState,
            T.ENCODER.name,
            self.on_encoder,
            declare_qos(self, "encoder", "sensor_data"),
        )
        # a record of the experiment, not a loop input: a lagging tracker's burst is kept
        centroid_qos = deep(declare_qos(self, "centroid", "sensor_data"), CENTROID_QUEUE)
        self.create_subscription(PointStamped, T.CENTROID.name, self.on_centroid, centroid_qos)
        self.k = 0
        self.held = 0  # frames held still after the experiment, waiting for centroids
        self.unseen = 0  # frames held still before it, waiting for the first centroid
        self.stamps: list[float] = []
        self.encoder: list[float] = []
        self.centroids: dict[int, float] = {}
        self.started = not bool(
            declare(self, "wait_for_start", False, f"wait for a call of {name}/start")
        )
        self.pub_result = self.create_publisher(String, f"{name}/result", profile("latched"))
        self.create_service(Trigger, f"{name}/start", self.srv_start)

    def srv_start(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        if self.finished:
            response.success, response.message = False, "already finished"
        elif self.started:
            response.success, response.message = False, "already running"
        else:
            self.started = True
            response.success, response.message = True, "started"
            self.get_logger().info("started by a call of the start service")
        return response

    def waiting(self, msg: JointState) -> bool:
        """Not started yet, or started but the camera not seen yet (no centroid: the tracker's
        side of discovery can lag under load, and moves it misses cannot be identified; at most
        CENTROID_WAIT_S of frames): answer the frame with a zero command (a lockstep sim waits
        for one) and do nothing else."""
        if self.started and (
            self.k > 0 or self.centroids or self.unseen >= CENTROID_WAIT_S * self.fs
        ):
            return False
        if not self.resent(msg):
            self.command(msg.header, 0.0)
            self.unseen += self.started
        return True

    def publish_result(self, result: dict[str, object]) -> None:
        """The result, latched on `<name>/result` as JSON."""
        self.pub_result.publish(String(data=json.dumps(result)))

    def frame_of(self, stamp: float) -> int:
        return round(stamp * self.fs)

    def on_centroid(self, msg: PointStamped) -> None:
        self.centroids[self.frame_of(from_stamp(msg.header.stamp))] = msg.point.x

    def command(self, header: object, u: float) -> None:
        out = JointState()
        out.header = header
        out.name = ["arm"]
        out.velocity = [float(u)]
        self.answer.send(out)

    def resent(self, msg: JointState) -> bool:
        """A frame the lockstep sim sent again (its command was lost): answered again."""
        return self.answer.repeated(from_stamp(msg.header.stamp))

    def hold_for_centroids(self, msg: JointState, last_frame: int) -> bool:
        """After the experiment: True (the frame answered with a zero command) while the
        tracker's centroids have not reached `last_frame` and less than CENTROID_WAIT_S of
        frames were held; the encoder loop can run ahead of the tracker (lockstep under load)."""
        if (self.centroids and max(self.centroids) >= last_frame) or (
            self.held >= CENTROID_WAIT_S * self.fs
        ):
            return False
        self.command(msg.header, 0.0)
        self.held += 1
        return True

    def centroid_series(self) -> np.ndarray:
        return np.array([self.centroids.get(self.frame_of(t), math.nan) for t in self.stamps])

    def on_encoder(self, msg: JointState) -> None:
        raise NotImplementedError


class IdentNode(EncoderLoopNode):
    """Stepped sines on a proportional encoder loop; prints the camera Bode table at the end."""

    def __init__(self) -> None:
        super().__init__("ident")
        d = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        lo = float(d("f_min", 0.01, "lowest frequency, fraction of fs", 1e-4, 0.49))
        hi = float(d("f_max", 0.2, "highest frequency, fraction of fs", 1e-4, 0.49))
        n = int(d("frequencies", 20, "number of frequencies", 1, 1000))
        amps = [float(a) for a in d("amplitudes", [0.1], "amplitudes, rad")]
        try:
            self.plan = SteppedSine(
                self.fs,
                tuple(np.round(np.linspace(lo, hi, n) * self.fs, 6)),
                tuple(amps),
                float(d("settle_periods", 2.0, "periods to settle", 0.0, 1e3)),
                float(d("measure_periods", 5.0, "periods to measure", 1.0, 1e4)),
            )
            self.kp = encoder_loop_gain(
                self.k_m / self.fs, float(d("bandwidth", 0.5, "encoder-loop pole 1-b", 0.01, 1.9))
            )
        except ModelError as exc:
            raise StartupError(str(exc)) from None
        self.segments = self.plan.segments()
        self.reference = self.plan.reference()
        self.pub_ref = self.create_publisher(
            JointState, T.IDENT_REFERENCE.name, declare_qos(self, "reference", "best_effort")
        )
        self.seg = -1
        self.get_logger().info(
            f"identification: {len(self.segments)} segments, {self.reference.size / self.fs:.1f} s"
        )

    def on_encoder(self, msg: JointState) -> None:
        if self.finished or not msg.position or self.waiting(msg) or self.resent(msg):
            return
        if self.k >= self.reference.size:
            if not self.hold_for_centroids(msg, self.frame_of(self.stamps[-1])):
                self.done()
            return
        r = float(self.reference[self.k])
        seg = next(i for i, s in enumerate(self.segments) if s.start <= self.k < s.stop)
        if seg != self.seg:
            self.seg = seg
            s = self.segments[seg]
            self.get_logger().info(
                f"[{seg + 1}/{len(self.segments)}] {s.frequency:g} Hz, "
                f"amplitude {s.amplitude:g} rad"
            )
        self.stamps.append(from_stamp(msg.header.stamp))
        self.encoder.append(msg.position[0])
        self.command(msg.header, self.kp * (r - msg.position[0]))
        ref = JointState()
        ref.header = msg.header
        ref.name = ["arm"]
        ref.position = [r]
        self.pub_ref.publish(ref)
        self.k += 1

    def done(self) -> None:
        self.command(JointState().header, 0.0)
        cen, enc = self.centroid_series(), np.array(self.encoder)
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


class CalibrateNode(EncoderLoopNode):
    """Constant-command moves; prints K_M and K_I and writes them to a model file."""

    def __init__(self) -> None:
        super().__init__("calibrate")
        frames = int(declare(self, "frames", 20, "frames per move", 3, 100000))
        amp = float(declare(self, "amplitude", 5.0, "command of each move", 1e-9, 1e9))
        self.output = str(declare(self, "output", "", "model file to write (optional)"))
        self.by_frame: dict[int, tuple[float, float]] = {}
        try:
            self.plan = calibration_commands(frames, amp)
        except ModelError as exc:
            raise StartupError(str(exc)) from None

    def on_encoder(self, msg: JointState) -> None:
        if self.finished or not msg.position or self.waiting(msg) or self.resent(msg):
            return
        frame = self.frame_of(from_stamp(msg.header.stamp))
        if self.k >= self.plan.size + 2:
            if not self.hold_for_centroids(msg, max(self.by_frame)):
                self.done()
            return
        u = float(self.plan[self.k]) if self.k < self.plan.size else 0.0
        self.command(msg.header, u)
        self.by_frame[frame] = (msg.position[0], u)  # aligned by stamp: a lost message is a gap
        self.k += 1

    def done(self) -> None:
        frames = np.arange(min(self.by_frame), max(self.by_frame) + 1)
        enc = np.array([self.by_frame.get(k, (np.nan, np.nan))[0] for k in frames])
        u = np.array([self.by_frame.get(k, (np.nan, np.nan))[1] for k in frames])
        cen = np.array([self.centroids.get(k, np.nan) for k in frames])
        try:
            cal = estimate(u, enc, cen, self.fs)
        except ModelError as exc:
            seen = int(np.count_nonzero(np.isfinite(cen)))
            span = float(np.nanmax(enc) - np.nanmin(enc)) if np.isfinite(enc).any() else 0.0
            self.get_logger().error(
                f"calibration failed: {exc} ({frames.size} frames, {seen} with a centroid of"
                f" the {len(self.centroids)} received, encoder range {span:.4g} rad)"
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
