"""The sim node's parameters: one table (docs/parameters.md is generated from it) and what
they make: the rig's model, its sensor, the topics to wait for before frame 0."""

from __future__ import annotations

from dataclasses import replace

from vs_common.camera_info import OPTICAL_FRAME
from vs_common.parameters import (
    Parameter,
    ParameterSchema,
    ParameterValues,
    StartupError,
    qos_parameter,
)
from vs_model.effects import ExposureAveraging
from vs_model.errors import ModelError
from vs_model.loop import LoopModel
from vs_model.modelfile import load

from .render import SensorConfig
from .rig import RIG, rig_model

PARAMETERS = ParameterSchema(
    Parameter("frame_rate", 100.0, "frame rate, Hz", 1.0, 5000.0),
    Parameter("model", "paper", "physics: model file or built-in name"),
    Parameter(
        "effects",
        [""],
        "effects added to the model, NAME:PARAM=VALUE strings (one of a name the model has"
        " replaces it); set at runtime, the rig switches at the next frame",
        runtime=True,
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


def sim_model(v: ParameterValues) -> LoopModel:
    """The rig's model: `model` at `frame_rate` with the gains, `effects`, the encoder and
    the exposure of the parameters (StartupError if invalid)."""
    fs = v.number("frame_rate")
    try:
        model = load(v.text("model"), fs)
        model = replace(
            model,
            motor_velocity_gain=v.number("motor_velocity_gain"),
            interaction_gain=v.number("interaction_gain"),
        )
        model = rig_model(model, v.sequence("effects"), v.integer("encoder_counts"))
        exposure = v.number("exposure_time")
        if exposure > 0.0:
            model = model.with_effect(ExposureAveraging(fraction=exposure * fs))
    except ModelError as exc:
        raise StartupError(str(exc)) from None
    return model


def switched_model(v: ParameterValues, effects: list[str]) -> LoopModel:
    """The rig's model with `effects` in place of the parameters' (ModelError if invalid)."""
    try:
        return sim_model(ParameterValues({**v, "effects": list(effects)}))
    except StartupError as exc:
        raise ModelError(str(exc)) from None


def sensor_config(v: ParameterValues) -> SensorConfig:
    """The simulated sensor of the parameters."""
    return SensorConfig(
        width=v.integer("width"),
        height=v.integer("height"),
        spot_sigma=v.number("spot_sigma"),
        spot_peak=v.number("spot_peak"),
        read_noise=v.number("read_noise"),
    )


def wait_for(entries: list[str]) -> list[tuple[str, int]]:
    """`wait_for`'s TOPIC:SUBSCRIBERS entries as (topic, count); blank ones skipped
    (StartupError for another form)."""
    out = []
    for item in entries:
        if item.strip():
            topic, _, count = item.rpartition(":")
            if not topic or not count.isdigit():
                raise StartupError(f"wait_for entries are TOPIC:COUNT, got '{item}'")
            out.append((topic, int(count)))
    return out
