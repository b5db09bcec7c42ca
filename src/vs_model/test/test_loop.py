"""LoopModel: the paper's camera (Fig. 6), consistency of the two paths, effects moving the Bode."""

import numpy as np
import pytest

from vs_model.effects import make_effect
from vs_model.loop import LoopModel
from vs_model.modelfile import builtin

FIG6 = {100.0: np.arange(1, 21, dtype=float), 200.0: np.arange(2, 41, 2, dtype=float)}


@pytest.mark.parametrize("fs", [100.0, 200.0])
def test_fig6_camera_bode_is_the_averaging_filter(fs):
    g, p = builtin("paper", fs).camera().bode(FIG6[fs])
    assert np.allclose(g, 20 * np.log10(np.cos(np.pi * FIG6[fs] / fs)), atol=1e-9)
    assert np.allclose(p, -180 * FIG6[fs] / fs, atol=1e-9)


def test_attenuation_at_20hz_and_100fps_is_1_84_db_not_25():
    """Paper: 'a 20 Hz frequency would at least undertake a 25dB attenuation'. Eq. (1): 1.84 dB."""
    g, p = builtin("paper", 100.0).camera().bode([20.0])
    assert g[0] == pytest.approx(-1.8408, abs=1e-4)
    assert p[0] == pytest.approx(-36.0)
    # 25 dB is reached only at 48.2 Hz, near the Nyquist frequency.
    g48, _ = builtin("paper", 100.0).camera().bode([48.22])
    assert g48[0] == pytest.approx(-25.0, abs=0.1)


def test_no_camera_model_is_a_unit_gain():
    cam = builtin("paper-no-camera").camera()
    assert np.allclose(cam.num, [1.0]) and np.allclose(cam.den, [1.0])


@pytest.mark.parametrize(
    "extra", [[], ["motor_lag"], ["delay", "compute_delay"], ["motor_lag", "frame_delay"]]
)
def test_camera_times_motor_is_the_centroid_path(extra):
    m = builtin("paper", 200.0).with_loop_gain(0.7)
    for name in extra:
        m = m.with_effect(make_effect(name))
    f = np.linspace(1, 99, 40)
    lhs = m.camera().frequency_response(f) * m.motor().frequency_response(f) * m.interaction_gain
    assert np.allclose(lhs, m.centroid().frequency_response(f), rtol=1e-7)


def test_effects_move_the_camera_bode_the_physical_way():
    base = builtin("paper", 100.0)
    f = np.array([5.0, 10.0, 20.0])
    g0, p0 = base.camera().bode(f)
    # a transport delay of d adds about -360 f d of phase at low frequency
    _, pd = base.with_effect(make_effect("delay", seconds=0.002)).camera().bode(f)
    assert pd[0] - p0[0] == pytest.approx(-360 * 5 * 0.002, rel=0.01)
    # a shorter exposure averages less: less attenuation and less lag
    gs, ps = base.with_effect(make_effect("exposure", fraction=0.5)).camera().bode(f)
    assert np.all(gs > g0) and np.all(ps > p0)
    # a frame of latency is exactly -360 f T more phase, same gain
    gf, pf = base.with_effect(make_effect("frame_delay", frames=1)).camera().bode(f)
    assert np.allclose(gf, g0) and np.allclose(pf - p0, -360 * f / 100)


def test_loop_gain_is_t_km_ki():
    m = builtin("paper", 500.0).with_loop_gain(2.5)
    assert m.loop_gain == pytest.approx(2.5)
    assert np.allclose(m.plant().num, [0.0, 1.25, 1.25])
    m2 = m.with_effect(make_effect("motor_gain", factor=2.0))
    assert m2.loop_gain == pytest.approx(5.0)


