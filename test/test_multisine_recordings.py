"""Multisine identification recordings across packages: the excitation (vs_control), the
offline rig (vs_bringup), the analysis (vs_analysis)."""

from __future__ import annotations

import numpy as np
import pytest

from vs_analysis.frequency import AnalysisError
from vs_analysis.multisine import find_layout
from vs_bringup.offline import sim_model
from vs_control.identification import SteppedSine
from vs_sim.rig import RIG, rig_model


def test_a_stepped_sine_is_not_taken_for_a_multisine():
    """Its segments repeat at multiples of their periods, so some lag repeats over part of the
    record; but not over most of it, and each segment has one line."""
    plan = SteppedSine(100.0, tuple(np.round(np.linspace(0.01, 0.2, 20) * 100, 6)), (0.1,))
    with pytest.raises(AnalysisError):
        find_layout(plan.reference())


def test_the_offline_rig_and_the_sim_node_build_the_same_physics():
    from vs_model.modelfile import builtin

    offline = sim_model(100.0, ["delay:seconds=0.0013"])
    node = rig_model(builtin("paper", 100.0), ["delay:seconds=0.0013"])
    assert [repr(e) for e in offline.effects] == [repr(e) for e in node.effects]
    assert offline.interaction_gain == RIG.interaction_gain
