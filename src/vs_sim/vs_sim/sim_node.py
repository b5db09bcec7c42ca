"""`sim_node`: the simulated camera-and-motor rig as a ROS node (wiring over vs_sim.rig.SimRig).

Publishes /camera/image_raw (mono8), /actuator/encoder, ground truth (/sim/true_position,
/sim/true_pixel, /sim/exposure_mean, while subscribed), /diagnostics (about 1 Hz) and, in
lockstep, /clock. Drives the motor from /sim/drive (sensor_msgs/JointState, velocity[0];
header.stamp the instant the board applies it), held until the next command, or until the
simulated board's own watchdog zeroes it (`board_watchdog_periods` frame periods without one).

Clock modes: realtime, frame k at the wall-clock instant start + k T, dropped when it cannot
be made (vs_sim.frame_clock), a drive applied at its stamp or on arrival when later (counted
late), `duration` counted from the loop closing when a command source is on the graph
(vs_sim.run); lockstep, sim time on /clock, each frame waiting for its drive, resent or
advanced without it, open loop while no command source is on the graph (vs_sim.lockstep).
Either ends the run after `duration`, or after the last frame an experiment announces on
`vs/last_frame` (in lockstep once that frame's drive is in).
"""

from __future__ import annotations

import math
import threading
import time

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import SetParametersResult
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState

from vs_common import topics as T
from vs_common.camera_info import camera_info
from vs_common.diagnostics import StatusPublisher
from vs_common.node import VsNode, run, timer_clock
from vs_common.qos import profile
from vs_common.stamps import from_stamp, to_stamp
from vs_model.errors import ModelError

from . import messages
from .frame_clock import FrameClock
from .lockstep import LockstepClock
from .parameters import PARAMETERS, sensor_config, sim_model, switched_model, wait_for
from .rig import Frame, SimRig
from .run import DRIVE_AHEAD_MAX, SimRun


