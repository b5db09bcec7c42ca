"""Closing the loop on the model, deliberately (issue 25): the monitor flags the exposure
halving on a servo run and offers the improved model; a servo redesigned on that model and
switched to bumplessly settles its next step as its design predicts, while the law designed
for the whole-frame exposure does not. Offline rig, 200 frames/s, the deadbeat (step) for a
one-frame actuation delay (5 ms), 30 px steps.

Measured: the window 6 to 9 s is flagged, not diagnosed (it overlaps the last fitting one, 5
to 8 s, so it may hold the physics before the change); the first after that one, 8 to 11 s,
offers exposure fraction 0.485 (K_I 99.98 px/rad). The law redesigned on it follows its
design's response to the step at 12 s within 0.33 px (0.09 px on the exact model: the rest is
the 3 % error of the fraction); the law designed for the whole-frame exposure is 7.5 px off
its own."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from vs_analysis.monitor import ExcitedLines, ServoSeries, monitor
from vs_control.excitation import servo_excitation
from vs_control.servo import ServoSettings, build_controller, design_model
from vs_experiments.offline import sim_model, simulate_servo
from vs_model.effects import EncoderQuantization

FS = 200.0
SETTINGS = ServoSettings(
    kind="deadbeat", frame_rate=FS, actuation_delay=0.005, interaction_gain=100.0, reference="step"
)
DELAY = ["compute_delay:seconds=0.005"]  # the rig's actuation delay, as the actuator's
CHANGE_S, STEP_S = 6.3, 12.0
STEPS = [2.0, 30.0, 4.0, 0.0, STEP_S, 30.0]


def _servo(excite: bool, redesigns=()):
    exc = servo_excitation(build_controller(SETTINGS), FS) if excite else None
    halved = sim_model(FS, [*DELAY, "exposure:fraction=0.5"])
    run = simulate_servo(
        sim_model(FS, DELAY),
        SETTINGS,
        STEPS,
        STEP_S + 1.0,
        excitation=exc,
        switches=((CHANGE_S, halved),),
        redesigns=redesigns,
    )
    return run, exc


@functools.cache
def _offer():
    """The first window the monitor names an effect in after the change, and the model it
    offers."""
    run, exc = _servo(excite=True)
    design = design_model(SETTINGS).with_effect(EncoderQuantization(counts=2000))
    lines = ExcitedLines.from_metadata(exc.metadata())
    series = ServoSeries(FS, run.centroid, run.encoder, run.command)
    replay = monitor(series, design, 3.0, lines=lines)
    flagged = next(w for w in replay.windows if w.diagnosis is not None)
    assert flagged.diagnosis is not None
    return flagged, flagged.diagnosis.improved


def _off_design(run, controller) -> float:
    """The largest distance (px) of the step at STEP_S from the design's response to it."""
    k = int(STEP_S * FS)
    ref, y = run.reference[k - 1 : k + 100], run.centroid[k - 1 : k + 100]
    predicted = ref[0] + controller.closed_loop().filter(ref - ref[0])
    return float(np.max(np.abs(y - predicted)))


def test_the_offered_model_names_the_halved_exposure():
    flagged, offered = _offer()
    assert CHANGE_S < flagged.start_s and flagged.end_s <= CHANGE_S + 5.0
    assert flagged.effect == "exposure"
    assert offered.effect("exposure")["fraction"] == pytest.approx(0.5, rel=0.1)
    assert offered.interaction_gain == pytest.approx(100.0, rel=0.01)  # the rig's K_I


def test_a_law_redesigned_on_the_offer_settles_as_designed():
    flagged, offered = _offer()
    redesigned = build_controller(SETTINGS, offered)
    run, _ = _servo(excite=False, redesigns=((flagged.end_s, offered),))
    assert _off_design(run, redesigned) < 0.6
    old, _ = _servo(excite=False)
    assert _off_design(old, build_controller(SETTINGS)) > 5.0
    # the switch itself is bumpless: no command after it beyond the settled loop's before it
    k = int(round(flagged.end_s * FS))
    settled = np.max(np.abs(run.command[k - 100 : k]))
    assert settled < 0.2 and np.max(np.abs(run.command[k : k + 5])) <= settled
