"""The preliminary K_M, K_I procedure on the simulated rig's images."""

from dataclasses import replace

import numpy as np
import pytest

from vs_control.calibration import calibration_commands, estimate
from vs_model.effects import ComputeDelay
from vs_model.errors import ModelError
from vs_model.modelfile import builtin
from vs_sim.rig import SimRig
from vs_tracker.centroid import CentroidTracker


def moves(model, u):
    """The simulated rig driven by `u`: encoder readings and tracked centroids, per frame."""
    rig, tracker = SimRig(model, seed=3), CentroidTracker()
    enc, cen = [], []
    for uk in u:
        f = rig.advance()
        enc.append(f.encoder)
        cen.append(tracker.update(f.image).x)
        rig.respond(uk)
    return np.array(enc), np.array(cen)


def test_recovers_km_and_ki_from_tracked_images():
    model = replace(builtin("paper", 100.0), motor_velocity_gain=2.5, interaction_gain=80.0)
    u = np.r_[calibration_commands(15, 4.0), 0.0]
    enc, cen = moves(model, u)
    cal = estimate(u, enc, cen, 100.0)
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


@pytest.mark.parametrize("delay", [0.0, 0.002, 0.006, 0.01, 0.02, 0.035])
def test_km_is_unbiased_by_the_actuation_delay_and_the_delay_is_measured(delay):
    """Commands taking effect `delay` after their sample (a live graph's actuation delay, 0 to
    3.5 frames at 100 frames/s): K_M within 1e-6 and the delay within 1 us. Eq. (2) fitted at
    lag 0 alone gives K_M (1 - delay fs / frames) instead: 0.949 at 6 ms with 20-frame moves,
    the integrator's live figure, and 0.90 at 20 ms."""
    model = replace(builtin("paper", 100.0), motor_velocity_gain=1.0, interaction_gain=100.0)
    if delay > 0:
        model = model.with_effect(ComputeDelay(seconds=delay))
    u = np.r_[calibration_commands(20, 5.0), 0.0, 0.0, 0.0, 0.0]
    enc, cen = moves(model, u)
    cal = estimate(u, enc, cen, 100.0)
    assert cal.motor_velocity_gain == pytest.approx(1.0, abs=1e-6)
    assert cal.actuation_delay == pytest.approx(delay, abs=1e-6)
    assert cal.interaction_gain == pytest.approx(100.0, rel=5e-3)
    lag0 = estimate(u, enc, cen, 100.0, lags=0)
    assert lag0.motor_velocity_gain == pytest.approx(1.0 - delay * 100.0 / 20.0, abs=2e-3)
