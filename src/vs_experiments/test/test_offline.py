"""vs_experiments.offline: the ROS-free identification writes the graph's topics to a bag."""

from __future__ import annotations

import numpy as np

from vs_bags.reader import read_series
from vs_control.identification import SteppedSine
from vs_control.servo import ServoSettings
from vs_experiments.offline import TOPICS, sim_model, simulate_ident, simulate_servo, write_bag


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


def test_rst_with_a_thresholded_integrator_holds_still_then_settles_within_the_threshold():
    # Fig. 12's RST (500 frames/s, integrator) with the paper's threshold of section IV.C.1,
    # on the rotational rig (dead zone 0.05): it used to kick the arm 85 px at start-up
    rig = sim_model(500.0, ["encoder_quantization:counts=2000", "dead_zone:width=0.05"])
    s = ServoSettings(kind="rst", frame_rate=500.0, integrator=True, threshold=0.5)
    run = simulate_servo(rig, s, [0.2, 10.0, 0.7, 0.0], 1.2)
    e = run.reference - run.centroid
    assert run.command[0] == 0.0 or abs(run.command[0]) < 1e-9
    assert np.max(np.abs(e[:100])) < 0.2  # at rest before the first step (0.2 s)
    # settled on each step, with the little steady error the paper explains by the threshold
    for end in (0.69, 1.19):
        tail = np.abs(e[int((end - 0.1) * 500) : int(end * 500)])
        assert np.max(tail) < 0.5, (end, np.max(tail))
