"""`sim_node`: the simulated camera-and-motor rig as a ROS node (thin wrapper over SimRig).

Publishes /camera/image_raw (mono8), /actuator/encoder, ground truth (/sim/true_position,
/sim/true_pixel, /sim/exposure_mean), /diagnostics (about 1 Hz) and, in lockstep, /clock. Drives
the motor from /sim/drive (sensor_msgs/JointState, velocity[0]; header.stamp the instant the
board applies it), held until the next command, or until the simulated motor
board's own watchdog zeroes it (`board_watchdog_periods` frame periods without a command: the
backstop when the actuator process dies or stalls).

Clock modes:
- realtime: a frame-clock thread sleeps to absolute wall-clock instants start + k T (an rclpy
  timer drifts: each period counts from the previous callback). Like a real camera it never
  falls behind: a frame whose instant passed by more than `frame_deadline` periods is dropped
  (counted), the motion goes on. A drive takes effect at its stamp, or on arrival when it
  arrives later (counted late), plus any `compute_delay` effect of the rig. With a command
  source on the graph, `duration` counts from the loop closing (the first drive), so a loop
  whose discovery completes late under load still runs for the whole duration; the frames
  before it are counted (`frames_before_loop_closed`);
- lockstep: sim time, published on /clock; frame k+1 is produced as soon as the drive for
  frame k (stamped at or after frame k's instant) arrives. Without it for RESEND_AFTER s (a
  message lost, e.g. while DDS discovery completes), frame k's image and encoder are sent
  again with the same stamp (the nodes answer a repeated stamp with their previous command);
  after `lockstep_timeout` s the sim advances without it and says so. With no command source
  on /sim/drive (no publisher CONNECT_SETTLE s after the rest of the graph connected) the sim
  says so once and runs open loop at full speed; the first source that appears (a publisher
  or a drive) locks every later frame to its drive.

Either clock ends the run after `duration`, or after the last frame an experiment announces
(its stamp, latched on `vs/last_frame`): in lockstep once that frame's drive is in, so the run
ends at a frame boundary.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import replace

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PointStamped
from rclpy.timer import Timer
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState

from vs_common import topics as T
from vs_common.camera_info import OPTICAL_FRAME, camera_info
from vs_common.diagnostics import GridSlots, StatusPublisher
from vs_common.node import VsNode, run
from vs_common.parameters import Parameter, ParameterSchema, StartupError, qos_parameter
from vs_common.qos import profile
from vs_common.stamps import from_stamp, to_stamp
from vs_model.effects import ExposureAveraging
from vs_model.errors import ModelError
from vs_model.modelfile import load

from .render import SensorConfig
from .rig import RIG, Frame, SimRig, rig_model

RESEND_AFTER = 0.2  # lockstep: wall s without the frame's command before the frame is resent
CONNECT_SETTLE = 1.0  # realtime: wall s from the graph looking connected to frame 0; lockstep:
# wall s from the rest connected to frame 0 open loop, while no command source is on the graph
LOCKSTEP_SETTLE = 0.3  # lockstep: wall s from the whole loop connected to frame 0
OPEN_LOOP_BURST = 0.01  # lockstep open loop: wall s of frames per timer callback


PARAMETERS = ParameterSchema(
    Parameter("frame_rate", 100.0, "frame rate, Hz", 1.0, 5000.0),
    Parameter("model", "paper", "physics: model file or built-in name"),
    Parameter(
        "effects",
        [""],
        "effects added to the model, NAME:PARAM=VALUE strings (one of a name the model has"
        " replaces it)",
    ),
    Parameter(
        "encoder_counts",
        RIG.encoder_counts,
        "the encoder's counts per revolution, unless the model has an encoder_quantization"
        " (0: an ideal encoder)",
        0,
        1_000_000_000,
    ),
    Parameter(
        "motor_velocity_gain", RIG.motor_velocity_gain, "K_M, rad/s per unit command", 1e-9, 1e9
    ),
    Parameter("interaction_gain", RIG.interaction_gain, "K_I, pixels per rad", 1e-9, 1e9),
    Parameter("exposure_time", 0.0, "exposure, s (0: the whole frame)", 0.0, 1.0),
    Parameter("clock", "realtime", "realtime or lockstep", choices=("realtime", "lockstep")),
    Parameter("lockstep_timeout", 0.5, "lockstep: wall s to wait", 1e-3, 60.0),
    Parameter(
        "frame_deadline",
        1.0,
        "realtime: a frame whose instant passed by more than this many frame periods is"
        " dropped (counted), as a camera drops what it cannot deliver",
        0.0,
        100.0,
    ),
    Parameter("duration", 0.0, "stop after this sim time, s (0: never)", 0.0, 1e7),
    Parameter("width", 256, "image width, px", 8, 4096),
    Parameter("height", 256, "image height, px", 8, 4096),
    Parameter("spot_sigma", 2.0, "marker blur radius, px", 0.3, 50.0),
    Parameter("spot_peak", 200.0, "still-marker peak, DN", 1.0, 1e5),
    Parameter("read_noise", 1.5, "read noise, DN", 0.0, 100.0),
    Parameter(
        "board_watchdog_periods",
        10,
        "the motor board zeroes its drive after this many frame periods without a command"
        " (0: no board watchdog)",
        0,
        100000,
    ),
    Parameter("initial_position", 0.0, "arm position at start, rad", -1e3, 1e3),
    Parameter("seed", 0, "noise seed", 0, 2**31 - 1),
    Parameter("frame_id", OPTICAL_FRAME, "frame_id of the images (an optical frame, REP-103)"),
    Parameter(
        "start_timeout", 10.0, "wall s to wait for the loop to connect before frame 0", 0.0, 600.0
    ),
    Parameter("wait_image_subscribers", 1, "image subscribers to wait for before frame 0", 0, 100),
    Parameter("wait_for", [""], "TOPIC:SUBSCRIBERS to wait for before frame 0"),
    qos_parameter("image", "reliable"),
    qos_parameter("camera_info", "reliable"),
    qos_parameter("encoder", "best_effort"),
    qos_parameter("truth", "reliable"),
    qos_parameter("drive", "best_effort"),
)


class SimNode(VsNode):
    """The simulated camera and motor: blurred images of the marker and encoder readings."""

    PARAMETERS = PARAMETERS

    def __init__(self) -> None:
        super().__init__("sim")
        v = PARAMETERS.declare(self)
        fs = v.number("frame_rate")
        self.clock_mode = v.text("clock")
        self.timeout = v.number("lockstep_timeout")
        self.frame_deadline = v.number("frame_deadline")
        self.duration = v.number("duration")
        self.frame_id = v.text("frame_id")
        sensor = SensorConfig(
            width=v.integer("width"),
            height=v.integer("height"),
            spot_sigma=v.number("spot_sigma"),
            spot_peak=v.number("spot_peak"),
            read_noise=v.number("read_noise"),
        )
        board_periods = v.integer("board_watchdog_periods")
        model_name, effects = v.text("model"), v.sequence("effects")
        k_m, k_i = v.number("motor_velocity_gain"), v.number("interaction_gain")
        exposure = v.number("exposure_time")
        initial, seed = v.number("initial_position"), v.integer("seed")
        try:
            model = load(model_name, fs)
            model = replace(model, motor_velocity_gain=k_m, interaction_gain=k_i)
            model = rig_model(model, effects, v.integer("encoder_counts"))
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
        self.wait_for = []
        for item in v.sequence("wait_for"):
            if item.strip():
                topic, _, count = item.rpartition(":")
                if not topic or not count.isdigit():
                    raise StartupError(f"wait_for entries are TOPIC:COUNT, got '{item}'")
                self.wait_for.append((topic, int(count)))
        self.frames = 0
        self.late_frames = 0  # lockstep: frames produced without their command
        self.dropped = 0  # realtime: frames whose instant the sim could not make
        self.drives = 0  # drives received after frame 0 (stops included)
        # the frame instants that got a drive, each once (stops off the grid apart)
        self.drive_slots = GridSlots(self.model.period)
        self.late_drives = 0  # of those, arrived after their instant (applied on arrival)
        self.late_drive_max = 0.0  # s
        self.last_drive_stamp = -math.inf  # lockstep: the apply instant accepted last
        self.expect_drives = False  # realtime: a command source was on the graph at frame 0
        self.closed_k: int | None = None  # realtime: the frame the first drive arrived for
        self.last_frame_stamp: float | None = None  # announced on vs/last_frame
        self.create_subscription(Time, T.LAST_FRAME.name, self.on_last_frame, profile("latched"))
        self.status = StatusPublisher(self, self.diagnostics)
        self.current: Frame | None = None
        self.resends = 0
        self.lock = threading.Lock()
        if self.clock_mode == "lockstep":
            self.pub_clock = self.create_publisher(Clock, "/clock", 10)
            self.created = time.monotonic()
            self.connected_at: float | None = None  # the whole loop, command source too
            self.inputs_at: float | None = None  # image subscribers and wait_for
            self.waiting_since = math.inf
            self.open_timer: Timer | None = None  # open loop: the timer that steps the frames
            self.open_loop_frames = 0
            self.create_timer(min(self.timeout / 4, 0.05), self.on_lockstep_timer)
        else:
            self.start = time.time()
            self.running = False  # frame 0 not yet: the board's clock has not started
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
            # the others' side of discovery may lag ours (slow under load): a second more
            if connected is not None and time.monotonic() - connected > CONNECT_SETTLE:
                break
            time.sleep(0.01)
        with self.lock:  # drives stamped against the start from here on
            self.expect_drives = self.count_publishers(self.sub_drive.topic_name) > 0
            self.start = time.time()
            self.running = True
        period = self.model.period
        k = 0
        while not self.stop.is_set():
            t_k = self.start + k * period
            delay = t_k - time.time()
            if delay > 0 and self.stop.wait(delay):
                return
            if time.time() - t_k > self.frame_deadline * period:
                # cannot make this instant: drop it and every instant already past
                skip_to = max(k + 1, math.floor((time.time() - self.start) / period) + 1)
                self.dropped += skip_to - k
                k = skip_to
                continue
            with self.lock:
                frame = self.rig.advance(k)
            self._report_board_stop()
            try:
                self.publish(frame, self.start)
            except Exception as exc:  # noqa: BLE001 - the context ends under this thread
                if self.stop.is_set() or not self.context.ok():
                    return
                self.report("error", f"publishing frame {frame.index} failed: {exc}")
            k += 1
            if self.expect_drives and self.closed_k is None and k * period > self.start_timeout:
                self.expect_drives = False  # no command source after all
                self.report(
                    "warn",
                    f"no drive in {self.start_timeout:g} s of frames: the duration counts from"
                    " frame 0",
                )
            origin = self.duration_origin()
            if origin is not None and (k - origin) * period > self.duration + 1e-9:
                return
            last = self.last_frame()
            if last is not None and k > last:
                return

    def on_drive(self, msg: JointState) -> None:
        if not msg.velocity or not math.isfinite(msg.velocity[0]):
            self.report("warn", "drive message without a finite velocity[0]: ignored")
            return
        u = float(msg.velocity[0])
        stamp = from_stamp(msg.header.stamp)  # the instant to apply it
        lag = self.model.command_lag()  # the rig's own compute_delay effect, if any
        if self.clock_mode == "realtime":
            with self.lock:
                if not self.running:  # before frame 0: held from frame 0 on (the start
                    # instant is not known yet: a stamp measured from a provisional one
                    # would land in the future and renew the board's watchdog)
                    self.rig.command(u, 0.0)
                    return
                now = time.time() - self.start
                at = stamp - self.start
                self.drives += 1
                self.drive_slots.add(stamp)
                if self.closed_k is None:  # the drive for the frame just produced
                    self.closed_k = self.rig.k
                    self.get_logger().info(
                        f"loop closed at frame {self.closed_k} ({now * 1e3:.0f} ms after frame 0)"
                        + (": the duration counts from here" if self.duration > 0 else "")
                    )
                if at < now:  # late (stops too: they are stamped when decided)
                    self.late_drives += 1
                    self.late_drive_max = max(self.late_drive_max, now - at)
                    at = now
                self.rig.command(u, at + lag)
            return
        if self.finished:
            return
        if self.open_timer is not None:  # a command source, before the graph showed it
            self.lock_to_source()
        t_k = self.rig.k * self.model.period
        if t_k - 1e-9 <= stamp <= self.last_drive_stamp + 1e-9 and u == 0.0:
            self.rig.command(u, stamp + lag)  # a stop after this frame's drive: no step
            return
        if stamp < t_k - 1e-9 or stamp <= self.last_drive_stamp + 1e-9:
            self.report(
                "warn",
                f"lockstep: ignoring a drive for an earlier frame (stamped {stamp:.6f} s,"
                f" frame {self.rig.k} is at {t_k:.6f} s)",
                period=5.0,
            )
            return
        self.last_drive_stamp = stamp
        self.drives += 1
        self.rig.command(u, stamp + lag)
        if self.duration_reached():  # the last frame's command is in: the run is complete
            self._report_end()
        else:
            self.step()

    def on_last_frame(self, msg: Time) -> None:
        """An experiment's last frame: the run ends with it."""
        self.last_frame_stamp = from_stamp(msg)
        last = self.last_frame()
        self.get_logger().info(
            f"the run ends with frame {last} ({self.last_frame_stamp:.6f} s), announced on"
            f" {T.LAST_FRAME.name}"
            if last is not None
            else f"the run ends with the frame stamped {self.last_frame_stamp:.6f} s"
        )

    def last_frame(self) -> int | None:
        """The index of the frame announced on vs/last_frame (None: none, or the realtime
        frame clock not started)."""
        if self.last_frame_stamp is None:
            return None
        if self.clock_mode == "realtime":
            if not self.running:
                return None
            return round((self.last_frame_stamp - self.start) / self.model.period)
        return round(self.last_frame_stamp / self.model.period)

    # Lockstep.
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

    def start_lockstep(self, now: float) -> None:
        """Frame 0: LOCKSTEP_SETTLE s after the whole loop connected (the other side may still
        be matching us); open loop CONNECT_SETTLE s after the inputs connected with no command
        source; or at `start_timeout`."""
        source = self.has_source()
        inputs = self.inputs_connected()
        if self.inputs_at is None and inputs:
            self.inputs_at = now
        if self.connected_at is None and inputs and source:
            self.connected_at = now
        if self.connected_at is not None and now - self.connected_at > LOCKSTEP_SETTLE:
            self.step()
        elif now - self.created > self.start_timeout and source:
            self.step()
        elif now - self.created > self.start_timeout:
            self.start_open_loop()
        elif not source and self.inputs_at is not None and now - self.inputs_at > CONNECT_SETTLE:
            self.start_open_loop()

    def start_open_loop(self) -> None:
        """No command source: frames at full speed, the drive held (the board's watchdog as
        set), until a source appears."""
        self.get_logger().info(
            f"lockstep: no command source on {self.sub_drive.topic_name}: running open loop at"
            " full speed; a source that appears locks each later frame to its drive"
        )
        self.open_timer = self.create_timer(0.001, self.on_open_loop)

    def on_open_loop(self) -> None:
        """Open loop: frames for OPEN_LOOP_BURST s, unless a command source appeared."""
        if self.finished or self.open_timer is None:
            return
        if self.has_source():
            self.lock_to_source()
            return
        until = time.monotonic() + OPEN_LOOP_BURST
        while time.monotonic() < until:
            if self.duration_reached():
                self.stop_open_loop()
                self._report_end()
                return
            self.step()
            self.open_loop_frames += 1

    def stop_open_loop(self) -> None:
        if self.open_timer is not None:
            self.destroy_timer(self.open_timer)
            self.open_timer = None

    def lock_to_source(self) -> None:
        """A command source appeared: the frame just produced waits for its drive, and so does
        every later one."""
        self.stop_open_loop()
        self.get_logger().info(
            f"lockstep: a command source is on {self.sub_drive.topic_name}: from frame"
            f" {max(self.rig.k, 0)} each frame waits for its drive"
        )
        self.resends = 0
        self.waiting_since = time.monotonic()

    def on_lockstep_timer(self) -> None:
        now = time.monotonic()
        if self.finished or self.open_timer is not None:
            return
        if self.frames == 0:
            self.start_lockstep(now)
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
        img = self._image(frame, stamp)
        self.pub_image.publish(img)
        if self.pub_info.get_subscription_count():  # beside the image, for whoever listens
            self.pub_info.publish(camera_info(img.header, img.width, img.height))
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
        """Send the frame's image and encoder, then the ground truth to whoever listens (none
        listening, none sent: the truth costs the loop nothing), all stamped at its instant."""
        stamp = self.publish_loop(frame, origin)
        self.frames += 1
        if self.pub_true.get_subscription_count():
            true = JointState()
            true.header.stamp = stamp
            true.name = ["arm"]
            true.position = [frame.true_position]
            self.pub_true.publish(true)
        for pub, (x, y) in (
            (self.pub_true_px, frame.true_pixel),
            (self.pub_mean_px, frame.exposure_mean_pixel),
        ):
            if not pub.get_subscription_count():
                continue
            pt = PointStamped()
            pt.header.stamp = stamp
            pt.header.frame_id = self.frame_id
            pt.point.x, pt.point.y = float(x), float(y)
            pub.publish(pt)

    def destroy_node(self) -> None:
        if self.clock_mode == "realtime":
            self.stop.set()
            self.clock_thread.join(timeout=2.0)
        super().destroy_node()

    def duration_origin(self) -> int | None:
        """The frame `duration` counts from: 0, or in realtime with a command source the frame
        the loop closed at; None while that is awaited (the frame clock gives up waiting after
        `start_timeout` s of frames) or without a duration."""
        if self.duration <= 0.0:
            return None
        if self.clock_mode == "lockstep" or not self.expect_drives:
            return 0
        return self.closed_k

    def duration_reached(self) -> bool:
        """The run's last frame has been produced: that of `duration`, or the one announced on
        vs/last_frame."""
        last = self.last_frame()
        if last is not None and self.rig.k >= last:
            return True
        origin = self.duration_origin()
        return origin is not None and (
            (self.rig.k - origin) * self.model.period >= self.duration - 1e-12
        )

    def status_values(self) -> dict[str, object]:
        """The timing figures of /diagnostics and the closing line."""
        return {
            "frames": self.frames,
            "frames_dropped": self.dropped,
            "frames_before_loop_closed": self.closed_k or 0,
            "frames_without_command": self.late_frames,
            "frames_open_loop": self.open_loop_frames if self.clock_mode == "lockstep" else 0,
            "drives": self.drives,
            # from the first drive's instant to the last: how many got one, how many none
            "drive_instants": self.drive_slots.span,
            "drive_instants_missing": self.drive_slots.holes,
            "drives_late": self.late_drives,
            "drives_late_max_ms": f"{self.late_drive_max * 1e3:.3f}",
            "board_watchdog_stops": self.board_stops,
        }

    def diagnostics(self) -> tuple[str, str, dict[str, object]]:
        if self.dropped or self.late_frames or self.late_drives:
            return "warn", "frames dropped or drives late", self.status_values()
        return "ok", "on schedule", self.status_values()

    def _report_end(self) -> None:
        v = self.status_values()
        last = self.last_frame()
        why = "the announced last frame" if last is not None and self.rig.k >= last else "duration"
        self.get_logger().info(
            f"run complete at frame {self.rig.k} ({why}): {v['frames']} frames published,"
            f" {v['frames_dropped']} dropped (instant missed),"
            f" {v['frames_without_command']} without their command (lockstep),"
            f" {v['frames_open_loop']} open loop (lockstep, no command source),"
            f" {v['drives_late']} drives late (at most {v['drives_late_max_ms']} ms),"
            f" {v['board_watchdog_stops']} board watchdog stops"
        )
        self.status.publish()
        self.finish(0)

    def _check_duration(self) -> None:
        """Realtime: stop after the last frame (lockstep waits for its command first)."""
        if not self.finished and self.duration_reached():
            self._report_end()


def main(args: list[str] | None = None) -> int:
    """Console script `sim_node`."""
    return run(SimNode, args, name="sim_node")


if __name__ == "__main__":
    raise SystemExit(main())
