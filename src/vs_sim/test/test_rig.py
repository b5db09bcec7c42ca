"""The simulated rig: encoder eq. (2), camera timing, effects, frame delay, ground truth."""

from dataclasses import replace

import numpy as np
import pytest

from vs_model.effects import make_effect
from vs_model.errors import ModelError
from vs_model.modelfile import builtin
from vs_sim.render import SensorConfig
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


def timed_events(fs, n, seed):
    """Commands at instants of their own (realtime arrivals), a silence for the board watchdog."""
    rng = np.random.default_rng(seed)
    times = (np.arange(n) + rng.uniform(0.1, 0.9, n)) / fs
    u = rng.normal(scale=20.0, size=n)
    keep = (times < 0.4 * n / fs) | (times > 0.7 * n / fs)  # no command for 30 % of the run
    return list(zip(times[keep], u[keep]))


def run_timed(rig, events, produce):
    """Produce the given frames, feeding each command before the frame that passes its time."""
    events, frames = list(events), []
    for k in produce:
        while events and events[0][0] <= k * rig.period:
            rig.command(events[0][1], events[0][0])
            events.pop(0)
        frames.append(rig.advance(None if k == rig.k + 1 else k))
    return frames


@pytest.mark.parametrize(
    "effects",
    [
        (),
        (make_effect("motor_lag", tau=0.004), make_effect("compute_delay", seconds=0.0007)),
        (make_effect("exposure", fraction=0.5), make_effect("delay", seconds=0.0013)),
        (make_effect("projection", radius=100.0), make_effect("encoder_quantization", counts=2000)),
    ],
)
def test_skipped_frames_leave_the_produced_ones_unchanged(effects):
    m = model(500.0, *effects)
    events = timed_events(500.0, 120, seed=3)
    every = run_timed(SimRig(m, board_watchdog=0.01), events, range(120))
    produce = [k for k in range(120) if k % 7 not in (2, 3) and k % 11 != 5]
    rig = SimRig(m, board_watchdog=0.01)
    some = run_timed(rig, events, produce)
    assert rig.skipped == 120 - len(produce) and rig.k == produce[-1]
    assert [f.index for f in some] == produce
    same = [every[k] for k in produce]
    for name in ("stamp", "encoder", "true_position", "true_pixel", "exposure_mean_pixel"):
        assert np.allclose(
            [getattr(f, name) for f in some], [getattr(f, name) for f in same], rtol=0, atol=1e-12
        ), name
    assert rig.board_stops >= 1  # the watchdog ran while frames were skipped


def test_frame_delay_with_skipped_frames_delivers_blank_frames():
    quiet = SensorConfig(background=0.0, read_noise=0.0)
    u = np.r_[np.ones(6) * 5.0, -np.ones(6) * 3.0]
    now = drive(SimRig(model(), quiet), u)  # every frame, no frame delay
    rig = SimRig(model(100.0, make_effect("frame_delay", frames=2)), quiet)
    produce = [0, 1, 2, 3, 5, 6, 7, 10, 11]
    late = {}
    for k in produce:
        late[k] = rig.advance(k)
        # the command of each frame, as if responded at its own instant
        for j in range(k, (produce + [12])[produce.index(k) + 1]):
            rig.command(u[j], j * rig.period)
    assert rig.skipped == 3
    for k, f in late.items():
        if k - 2 in late:  # delivered: the image exposed two frames earlier
            assert np.array_equal(f.image, now[k - 2].image) and f.image.max() > 50
        else:  # before the first frame, or exposed at a skipped frame: dark
            assert f.image.max() == 0
        assert f.exposure_mean_pixel == pytest.approx(now[k].exposure_mean_pixel, abs=1e-9)


def test_an_index_not_after_the_last_frame_is_refused():
    rig = SimRig(model())
    rig.advance()
    assert rig.advance(3).index == 3 and rig.skipped == 2
    for bad in (3, 1):
        with pytest.raises(ModelError, match="frame index"):
            rig.advance(bad)
    assert rig.advance().index == 4


def centroid(img):
    w = img.astype(float)
    ys, xs = np.indices(img.shape)
    return (w * xs).sum() / w.sum(), (w * ys).sum() / w.sum()


