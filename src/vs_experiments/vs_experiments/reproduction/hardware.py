"""Section IV-A: the test beds' figures (sensor, top frame rate, encoder, stage travel)."""

from __future__ import annotations

from dataclasses import replace

from vs_sim.render import SensorConfig

from .claim import Claim, rotational_parameters
from .rigs import (
    FIG10,
    PAPER_ENCODER_PULSES,
    PAPER_MAX_FRAME_RATE,
    PAPER_SENSOR,
    PAPER_STAGE_TRAVEL,
    fmt_steps,
    metrics,
    rotational,
    servo,
    settled,
)


def hardware() -> Claim:
    """The rigs against the paper's hardware; Fig. 10's deadbeat at the top frame rate."""
    s955 = replace(FIG10, frame_rate=PAPER_MAX_FRAME_RATE)
    m955 = metrics(servo(rotational(PAPER_MAX_FRAME_RATE), s955))
    sensor = SensorConfig()
    fov = sensor.width / 100.0  # mm: the linear rig's K_I is 100 px/mm
    counts = rotational(PAPER_MAX_FRAME_RATE).effect("encoder_quantization")["counts"]  # type: ignore[index]
    return Claim(
        "hardware",
        "The test beds: a 256 x 256 camera up to 955 frames/s, a 500-pulse encoder, a "
        "linear stage with 20 mm of travel.",
        f"{PAPER_SENSOR[0]} x {PAPER_SENSOR[1]}, {PAPER_MAX_FRAME_RATE:g} frames/s, "
        f"{PAPER_ENCODER_PULSES} pulses, {PAPER_STAGE_TRAVEL:g} mm",
        f"sensor {sensor.width} x {sensor.height} (every rig); encoder "
        f"{counts:g} counts; Fig. 10's deadbeat at "
        f"{PAPER_MAX_FRAME_RATE:g} frames/s (T = {1e3 / PAPER_MAX_FRAME_RATE:.3f} ms): "
        f"{fmt_steps(m955)}; the linear stage's image spans {fov:.2f} mm of its "
        f"{PAPER_STAGE_TRAVEL:g} mm",
        (sensor.width, sensor.height) == PAPER_SENSOR
        and counts == 4 * PAPER_ENCODER_PULSES
        and settled(m955, 0.1)
        and fov < PAPER_STAGE_TRAVEL,
        "the encoder is read in quadrature (4 counts per pulse: 2000, the reading adopted; "
        "the paper gives pulses only); the frame rate is a parameter of every rig and the "
        "top one runs like the others; the stage's travel never binds: at 100 px/mm the "
        f"marker leaves the image after {fov / 2:.2f} mm either way, so the linear runs "
        "need no position limit",
        rotational_parameters({"threshold": f"{FIG10.threshold:g} px"}),
    )
