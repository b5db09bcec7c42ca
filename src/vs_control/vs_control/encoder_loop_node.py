"""Nodes that drive the arm from the encoder: `ident_node` (the paper's Fig. 5 experiment) and
`calibrate_node` (the preliminary K_M, K_I procedure). Both publish /control/command stamped with
the encoder sample, collect /tracker/centroid by stamp, print their result and finish.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import yaml
from geometry_msgs.msg import PointStamped
from sensor_msgs.msg import JointState

from vs_common.node import (
    CommandAnswer,
    StartupError,
    VsNode,
    declare,
    declare_qos,
    from_stamp,
    run,
)
from vs_model.errors import ModelError
from vs_model.sine import phasor, ratio_db_deg

from .calibration import calibration_commands, estimate
from .identification import SteppedSine, encoder_loop_gain


class EncoderLoopNode(VsNode):
    """Shared plumbing: encoder in, command out, centroids by stamp."""

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.fs = float(declare(self, "frame_rate", 100.0, "frame rate, Hz", 1.0, 5000.0))
        self.k_m = float(
            declare(self, "motor_velocity_gain", 1.0, "K_M, rad/s per unit", 1e-9, 1e9)
        )
        self.pub = self.create_publisher(
            JointState, "/control/command", declare_qos(self, "command", "best_effort")
        )
        self.answer = CommandAnswer(self.pub)
        self.create_subscription(
            JointState,
            "/actuator/encoder",
            self.on_encoder,
            declare_qos(self, "encoder", "sensor_data"),
        )
        self.create_subscription(
            PointStamped,
            "/tracker/centroid",
            self.on_centroid,
            declare_qos(self, "centroid", "sensor_data"),
        )
        self.k = 0
        self.stamps: list[float] = []
        self.encoder: list[float] = []
        self.centroids: dict[int, float] = {}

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
            JointState, "/ident/reference", declare_qos(self, "reference", "best_effort")
        )
        self.seg = -1
        self.get_logger().info(
            f"identification: {len(self.segments)} segments, {self.reference.size / self.fs:.1f} s"
        )

    def on_encoder(self, msg: JointState) -> None:
        if self.finished or not msg.position or self.resent(msg):
            return
        if self.k >= self.reference.size:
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
            k_i = 10 ** (rows[0][2] / 20)  # pixels per rad, from the lowest frequency
            lines = [
                f"camera Bode (encoder -> centroid), K_I = {k_i:.4g} px/rad from "
                f"{rows[0][0]:g} Hz:",
                "   f_hz  amp_rad   gain_db  phase_deg",
            ]
            for f, a, g, p in rows:
                lines.append(f"{f:7.2f} {a:8.3g} {g - 20 * math.log10(k_i):9.3f} {p:10.2f}")
            self.get_logger().info("\n".join(lines))
        else:
            self.get_logger().error("no centroids matched the encoder: is the tracker running?")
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
        if self.finished or not msg.position or self.resent(msg):
            return
        if self.k >= self.plan.size + 2:
            self.done()
            return
        frame = self.frame_of(from_stamp(msg.header.stamp))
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
            self.get_logger().error(f"calibration failed: {exc}")
            self.finish(1)
            return
        self.get_logger().info(
            f"K_M = {cal.motor_velocity_gain:.6g} rad/s per unit (rms {cal.encoder_rms:.2g} rad),"
            f" K_I = {cal.interaction_gain:.6g} px/rad (rms {cal.image_rms:.2g} px), "
            f"loop gain K = T K_M K_I = "
            f"{cal.motor_velocity_gain * cal.interaction_gain / self.fs:.4g}"
        )
        if self.output:
            Path(self.output).write_text(
                yaml.safe_dump(cal.to_model_file(self.fs), sort_keys=False)
            )
            self.get_logger().info(f"wrote {self.output}")
        self.finish(0)


def ident_main(args: list[str] | None = None) -> int:
    """Console script `ident_node`."""
    return run(IdentNode, args, name="ident_node")


def calibrate_main(args: list[str] | None = None) -> int:
    """Console script `calibrate_node`."""
    return run(CalibrateNode, args, name="calibrate_node")
