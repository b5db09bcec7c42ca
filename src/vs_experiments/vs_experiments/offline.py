"""The experiments without ROS: the same rig, tracker, control laws and actuator safety as
`vs launch ident|servo --sim --clock lockstep`, stepped in one process; the identification is
written to a bag with the topics and messages the graph records.

Frame k: the rig exposes and samples (SimRig.advance), the tracker measures the image, the
encoder loop commands u_k = Kp (r_k - encoder_k), applied from t_k + compute_delay (lockstep
timing). Used by the hidden-effect tests, `vs simulate ident` and `vs reproduce`, where the
graph's process start-up would cost more than the experiment.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vs_actuator.safety import ActuatorSafety, Limits
from vs_bags.typestore import typestore
from vs_bags.writer import header, joint_state, mcap_writer, mono8, point_stamped, serialize
from vs_common import topics as T
from vs_common.camera_info import OPTICAL_FRAME
from vs_control.excitation import ServoExcitation
from vs_control.identification import SteppedSine, encoder_loop_gain
from vs_control.multisine import Multisine
from vs_control.servo import ServoSettings, VisualServo, build_controller, reference_schedule
from vs_model.loop import LoopModel
from vs_sim.render import SensorConfig
from vs_sim.rig import RIG, SimRig, rig_model
from vs_tracker.centroid import CentroidTracker


@dataclass
class IdentRun:
    """Per frame: stamp (s), reference and encoder (rad), command, centroid x (px, NaN if lost)."""

    stamp: np.ndarray
    reference: np.ndarray
    encoder: np.ndarray
    command: np.ndarray
    centroid: np.ndarray
    images: list[np.ndarray] | None = None  # the frames (simulate_ident(keep_images=True))


def simulate_ident(
    rig_model: LoopModel,
    plan: SteppedSine | Multisine,
    bandwidth: float = 0.5,
    sensor: SensorConfig | None = None,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
    keep_images: bool = False,
) -> IdentRun:
    """Run the identification (stepped sines or a multisine) on a simulated rig whose physics
    is `rig_model`.

    The loop gain is designed from the nominal K_M (the experimenter does not know the hidden
    effects), as ident_node does.
    """
    rig = SimRig(rig_model, sensor, seed=seed)
    tracker = CentroidTracker()
    kp = encoder_loop_gain(rig_model.motor_velocity_gain / plan.fs, bandwidth)
    ref = plan.reference()
    n = ref.size
    out = IdentRun(np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n))
    out.images = [] if keep_images else None
    for k in range(n):
        frame = rig.advance()
        c = tracker.update(frame.image)
        if out.images is not None:
            out.images.append(frame.image.copy())
        u = kp * (ref[k] - frame.encoder)
        rig.respond(u)
        out.stamp[k], out.reference[k], out.encoder[k] = frame.stamp, ref[k], frame.encoder
        out.command[k], out.centroid[k] = u, c.x
        if progress is not None and (k % 500 == 0 or k == n - 1):
            progress(k + 1, n)
    return out


TOPICS = {  # the roles of an identification bag, from the topic table (root namespace)
    role: (t.absolute, t.msgtype)
    for role, t in (
        ("reference", T.IDENT_REFERENCE),
        ("encoder", T.ENCODER),
        ("command", T.COMMAND),
        ("centroid", T.CENTROID),
    )
}


def write_bag(
    run: IdentRun,
    bag: str | Path,
    origin: float = 1000.0,
    topics: dict[str, str] | None = None,
    skip_nan: bool = False,
    leave_out: tuple[str, ...] = (),
    encoder_per_frame: int = 1,
) -> None:
    """The run as an MCAP bag with the graph's topics (stamps offset by `origin` s), and the
    camera's images (mono8) when the run kept them.

    `topics` renames roles (as another rig's recorder would); with `skip_nan`, NaN samples are
    not written at all (as a recorder that lost those messages); the roles in `leave_out` are
    not recorded (e.g. the centroid, as a bag of images without a tracker); with
    `encoder_per_frame` n > 1 the encoder is read n times a frame (at the frame's instant and
    between it and the next, linear between the two readings: an encoder faster than the
    camera)."""
    names = {role: (topics or {}).get(role, topic) for role, (topic, _) in TOPICS.items()}
    writer = mcap_writer(bag)
    try:
        conns = {
            role: writer.add_connection(names[role], msgtype, typestore=typestore())
            for role, (_, msgtype) in TOPICS.items()
            if role not in leave_out
        }
        image = (
            writer.add_connection(T.IMAGE.absolute, T.IMAGE.msgtype, typestore=typestore())
            if run.images is not None
            else None
        )
        for k in range(run.stamp.size):
            s = origin + float(run.stamp[k])
            h, ns = header(s), int(round(s * 1e9))
            msgs = {
                "reference": joint_state(h, float(run.reference[k]), None),
                "encoder": joint_state(h, float(run.encoder[k]), None),
                "command": joint_state(h, None, float(run.command[k])),
                "centroid": point_stamped(h, float(run.centroid[k])),
            }
            between = []  # the encoder's readings between this frame and the next
            for j in range(1, encoder_per_frame if k + 1 < run.stamp.size else 1):
                x = run.encoder[k] + (run.encoder[k + 1] - run.encoder[k]) * j / encoder_per_frame
                sj = s + (run.stamp[k + 1] - run.stamp[k]) * j / encoder_per_frame
                between.append((int(round(sj * 1e9)), joint_state(header(sj), float(x), None)))
            for role, msg in msgs.items():
                if role in leave_out or (skip_nan and not np.isfinite(getattr(run, role)[k])):
                    continue
                writer.write(conns[role], ns, serialize(msg, TOPICS[role][1]))
            for ns_j, msg in between:
                writer.write(conns["encoder"], ns_j, serialize(msg, TOPICS["encoder"][1]))
            if image is not None and run.images is not None:
                img = mono8(header(s, OPTICAL_FRAME), run.images[k])
                writer.write(image, ns, serialize(img, T.IMAGE.msgtype))
    finally:
        writer.close()


def sim_model(
    frame_rate: float,
    effects: list[str] | tuple[str, ...] = (),
    interaction_gain: float = RIG.interaction_gain,
) -> LoopModel:
    """The sim node's default physics (the paper model, the rig's K_I and encoder: vs_sim.rig)
    with extra effects given as NAME:PARAM=VALUE strings."""
    from dataclasses import replace

    from vs_model.modelfile import builtin

    base = replace(builtin("paper", frame_rate), interaction_gain=interaction_gain)
    return rig_model(base, effects)


@dataclass
class ServoRun:
    """Per frame: stamp (s), reference and centroid (px), command, applied drive, true position;
    the encoder (rad) and the excitation added to the reference (px, zero without one)."""

    fs: float
    stamp: np.ndarray
    reference: np.ndarray
    centroid: np.ndarray
    command: np.ndarray
    applied: np.ndarray
    position: np.ndarray
    reasons: dict[str, int]
    encoder: np.ndarray = field(default_factory=lambda: np.zeros(0))
    excitation: np.ndarray = field(default_factory=lambda: np.zeros(0))


def simulate_servo(
    rig_model: LoopModel,
    settings: ServoSettings,
    steps: list[float],
    duration: float,
    limits: Limits | None = None,
    command_limit: float = math.inf,
    seed: int = 0,
    excitation: ServoExcitation | None = None,
    switches: tuple[tuple[float, LoopModel], ...] = (),
    redesigns: tuple[tuple[float, LoopModel], ...] = (),
) -> ServoRun:
    """The visual loop of `vs launch servo --sim --clock lockstep`, in one process.

    Frame k: the rig exposes and samples, the tracker measures, the servo (designed from
    `settings`) commands from the centroid against `reference_schedule(steps)` relative to the
    first centroid plus the `excitation` at frame k, the actuator's safety logic decides the
    drive, applied from t_k + compute_delay. Each of `switches` (time s, physics) replaces the
    rig's physics from the first frame at or after that time on (SimRig.switched), as a
    camera's auto-exposure would; each of `redesigns` (time s, design model) redesigns the
    servo on that model there and switches to it bumplessly (VisualServo.switch).
    """
    rig = SimRig(rig_model, seed=seed)
    pending = sorted(switches, key=lambda s: s[0])
    redesign = sorted(redesigns, key=lambda s: s[0])
    tracker = CentroidTracker()
    servo = VisualServo(build_controller(settings), settings.threshold, limit=command_limit)
    safety = ActuatorSafety(limits or Limits(frame_period=1.0 / settings.frame_rate))
    n = int(round(duration * settings.frame_rate))

    def unset() -> np.ndarray:
        return np.full(n, np.nan)

    out = ServoRun(settings.frame_rate, unset(), unset(), unset(), unset(), unset(), unset(), {})
    out.encoder = unset()
    out.excitation = excitation.series(n) if excitation is not None else np.zeros(n)
    origin = math.nan
    for k in range(n):
        while pending and pending[0][0] <= k / settings.frame_rate + 1e-9:
            rig = rig.switched(pending.pop(0)[1])
        while redesign and redesign[0][0] <= k / settings.frame_rate + 1e-9:
            servo.switch(build_controller(settings, redesign.pop(0)[1]))
        frame = rig.advance()
        c = tracker.update(frame.image).x
        if not math.isfinite(origin) and math.isfinite(c):
            origin = c
        ref = (
            reference_schedule(steps, origin, frame.stamp) + out.excitation[k]
            if math.isfinite(origin)
            else c
        )
        if math.isfinite(ref):
            servo.set_reference(ref)
        u = servo.update(c).command
        safety.encoder(frame.encoder, frame.stamp)
        decision = safety.command(u, frame.stamp, frame.stamp)
        out.reasons[decision.reason] = out.reasons.get(decision.reason, 0) + 1
        rig.respond(decision.output)
        out.stamp[k], out.reference[k], out.centroid[k] = frame.stamp, ref, c
        out.command[k], out.applied[k], out.position[k] = u, decision.output, frame.true_position
        out.encoder[k] = frame.encoder
    return out


SERVO_TOPICS = {  # the roles of a servo bag, from the topic table (root namespace)
    role: (t.absolute, t.msgtype)
    for role, t in (
        ("reference", T.REFERENCE_ACTIVE),
        ("encoder", T.ENCODER),
        ("command", T.COMMAND),
        ("centroid", T.CENTROID),
    )
}


def write_servo_bag(run: ServoRun, bag: str | Path, origin: float = 1000.0) -> None:
    """A servo run as an MCAP bag with the graph's topics (stamps offset by `origin` s): the
    centroid, the encoder, the command and the reference in force at each frame (the
    excitation included) on control/reference_active."""
    if run.encoder.size != run.stamp.size:
        raise ValueError("the run has no encoder readings: simulate it with simulate_servo")
    writer = mcap_writer(bag)
    try:
        conns = {
            role: writer.add_connection(topic, msgtype, typestore=typestore())
            for role, (topic, msgtype) in SERVO_TOPICS.items()
        }
        for k in range(run.stamp.size):
            s = origin + float(run.stamp[k])
            h, ns = header(s), int(round(s * 1e9))
            msgs = {
                "reference": point_stamped(h, float(run.reference[k])),
                "encoder": joint_state(h, float(run.encoder[k]), None),
                "command": joint_state(h, None, float(run.command[k])),
                "centroid": point_stamped(h, float(run.centroid[k])),
            }
            for role, msg in msgs.items():
                writer.write(conns[role], ns, serialize(msg, SERVO_TOPICS[role][1]))
    finally:
        writer.close()