class SimNode(VsNode):
    """The simulated camera and motor: blurred images of the marker and encoder readings."""

    PARAMETERS = PARAMETERS
    RUNTIME_PARAMETERS = PARAMETERS.runtime  # effects: on_parameters

    def __init__(self) -> None:
        super().__init__("sim")
        v = self.values = PARAMETERS.declare(self)
        self.clock_mode = v.text("clock")
        self.frame_id = v.text("frame_id")
        self.model = model = sim_model(v)
        board_periods = v.integer("board_watchdog_periods")
        self.rig = SimRig(
            model,
            sensor_config(v),
            initial_position=v.number("initial_position"),
            seed=v.integer("seed"),
            board_watchdog=board_periods * model.period,
        )
        self.get_logger().info(f"simulating {model.describe()}, clock {self.clock_mode}")
        self.pub_image = self.create_publisher(Image, T.IMAGE.name, v.qos("image"))
        self.pub_info = self.create_publisher(CameraInfo, T.CAMERA_INFO.name, v.qos("camera_info"))
        self.pub_encoder = self.create_publisher(JointState, T.ENCODER.name, v.qos("encoder"))
        truth_qos = v.qos("truth")
        self.pub_true = self.create_publisher(JointState, T.TRUE_POSITION.name, truth_qos)
        self.pub_true_px = self.create_publisher(PointStamped, T.TRUE_PIXEL.name, truth_qos)
        self.pub_mean_px = self.create_publisher(PointStamped, T.EXPOSURE_MEAN.name, truth_qos)
        self.sub_drive = self.create_subscription(
            JointState, T.DRIVE.name, self.on_drive, v.qos("drive")
        )
        self.start_timeout = v.number("start_timeout")
        self.wait_images = v.integer("wait_image_subscribers")
        self.wait_for = wait_for(v.sequence("wait_for"))
        self.run = SimRun(
            model.period,
            v.number("duration"),
            self.clock_mode == "lockstep",
            self.start_timeout,
            v.number("frame_deadline"),
            board_periods,
        )
        self.create_subscription(Time, T.LAST_FRAME.name, self.on_last_frame, profile("latched"))
        self.status = StatusPublisher(self, self.run.status)
        self.lock = threading.Lock()
        if self.clock_mode == "lockstep":
            self.pub_clock = self.create_publisher(Clock, "/clock", 10)
            timeout = v.number("lockstep_timeout")
            self.lockstep = LockstepClock(
                self.rig, self.run, self, self.start_timeout, timeout, self.sub_drive.topic_name
            )
            self.create_timer(
                min(timeout / 4, 0.05), self.lockstep.tick, clock=timer_clock(self)
            )
        else:
            self.run.start = time.time()
            self.frame_clock = FrameClock(
                self.run,
                self.lock,
                self.make_frame,
                self.loop_connected,
                self.has_source,
                self.report,
                self.start_timeout,
            )
            self.frame_clock.start()
            self.create_timer(0.05, self._check_duration, clock=timer_clock(self))
        self.add_on_set_parameters_callback(self.on_parameters)

    def on_parameters(self, params: list) -> SetParametersResult:
        """`effects` set at runtime: the rig's physics switches at the next frame (as a
        camera's auto-exposure or a mode change would), logged; refused with the reason when
        the effects are invalid or change the motion's order."""
        effects = next((p.value for p in params if p.name == "effects"), None)
        if effects is None:
            return SetParametersResult(successful=True)
        try:
            model = switched_model(self.values, list(effects))
            with self.lock:
                rig = self.rig.switched(model)
                self.rig, self.model = rig, model
                if self.clock_mode == "lockstep":
                    self.lockstep.rig = rig
                k = rig.k + 1
        except ModelError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.values["effects"] = list(effects)
        self.get_logger().info(f"physics switched from frame {k}: {model.describe()}")
        return SetParametersResult(successful=True)

    # Realtime: frame k's instant is start + k T; commands take effect on arrival.
    def make_frame(self, k: int) -> bool:
        """Frame k, published (the frame clock's thread); False once the context ended."""
        with self.lock:
            frame = self.rig.advance(k)
        self._report_board_stop()
        try:
            self.publish(frame, self.run.start)
        except Exception as exc:  # noqa: BLE001 - the context ends under this thread
            if self.frame_clock.stop.is_set() or not self.context.ok():
                return False
            self.report("error", f"publishing frame {frame.index} failed: {exc}")
        return True

    def on_drive(self, msg: JointState) -> None:
        if not msg.velocity or not math.isfinite(msg.velocity[0]):
            self.run.drives_refused += 1
            self.report("warn", "drive message without a finite velocity[0]: ignored")
            return
        u = float(msg.velocity[0])
        stamp = from_stamp(msg.header.stamp)  # the instant to apply it
        lag = self.model.command_lag()  # the rig's own compute_delay effect, if any
        if self.clock_mode == "realtime":
            with self.lock:
                if not self.run.running:  # before frame 0: held from frame 0 on (the start
                    # instant is not known yet: a stamp measured from a provisional one
                    # would land in the future and renew the board's watchdog)
                    self.rig.command(u, 0.0)
                    return
                now = time.time()
                closing = self.run.closed_k is None
                at = self.run.realtime_drive(stamp, now, self.rig.k)
                if at is None:
                    self.report("warn", f"drive stamped over {DRIVE_AHEAD_MAX:g} s ahead: ignored")
                    return
                if closing:
                    self.get_logger().info(
                        f"loop closed at frame {self.run.closed_k}"
                        f" ({(now - self.run.start) * 1e3:.0f} ms after frame 0)"
                        + (": the duration counts from here" if self.run.duration > 0 else "")
                    )
                self.rig.command(u, at + lag)
            return
        self.lockstep.drive(u, stamp, lag)

    def on_last_frame(self, msg: Time) -> None:
        """An experiment's last frame: the run ends with it."""
        stamp = self.run.last_frame_stamp = from_stamp(msg)
        last = self.run.last_frame()
        self.get_logger().info(
            f"the run ends with frame {last} ({stamp:.6f} s), announced on {T.LAST_FRAME.name}"
            if last is not None
            else f"the run ends with the frame stamped {stamp:.6f} s"
        )

    # The graph.
    def inputs_connected(self) -> bool:
        """The awaited image subscribers and `wait_for` counts are on the graph."""
        rest = all(self.count_subscribers(t) >= n for t, n in self.wait_for)
        return self.pub_image.get_subscription_count() >= self.wait_images and rest

    def has_source(self) -> bool:
        """A command source (a publisher of /sim/drive) is on the graph."""
        return self.count_publishers(self.sub_drive.topic_name) > 0

    def loop_connected(self) -> bool:
        """The inputs are connected and, in lockstep, a command source is on the graph
        (realtime runs without one too: sense graphs)."""
        return (self.clock_mode == "realtime" or self.has_source()) and self.inputs_connected()

    # Lockstep.
    def publish_frame(self, frame: Frame) -> None:
        self.pub_clock.publish(Clock(clock=to_stamp(frame.stamp)))
        self.publish(frame, 0.0)

    def end(self, line: str) -> None:
        """The run is complete: its closing line, the last status, the end of the spin."""
        self.get_logger().info(line)
        self.status.publish()
        self.finish(0)

    # Publishing.
    def _report_board_stop(self) -> None:
        """Log each time the simulated motor board's own watchdog zeroed the drive."""
        line = self.run.board_stop(self.rig.board_stops, self.rig.last_board_stop)
        if line is not None:
            self.get_logger().warning(line)

    def publish_loop(self, frame: Frame, origin: float = 0.0) -> Time:
        """Send the frame's image and encoder (the loop's inputs); returns their stamp."""
        stamp = to_stamp(origin + frame.stamp)
        img = messages.image(frame, stamp, self.frame_id)
        self.pub_image.publish(img)
        if self.pub_info.get_subscription_count():  # beside the image, for whoever listens
            self.pub_info.publish(camera_info(img.header, img.width, img.height))
        self.pub_encoder.publish(messages.position(stamp, frame.encoder))
        return stamp

    def publish(self, frame: Frame, origin: float) -> None:
        """Send the frame's image and encoder, then the ground truth to whoever listens (none
        listening, none sent: the truth costs the loop nothing), all stamped at its instant."""
        stamp = self.publish_loop(frame, origin)
        self.run.frames += 1
        if self.pub_true.get_subscription_count():
            self.pub_true.publish(messages.position(stamp, frame.true_position))
        for pub, (x, y) in (
            (self.pub_true_px, frame.true_pixel),
            (self.pub_mean_px, frame.exposure_mean_pixel),
        ):
            if pub.get_subscription_count():
                pub.publish(messages.point(stamp, self.frame_id, x, y))

    # The end.
    def _check_duration(self) -> None:
        """Realtime: stop after the last frame (lockstep waits for its command first)."""
        if not self.finished and self.run.duration_reached(self.rig.k):
            self.end(self.run.end_line(self.rig.k))

    def destroy_node(self) -> None:
        if self.clock_mode == "realtime":
            self.frame_clock.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Console script `sim_node`."""
    return run(SimNode, args, name="sim_node")


if __name__ == "__main__":
    raise SystemExit(main())