def test_the_closed_form_image_of_the_integrator_matches_the_instants():
    # a command taking effect inside the exposure: two pieces of straight motion
    m = model(100.0, make_effect("compute_delay", seconds=0.004))
    bright = SensorConfig(background=0.0, read_noise=0.0, spot_peak=1000.0)
    u = [10.0, -15.0, 20.0, 5.0, 0.0, -8.0]  # up to 20 px per frame
    exact, general = SimRig(m, bright), SimRig(m, bright)
    assert exact._linear_path
    general._linear_path = False  # the instants, as for a curved motion
    for a, b in zip(drive(exact, u), drive(general, u)):
        diff = a.image.astype(int) - b.image.astype(int)
        # the midpoint rule is within 0.03 DN of the closed form: a few pixels round the other way
        assert np.abs(diff).max() <= 1 and np.count_nonzero(diff) <= 0.1 * np.count_nonzero(a.image)
        assert centroid(a.image) == pytest.approx(centroid(b.image), abs=0.01)
        assert a.exposure_mean_pixel == pytest.approx(b.exposure_mean_pixel, abs=1e-9)
        assert (a.encoder, a.true_position, a.true_pixel) == (
            b.encoder,
            b.true_position,
            b.true_pixel,
        )


def test_a_user_effect_mapping_the_image_is_rendered():
    """Any effect overriding map_image is the sim's geometry, not only `projection`: a user's
    pinhole view of a marker sliding on a plane (image = K_I tan p) puts it at that pixel."""
    from vs_model.effects import Effect

    class Pinhole(Effect):
        name = "test_pinhole"
        path = "camera"
        linear = False

        def map_image(self, position: np.ndarray, interaction_gain: float) -> np.ndarray:
            return interaction_gain * np.tan(np.asarray(position, dtype=float))

    rig = SimRig(model(100.0, Pinhole()))
    x, _ = rig.to_pixels(np.array([0.0, 0.1, -0.2]))
    assert x - rig.centre[0] == pytest.approx(K_I * np.array([0.0, 0.100335, -0.202710]), 1e-5)


def test_the_rigs_physics_is_built_in_one_place():
    """The sim node and the offline rig: the model, the rig's 2000-count encoder unless the
    model has one, then each effect added or replacing the one of its name (the sim node's
    `effects` used to replace the encoder, so the README's two 'same experiment' commands
    differed)."""
    from vs_model.modelfile import builtin
    from vs_sim.rig import RIG, rig_model

    base = builtin("paper", 100.0)
    names = lambda m: {e.name: repr(e) for e in m.effects}  # noqa: E731
    with_delay = rig_model(base, ["delay:seconds=0.0013"])
    assert names(with_delay) == {
        "exposure": "ExposureAveraging(fraction=1)",
        "encoder_quantization": f"EncoderQuantization(counts={RIG.encoder_counts})",
        "delay": "TransportDelay(seconds=0.0013)",
    }
    assert set(names(rig_model(base, ["delay:seconds=0.0013"], encoder_counts=0))) == {
        "exposure",
        "delay",
    }
    coarse = rig_model(base, ["encoder_quantization:counts=200"])
    assert names(coarse)["encoder_quantization"] == "EncoderQuantization(counts=200)"
    own = base.with_effect(make_effect("encoder_quantization", counts=500))
    assert names(rig_model(own))["encoder_quantization"] == "EncoderQuantization(counts=500)"


def test_a_rig_switched_mid_run_exposes_the_next_frame_with_the_new_physics():
    """Under a constant drive the exposure mean lags the sampling instant by half the
    exposure: T/2 with the whole frame, T/4 once the exposure halves at the switch, while the
    arm moves on from where it was (no jump)."""
    fs, u = 100.0, 0.5
    rig = SimRig(model(fs))
    rig.command(u, 0.0)  # held from frame 0 on
    for _ in range(5):
        rig.advance()
    rig = rig.switched(model(fs, make_effect("exposure", fraction=0.5)))
    frame = rig.advance()
    v = K_I * rig.model.motor_velocity_gain * u  # px/s
    lag = frame.true_pixel[0] - frame.exposure_mean_pixel[0]
    assert lag == pytest.approx(v / fs / 4, rel=1e-9)
    assert frame.true_position == pytest.approx(5 * rig.model.motor_velocity_gain * u / fs)
    with pytest.raises(ModelError, match="order"):
        rig.switched(model(fs, make_effect("motor_lag", tau=0.003)))
    with pytest.raises(ModelError, match="frame rate"):
        rig.switched(model(200.0))