def test_eq1_needs_piecewise_linear_motion_a_true_sinusoid_gives_sinc():
    """Averaging a continuous sinusoid over the frame gives sinc(pi f / fs), not cos(pi f / fs).

    Eq. (1) is exact for the paper's experiment because a ZOH-driven integrator moves linearly
    between samples; a target moving on its own (a heart) is seen through sinc instead.
    """
    fs, f = 100.0, 20.0
    t = np.linspace(0.0, 1.0 / fs, 20001)
    # mean of sin(2 pi f t) over the frame, relative to its value at the end of the frame
    window = np.exp(2j * np.pi * f * (t - t[-1]))
    h = np.trapezoid(window, t) * fs
    assert 20 * np.log10(abs(h)) == pytest.approx(20 * np.log10(np.sinc(f / fs)), abs=1e-6)
    assert 20 * np.log10(abs(h)) == pytest.approx(-0.58, abs=0.01)
    g, _ = builtin("paper", fs).camera().bode([f])
    assert g[0] == pytest.approx(-1.84, abs=0.01)


def test_the_camera_path_depends_on_the_motion_within_the_frame():
    """The camera path (encoder -> centroid) is not a function of the encoder samples alone:
    the exposure integrates the motion between them, which the motor model decides. A 3 ms
    motor lag at 100 frames/s makes it depart from the linear-interpolation average
    (1 + z^-1) / 2 by 1.10 dB and -2.3 deg at 20 Hz, far above the measurement's resolution: so
    a camera-path fit that interpolated the measured encoder would be wrong wherever the motor
    is not a pure integrator, and a motor-path misfit reaches the camera path (README,
    "Diagnosis: what is open")."""
    from vs_model.effects import parse_effect

    m = builtin("paper", 100.0).with_effect(parse_effect("motor_lag:tau=0.003"))
    z = np.exp(-2j * np.pi * 20.0 / 100.0)
    r = complex(m.camera().frequency_response([20.0])[0]) / ((1 + z) / 2)
    assert 20 * np.log10(abs(r)) == pytest.approx(1.101, abs=0.005)
    assert np.degrees(np.angle(r)) == pytest.approx(-2.33, abs=0.02)
    nominal = builtin("paper", 100.0).camera().frequency_response([20.0])[0]
    assert complex(nominal) == pytest.approx(
        (1 + z) / 2, abs=1e-12
    )  # an integrator's motion is linear


def test_static_maps_and_row_lags_compose_in_the_order_listed():
    """Command maps chain (a dead zone, then saturation of what is left), encoder maps chain,
    image maps chain (each seeing the position the image so far shows), row lags add; a model
    with none passes everything through."""
    from vs_model.effects import make_effect

    base = LoopModel(100.0, 1.0, 100.0)
    u = np.array([-2.0, -0.02, 0.5, 3.0])
    m = base.with_effect(make_effect("dead_zone", width=0.1)).with_effect(
        make_effect("saturation", limit=1.0)
    )
    assert m.has_maps("map_command") and not m.has_maps("map_image", "row_lag")
    assert m.map_command(u) == pytest.approx([-1.0, 0.0, 0.4, 1.0])
    assert base.map_command(u) is u and base.map_encoder(u) is u
    q = 2 * np.pi / 2000
    enc = base.with_effect(make_effect("encoder_quantization", counts=2000))
    assert enc.map_encoder(np.array([0.4 * q, 0.6 * q])) == pytest.approx([0.0, q])
    p = np.array([-0.2, 0.0, 0.3])
    x, y = base.image_position(p)
    assert x == pytest.approx(100.0 * p) and not y.any()
    proj = base.with_effect(make_effect("projection", radius=80.0))
    x, y = proj.image_position(p)
    assert x == pytest.approx(80.0 * np.sin(p)) and y == pytest.approx(80.0 * (1 - np.cos(p)))
    rs = base.with_effect(make_effect("rolling_shutter", line_time=1e-5, row=100, rows=200))
    assert rs.row_lag(np.array([0.0, 199.0])) == pytest.approx([199e-5, 0.0])
    assert rs.frame_exposure_window() == base.frame_exposure_window()
    assert rs.exposure_window().end_lag == pytest.approx(99e-5)  # at the marker's row
    assert not base.row_lag(np.array([0.0, 5.0])).any()
