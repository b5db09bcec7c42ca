"""The preliminary K_M, K_I procedure on the simulated rig's images."""

from dataclasses import replace

import numpy as np
import pytest

from vs_control.calibration import calibration_commands, estimate
from vs_model.errors import ModelError
from vs_model.modelfile import builtin
from vs_sim.rig import SimRig
from vs_tracker.centroid import CentroidTracker


def test_recovers_km_and_ki_from_tracked_images():
    model = replace(builtin("paper", 100.0), motor_velocity_gain=2.5, interaction_gain=80.0)
    rig, tracker = SimRig(model, seed=3), CentroidTracker()
    u = np.r_[calibration_commands(15, 4.0), 0.0]
    enc, cen = [], []
    for uk in u:
        f = rig.advance()
        enc.append(f.encoder)
        cen.append(tracker.update(f.image).x)
        rig.respond(uk)
    cal = estimate(u, np.array(enc), np.array(cen), 100.0)
    assert cal.motor_velocity_gain == pytest.approx(2.5, rel=1e-9)
    assert cal.interaction_gain == pytest.approx(80.0, rel=2e-3)
    assert cal.image_rms < 0.1


def test_bad_calibration_data():
    with pytest.raises(ModelError, match="same length"):
        estimate(np.ones(10), np.ones(9), np.ones(10), 100.0)
    with pytest.raises(ModelError, match="no motion"):
        estimate(np.zeros(10), np.zeros(10), np.zeros(10), 100.0)
    with pytest.raises(ModelError, match="not seen moving"):
        estimate(np.ones(10), np.arange(10.0), np.full(10, np.nan), 100.0)
