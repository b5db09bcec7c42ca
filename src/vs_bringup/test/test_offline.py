"""vs_bringup.offline: the ROS-free identification writes the graph's topics to a bag."""

from __future__ import annotations

import numpy as np

from vs_analysis.bag import read_series
from vs_bringup.offline import TOPICS, sim_model, simulate_ident, write_bag
from vs_control.identification import SteppedSine


def test_run_round_trips_through_the_bag(tmp_path):
    run = simulate_ident(sim_model(100.0), SteppedSine(100.0, (5.0,), (0.1,), 1.0, 2.0))
    write_bag(run, tmp_path / "bag")
    fields = {
        "encoder": "position[0]",
        "centroid": "point.x",
        "command": "velocity[0]",
        "reference": "position[0]",
    }
    data = read_series(tmp_path / "bag", {TOPICS[r][0]: f for r, f in fields.items()})
    for role in fields:
        s = data[TOPICS[role][0]]
        assert len(s) == run.stamp.size
        np.testing.assert_allclose(s.value, getattr(run, role), rtol=0, atol=1e-12)
        np.testing.assert_allclose(s.stamp - 1000.0, run.stamp, atol=1e-9)
    # the encoder loop followed the reference: the camera saw K_I = 100 px/rad of motion
    assert 0.05 < np.ptp(run.encoder) / 2 < 0.11
    assert 90 < np.ptp(run.centroid) / np.ptp(run.encoder) < 110
