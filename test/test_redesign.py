"""Closing the loop on the model, deliberately (issue 25; vs_experiments.model_health): the
monitor flags the exposure halving on a servo run and offers the improved model; a servo
redesigned on that model and switched to bumplessly settles its next step as its design
predicts, while the law designed for the whole-frame exposure does not. Offline rig, 200
frames/s, the deadbeat (step) for a one-frame actuation delay (5 ms), 30 px steps.

Measured: the window 6 to 9 s is the first that does not fit; it and the two after it may
hold the physics before the change and are flagged, not diagnosed; the first after it, 9 to
12 s, offers exposure fraction 0.476. The law redesigned on it follows its design's response
to the step at 14 s within 0.44 px (0.09 px on the exact model: the rest is the 5 % error of
the fraction); the law designed for the whole-frame exposure is 7.5 px off its own."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from vs_experiments import model_health as mh


@functools.cache
def _case() -> mh.ModelHealthCase:
    return mh.exposure_halving()


def test_the_offered_model_names_the_halved_exposure():
    case = _case()
    assert mh.CHANGE_S < case.named.start_s and case.named.end_s <= mh.CHANGE_S + 6.0
    assert case.named.effect == "exposure"
    assert case.offered.effect("exposure")["fraction"] == pytest.approx(0.5, rel=0.1)
    assert case.offered.interaction_gain == pytest.approx(100.0, rel=0.01)  # the rig's K_I


def test_a_law_redesigned_on_the_offer_settles_as_designed():
    case = _case()
    assert case.redesigned_off_design < 0.6
    assert case.kept_off_design > 5.0
    # the switch itself is bumpless: no command after it beyond the settled loop's before it
    k = int(round(case.named.end_s * mh.FS))
    u = case.redesigned.command
    settled = np.max(np.abs(u[k - 100 : k]))
    assert settled < 0.5 and np.max(np.abs(u[k : k + 5])) <= settled
