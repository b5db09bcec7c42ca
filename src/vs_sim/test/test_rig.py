"""The simulated rig: encoder eq. (2), camera timing, effects, frame delay, ground truth."""

from dataclasses import replace

import numpy as np
import pytest

from vs_model.effects import make_effect
from vs_model.errors import ModelError
from vs_model.modelfile import builtin
from vs_sim.rig import SimRig

K_I = 100.0


def model(fs=100.0, *effects):
    m = replace(builtin("paper", fs), interaction_gain=K_I)
    for e in effects:
        m = m.with_effect(e)
    return m


def drive(rig, u):
    frames = []
    for uk in u:
        frames.append(rig.advance())
        rig.respond(uk)
    return frames


def test_encoder_follows_eq2_and_exposure_mean_follows_eq1():
    m = model()
    u = np.random.default_rng(0).normal(size=50)
    frames = drive(SimRig(m), u)
    enc = np.array([f.encoder for f in frames])
    assert np.allclose(enc, m.motor().filter(u), atol=1e-12)
    mean = np.array([f.exposure_mean_pixel[0] for f in frames]) - SimRig(m).centre[0]
    assert np.allclose(mean, m.centroid().filter(u), atol=1e-9)


@pytest.mark.parametrize(
    "effect",
    [
        make_effect("delay", seconds=0.0023),
        make_effect("exposure", fraction=0.4),
        make_effect("compute_delay", seconds=0.0031),
        make_effect("motor_lag", tau=0.004),
        make_effect("motor_gain", factor=1.3),
    ],
)
def test_linear_effects_in_the_sim_match_the_model(effect):
    m = model(100.0, effect)
    u = np.random.default_rng(1).normal(size=40)
    frames = drive(SimRig(m), u)
    enc = np.array([f.encoder for f in frames])
    mean = np.array([f.exposure_mean_pixel[0] for f in frames]) - SimRig(m).centre[0]
    assert np.allclose(enc, m.motor().filter(u), atol=1e-9)
    # midpoint rule: exact on piecewise-linear motion, 2e-4 of the amplitude on a motor lag
    tol = 1e-3 if effect.name == "motor_lag" else 1e-5
    assert np.allclose(mean, m.centroid().filter(u), atol=tol * np.max(np.abs(mean)))


def test_frame_delay_delivers_older_images():
    from vs_tracker.centroid import CentroidTracker

    u = np.r_[np.ones(5) * 20.0, -np.ones(5) * 10.0, np.zeros(5)]
    late = [
        CentroidTracker().update(f.image).x
        for f in drive(SimRig(model(100.0, make_effect("frame_delay", frames=2))), u)
    ]
    now = [CentroidTracker().update(f.image).x for f in drive(SimRig(model()), u)]
    assert np.allclose(late[2:], now[:-2], atol=0.3)  # same motion, other read noise
    assert np.isnan(late[0]) and np.isnan(late[1])  # nothing exposed yet: dark frames


def test_dead_zone_and_saturation_shape_the_drive():
    m = model(100.0, make_effect("dead_zone", width=0.5), make_effect("saturation", limit=2.0))
    rig = SimRig(m)
    assert rig.drive(0.3) == 0.0 and rig.drive(1.5) == pytest.approx(1.0)
    assert rig.drive(10.0) == pytest.approx(2.0)  # dead zone, then saturation: listed order


def test_rolling_shutter_rows_expose_at_different_times():
    rs = make_effect("rolling_shutter", line_time=2e-5, row=127, rows=256)
    m = model(100.0, rs)
    rig = SimRig(m)
    rig.k = 100
    t, w = rig._exposure_instants(1.0, 4)
    assert t.shape == (256, 4) and w.sum() == pytest.approx(1.0)
    assert t[0, -1] - t[-1, -1] == pytest.approx(-255 * 2e-5)


def test_marker_leaving_the_image_and_bad_commands():
    rig = SimRig(model())
    rig.advance()
    rig.respond(1e4)  # 100 rad/s * 0.01 s * 100 px/rad: far out of the image
    frames = [rig.advance() for _ in range(3)]
    assert frames[-1].image.max() < 20 and frames[-1].true_pixel[0] > 1000
    from vs_model.errors import ModelError

    with pytest.raises(ModelError, match="finite"):
        rig.command(float("nan"), 0.1)


def test_same_seed_same_images():
    a = drive(SimRig(model(), seed=5), np.ones(5))
    b = drive(SimRig(model(), seed=5), np.ones(5))
    assert all(np.array_equal(x.image, y.image) for x, y in zip(a, b))


def test_board_watchdog_zeroes_a_drive_nobody_renews():
    # 100 frames/s, K_M = 1 rad/s per unit: a drive of 1 held from t = 0 moves the arm 1 rad/s;
    # the board's own watchdog (10 frame periods, 0.1 s) stops it at 0.1 rad
    m = model()
    rig = SimRig(m, board_watchdog=0.1)
    rig.advance()
    rig.command(1.0, 0.0)
    true = np.array([rig.advance().true_position for _ in range(30)])
    t = np.arange(1, 31) * m.period
    assert np.allclose(true, np.minimum(t, 0.1) * m.motor_velocity_gain, atol=1e-12)
    assert rig.board_stops == 1
    # renewed every frame, the drive is never cut; a zero drive is not a trip
    renewed = SimRig(m, board_watchdog=0.1)
    frames = drive(renewed, [1.0] * 29 + [0.0] * 20)
    assert renewed.board_stops == 0
    assert frames[29].true_position == pytest.approx(0.29, abs=1e-12)
    # without a board watchdog the drive is held for ever
    free = SimRig(m)
    free.advance()
    free.command(1.0, 0.0)
    assert [free.advance() for _ in range(30)][-1].true_position == pytest.approx(0.3)
    with pytest.raises(ModelError, match="board_watchdog"):
        SimRig(m, board_watchdog=-1.0)
