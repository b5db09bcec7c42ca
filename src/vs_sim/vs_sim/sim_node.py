"""`sim_node`: the simulated camera-and-motor rig as a ROS node (thin wrapper over SimRig).

Publishes /camera/image_raw (mono8), /actuator/encoder, ground truth (/sim/true_position,
/sim/true_pixel, /sim/exposure_mean) and, in lockstep, /clock. Drives the motor from
/sim/drive (sensor_msgs/JointState, velocity[0]), held until the next command, or until the
simulated motor board's own watchdog zeroes it (`board_watchdog_periods` frame periods without
a command: the backstop when the actuator process dies or stalls).

Clock modes:
- realtime: a frame-clock thread sleeps to absolute wall-clock deadlines k T (an rclpy timer
  drifts: each period counts from the previous callback); a command takes effect when it
  arrives (plus any `compute_delay` effect), so the graph's real latency is part of the physics;
- lockstep: sim time, published on /clock; frame k+1 is produced as soon as the command stamped
  with frame k's stamp arrives. Without it for RESEND_AFTER s (a message lost, e.g. while DDS
  discovery completes), frame k's image and encoder are sent again with the same stamp (the
  nodes answer a repeated stamp with their previous command); after `lockstep_timeout` s the
  sim advances without it and says so.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import replace

from geometry_msgs.msg import PointStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Image, JointState

from vs_common.node import StartupError, VsNode, declare, declare_qos, from_stamp, run, to_stamp
from vs_model.effects import ExposureAveraging, parse_effect
from vs_model.errors import ModelError
from vs_model.modelfile import load

from .render import SensorConfig
from .rig import Frame, SimRig

RESEND_AFTER = 0.2  # lockstep: wall s without the frame's command before the frame is resent


class SimNode(VsNode):
    """The rig on the ROS graph."""

    def __init__(self) -> None:
        super().__init__("sim")
        p = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        fs = float(p("frame_rate", 100.0, "frame rate, Hz", 1.0, 5000.0))
        model_name = str(p("model", "paper", "physics: model file or built-in name"))
        effects = list(
            p(
                "effects",
                ["encoder_quantization:counts=2000"],
                "extra effects, NAME:PARAM=VALUE strings (default: the paper's "
                "500-pulse x4 encoder)",
            )
        )
        k_m = float(p("motor_velocity_gain", 1.0, "K_M, rad/s per unit command", 1e-9, 1e9))
        k_i = float(p("interaction_gain", 100.0, "K_I, pixels per rad", 1e-9, 1e9))
        exposure = float(p("exposure_time", 0.0, "exposure, s (0: the whole frame)", 0.0, 1.0))
        self.clock_mode = str(
            p("clock", "realtime", "realtime or lockstep", choices=("realtime", "lockstep"))
        )
        self.timeout = float(p("lockstep_timeout", 0.5, "lockstep: wall s to wait", 1e-3, 60.0))
        self.duration = float(
            p("duration", 0.0, "stop after this sim time, s (0: never)", 0.0, 1e7)
        )
        sensor = SensorConfig(
            width=int(p("width", 256, "image width, px", 8, 4096)),
            height=int(p("height", 256, "image height, px", 8, 4096)),
            spot_sigma=float(p("spot_sigma", 2.0, "marker blur radius, px", 0.3, 50.0)),
            spot_peak=float(p("spot_peak", 200.0, "still-marker peak, DN", 1.0, 1e5)),
            read_noise=float(p("read_noise", 1.5, "read noise, DN", 0.0, 100.0)),
        )
        board_periods = int(
            p(
                "board_watchdog_periods",
                10,
                "the motor board zeroes its drive after this many frame periods without a"
                " command (0: no board watchdog)",
                0,
                100000,
            )
        )
        initial = float(p("initial_position", 0.0, "arm position at start, rad", -1e3, 1e3))
        seed = int(p("seed", 0, "noise seed", 0, 2**31 - 1))
        self.frame_id = str(p("frame_id", "camera", "frame_id of the images"))
        try:
            model = load(model_name, fs)
            model = replace(model, motor_velocity_gain=k_m, interaction_gain=k_i)
            for spec in filter(None, (e.strip() for e in effects)):
                model = model.with_effect(parse_effect(spec))
            if exposure > 0.0:
                model = model.with_effect(ExposureAveraging(fraction=exposure * fs))
        except ModelError as exc:
            raise StartupError(str(exc)) from None
        self.model = model
        self.rig = SimRig(
            model,
            sensor,
            initial_position=initial,
            seed=seed,
            board_watchdog=board_periods * model.period,
        )
        self.board_periods = board_periods
        self.board_stops = 0
        self.get_logger().info(f"simulating {model.describe()}, clock {self.clock_mode}")

        self.pub_image = self.create_publisher(
            Image, "/camera/image_raw", declare_qos(self, "image", "reliable")
        )
        self.pub_encoder = self.create_publisher(
            JointState, "/actuator/encoder", declare_qos(self, "encoder", "best_effort")
        )
        truth_qos = declare_qos(self, "truth", "reliable")
        self.pub_true = self.create_publisher(JointState, "/sim/true_position", truth_qos)
        self.pub_true_px = self.create_publisher(PointStamped, "/sim/true_pixel", truth_qos)
        self.pub_mean_px = self.create_publisher(PointStamped, "/sim/exposure_mean", truth_qos)
        self.sub_drive = self.create_subscription(
            JointState, "/sim/drive", self.on_drive, declare_qos(self, "drive", "best_effort")
        )
        self.start_timeout = float(
            p(
                "start_timeout",
                10.0,
                "wall s to wait for the loop to connect before frame 0",
                0.0,
                600.0,
            )
        )
        self.wait_images = int(
            p(
                "wait_image_subscribers",
                1,
                "image subscribers to wait for before frame 0",
                0,
                100,
            )
        )
        self.wait_for = []
        for item in p("wait_for", [""], "TOPIC:SUBSCRIBERS to wait for before frame 0"):
            if item.strip():
                topic, _, count = item.rpartition(":")
                if not topic or not count.isdigit():
                    raise StartupError(f"wait_for entries are TOPIC:COUNT, got '{item}'")
                self.wait_for.append((topic, int(count)))
        self.frames = 0
        self.late_frames = 0
        self.current: Frame | None = None
        self.resends = 0
        self.lock = threading.Lock()
        if self.clock_mode == "lockstep":
            self.pub_clock = self.create_publisher(Clock, "/clock", 10)
            self.created = time.monotonic()
            self.connected_at: float | None = None
            self.waiting_since = math.inf
            self.create_timer(min(self.timeout / 4, 0.05), self.on_lockstep_timer)
        else:
            self.start = time.time()
            self.stop = threading.Event()
            self.clock_thread = threading.Thread(target=self.frame_clock, daemon=True)
            self.clock_thread.start()
            self.create_timer(0.05, self._check_duration)

    # Realtime: frame k's instant is start + k T; commands take effect on arrival.
    def frame_clock(self) -> None:
        created = time.monotonic()
        connected = None
        while not self.stop.is_set() and time.monotonic() - created < self.start_timeout:
            try:
                if connected is None and self.loop_connected():
                    connected = time.monotonic()
            except Exception:  # noqa: BLE001 - shut down while waiting
                return
            if connected is not None and time.monotonic() - connected > 0.3:
                break
            time.sleep(0.01)
        self.start = time.time()
        k = 0
        while not self.stop.is_set():
            t_k = self.start + k * self.model.period
            delay = t_k - time.time()
            if delay > 0:
                time.sleep(delay)
            elif -delay > self.model.period:
                self.late_frames += 1
            with self.lock:
                frame = self.rig.advance()
            self._report_board_stop()
            try:
                self.publish(frame, self.start)
            except Exception as exc:  # noqa: BLE001 - the context ends under this thread
                if self.stop.is_set() or not self.context.ok():
                    return
                self.report("error", f"publishing frame {frame.index} failed: {exc}")
            k += 1
            if self.duration > 0.0 and k * self.model.period > self.duration + 1e-9:
                return

    def on_drive(self, msg: JointState) -> None:
        if not msg.velocity or not math.isfinite(msg.velocity[0]):
            self.report("warn", "drive message without a finite velocity[0]: ignored")
            return
        u = float(msg.velocity[0])
        if self.clock_mode == "realtime":
            at = time.time() - self.start + self.model.command_lag()
            with self.lock:
                self.rig.command(u, at)
            return
        stamp = from_stamp(msg.header.stamp)
        t_k = self.rig.k * self.model.period
        if abs(stamp - t_k) > 1e-6:
            self.report(
                "warn",
                "lockstep: ignoring a command whose stamp is not the current"
                f" frame's ({stamp:.6f} s, waiting for {t_k:.6f} s)",
                period=5.0,
            )
            return
        self.rig.respond(u)
        if self.duration_reached():  # the last frame's command is in: the run is complete
            self._report_end()
        else:
            self.step()

    # Lockstep.
    def loop_connected(self) -> bool:
        """A command source and the awaited image subscribers are on the graph."""
        # lockstep needs a command source; realtime runs without one too (sense graphs)
        drivers = self.count_publishers(self.sub_drive.topic_name) or self.clock_mode == "realtime"
        rest = all(self.count_subscribers(t) >= n for t, n in self.wait_for)
        return (
            bool(drivers) and self.pub_image.get_subscription_count() >= self.wait_images and rest
        )

    def on_lockstep_timer(self) -> None:
        now = time.monotonic()
        if self.frames == 0:
            if self.connected_at is None and self.loop_connected():
                self.connected_at = now  # give the other side a moment to match us too
            ready = self.connected_at is not None and now - self.connected_at > 0.3
            if ready or now - self.created > self.start_timeout:
                self.step()
            return
        waited = now - self.waiting_since
        if waited > self.timeout:
            self.late_frames += 1
            self.report(
                "warn",
                f"lockstep: no command for frame {self.rig.k} after {self.timeout:g} s:"
                " advancing without it (the run is no longer deterministic)",
            )
            if self.duration_reached():
                self._report_end()
            else:
                self.step()
        elif waited > RESEND_AFTER * (self.resends + 1) and self.current is not None:
            # a message of the loop was lost (DDS discovery is asymmetric at start-up): send
            # the frame again, stamped as before; the nodes answer a repeated stamp again
            self.resends += 1
            self.get_logger().warning(
                f"lockstep: frame {self.rig.k} resent: no command {waited:.2f} s after it"
            )
            self.publish_loop(self.current)

    def _report_board_stop(self) -> None:
        """Log each time the simulated motor board's own watchdog zeroed the drive."""
        if self.rig.board_stops != self.board_stops and self.rig.last_board_stop is not None:
            self.board_stops = self.rig.board_stops
            origin = self.start if self.clock_mode == "realtime" else 0.0
            last, stop = (origin + t for t in self.rig.last_board_stop)
            self.get_logger().warning(
                f"motor board watchdog: no drive command for {self.board_periods} frame"
                f" periods: drive 0 from {stop:.6f} s (last command at {last:.6f} s)"
            )

    def step(self) -> None:
        frame = self.rig.advance()
        self._report_board_stop()
        self.pub_clock.publish(Clock(clock=to_stamp(frame.stamp)))
        self.publish(frame, 0.0)
        self.current, self.resends = frame, 0
        self.waiting_since = time.monotonic()

    def publish_loop(self, frame: Frame, origin: float = 0.0) -> object:
        """Send the frame's image and encoder (the loop's inputs); returns their stamp."""
        stamp = to_stamp(origin + frame.stamp)
        self.pub_image.publish(self._image(frame, stamp))
        enc = JointState()
        enc.header.stamp = stamp
        enc.name = ["arm"]
        enc.position = [frame.encoder]
        self.pub_encoder.publish(enc)
        return stamp

    def _image(self, frame: Frame, stamp: object) -> Image:
        img = Image()
        img.header.stamp = stamp
        img.header.frame_id = self.frame_id
        img.height, img.width = frame.image.shape
        img.encoding = "mono8"
        img.is_bigendian = 0
        img.step = img.width
        img.data = frame.image.tobytes()
        return img

    def publish(self, frame: Frame, origin: float) -> None:
        """Send the frame's image, encoder and ground truth, all stamped at its instant."""
        stamp = self.publish_loop(frame, origin)
        true = JointState()
        true.header.stamp = stamp
        true.name = ["arm"]
        true.position = [frame.true_position]
        self.pub_true.publish(true)
        for pub, (x, y) in (
            (self.pub_true_px, frame.true_pixel),
            (self.pub_mean_px, frame.exposure_mean_pixel),
        ):
            pt = PointStamped()
            pt.header.stamp = stamp
            pt.header.frame_id = self.frame_id
            pt.point.x, pt.point.y = float(x), float(y)
            pub.publish(pt)
        self.frames += 1

    def destroy_node(self) -> None:
        if self.clock_mode == "realtime":
            self.stop.set()
            self.clock_thread.join(timeout=2.0)
        super().destroy_node()

    def duration_reached(self) -> bool:
        """The last frame of `duration` has been produced."""
        return self.duration > 0.0 and self.rig.k * self.model.period >= self.duration - 1e-12

    def _report_end(self) -> None:
        self.get_logger().info(
            f"duration reached: {self.frames} frames, {self.late_frames} late,"
            f" {self.board_stops} board watchdog stops"
        )
        self.finish(0)

    def _check_duration(self) -> None:
        """Realtime: stop after the last frame (lockstep waits for its command first)."""
        if self.duration_reached():
            self._report_end()


def main(args: list[str] | None = None) -> int:
    """Console script `sim_node`."""
    return run(SimNode, args, name="sim_node")


if __name__ == "__main__":
    raise SystemExit(main())
