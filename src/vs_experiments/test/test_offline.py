"""vs_experiments.offline: the ROS-free identification writes the graph's topics to a bag."""

from __future__ import annotations

import numpy as np
import pytest

from vs_bags.reader import read_series
from vs_control.excitation import servo_excitation
from vs_control.identification import SteppedSine
from vs_control.servo import ServoSettings, build_controller
from vs_experiments.offline import (
    SERVO_TOPICS,
    TOPICS,
    sim_model,
    simulate_ident,
    simulate_servo,
    write_bag,
    write_servo_bag,
)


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


def test_the_physics_switches_mid_run_and_the_motion_goes_on():
    # the camera's exposure halves at 0.5 s: from that frame on the image integrates half the
    # motion of the frame, while the arm moves on from where it was
    fs = 200.0
    s = ServoSettings(frame_rate=fs, reference="step")
    before, after = sim_model(fs), sim_model(fs, ["exposure:fraction=0.5"])
    same = simulate_servo(before, s, [0.1, 10.0], 1.0)
    run = simulate_servo(before, s, [0.1, 10.0], 1.0, switches=((0.5, after),))
    k = int(0.5 * fs)
    np.testing.assert_array_equal(run.centroid[:k], same.centroid[:k])
    # the motion up to frame k's instant is the old physics' (no jump), its image the new one's
    np.testing.assert_array_equal(run.position[: k + 1], same.position[: k + 1])
    assert run.centroid[k] != same.centroid[k]
    assert abs(run.centroid[-1] - run.reference[-1]) < 0.1  # the loop holds on
    with pytest.raises(ValueError, match="order"):
        simulate_servo(
            before, s, [], 0.1, switches=((0.05, sim_model(fs, ["motor_lag:tau=0.003"])),)
        )


def test_a_servo_run_with_its_excitation_round_trips_through_the_bag(tmp_path):
    fs = 200.0
    s = ServoSettings(frame_rate=fs, reference="step")
    excite = servo_excitation(build_controller(s), fs)
    run = simulate_servo(sim_model(fs), s, [], 2.0, excitation=excite)
    np.testing.assert_array_equal(run.excitation, excite.series(run.stamp.size))
    np.testing.assert_allclose(run.reference - run.reference[0], run.excitation - run.excitation[0])
    write_servo_bag(run, tmp_path / "servo")
    fields = {"reference": "point.x", "encoder": "position[0]", "command": "velocity[0]"}
    fields["centroid"] = "point.x"
    data = read_series(tmp_path / "servo", {SERVO_TOPICS[r][0]: f for r, f in fields.items()})
    for role in fields:
        np.testing.assert_allclose(
            data[SERVO_TOPICS[role][0]].value, getattr(run, role), atol=1e-12
        )
    assert 1.1 < np.std(run.centroid) < 1.5  # the loop follows the 1.32 px rms excitation
