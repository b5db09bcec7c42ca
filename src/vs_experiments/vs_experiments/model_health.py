"""Model health, the whole case on the offline rig (issue 25): servoing at 200 frames/s with the
monitor's excitation, the camera's exposure halves (1.0 to 0.5) mid-run; the monitor flags it,
names it and offers the improved model; a servo redesigned on that offer and switched to
bumplessly follows its design again, while the law designed for the whole-frame exposure does
not. The controller is the deadbeat (step) for a one-frame actuation delay (5 ms); the default
deadbeat (ramp) goes unstable when the exposure halves. The steps compared are run without
the excitation and the excited run holds its reference still (a step of the reference is not
the excitation: the monitor leaves out the windows that hold one).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vs_analysis.monitor import ExcitedLines, MonitorReplay, ServoSeries, WindowVerdict, monitor
from vs_control.excitation import servo_excitation
from vs_control.servo import ServoSettings, build_controller, design_model
from vs_control.synthesis import Controller
from vs_model.effects import EncoderQuantization
from vs_model.loop import LoopModel

from .offline import ServoRun, sim_model, simulate_servo

FS = 200.0
SETTINGS = ServoSettings(
    kind="deadbeat", frame_rate=FS, actuation_delay=0.005, interaction_gain=100.0, reference="step"
)
DELAY = ["compute_delay:seconds=0.005"]  # the rig's actuation delay, as the actuator's
CHANGE_S, STEP_S, STEP_PX = 6.3, 14.0, 30.0
STEPS = [2.0, STEP_PX, 4.0, 0.0, STEP_S, STEP_PX]


@dataclass(frozen=True)
class ModelHealthCase:
    """The monitor's replay of the excited run, the first window naming an effect and the
    model it offers; the step at STEP_S by the law kept and by the law redesigned on the
    offer at the end of that window, and each one's distance from its design (px)."""

    replay: MonitorReplay
    named: WindowVerdict
    offered: LoopModel
    kept: ServoRun
    redesigned: ServoRun
    kept_off_design: float
    redesigned_off_design: float


def servo(excite: bool, redesigns: tuple[tuple[float, LoopModel], ...] = ()) -> ServoRun:
    """The run: the exposure halving at CHANGE_S; excited, the reference still, else the
    steps of STEPS."""
    exc = servo_excitation(build_controller(SETTINGS), FS) if excite else None
    halved = sim_model(FS, [*DELAY, "exposure:fraction=0.5"])
    return simulate_servo(
        sim_model(FS, DELAY),
        SETTINGS,
        [] if excite else STEPS,
        STEP_S + 1.0,
        excitation=exc,
        switches=((CHANGE_S, halved),),
        redesigns=redesigns,
    )


def design_response(run: ServoRun, controller: Controller) -> tuple[np.ndarray, np.ndarray]:
    """The centroid over half a second from the frame before STEP_S, and the design's
    response to the same reference from there (px)."""
    k = int(round(STEP_S * FS))
    ref, y = run.reference[k - 1 : k + 100], run.centroid[k - 1 : k + 100]
    return y, ref[0] + controller.closed_loop().filter(ref - ref[0])


def off_design(run: ServoRun, controller: Controller) -> float:
    """The largest distance (px) of the step at STEP_S from the design's response to it."""
    y, predicted = design_response(run, controller)
    return float(np.max(np.abs(y - predicted)))


def exposure_halving() -> ModelHealthCase:
    """The case, measured."""
    excite = servo_excitation(build_controller(SETTINGS), FS)
    run = servo(excite=True)
    design = design_model(SETTINGS).with_effect(EncoderQuantization(counts=2000))
    series = ServoSeries(FS, run.centroid, run.encoder, run.command, run.reference)
    lines = ExcitedLines.from_metadata(excite.metadata())
    replay = monitor(series, design, 3.0, lines=lines)
    named = next(w for w in replay.windows if w.diagnosis is not None)
    assert named.diagnosis is not None
    offered = named.diagnosis.improved
    kept, redesigned = servo(False), servo(False, ((named.end_s, offered),))
    return ModelHealthCase(
        replay,
        named,
        offered,
        kept,
        redesigned,
        off_design(kept, build_controller(SETTINGS)),
        off_design(redesigned, build_controller(SETTINGS, offered)),
    )
