"""Fig. 6 from images alone: the sim renders blurred frames, the tracker measures them, and the
averaging filter emerges (cross-package: vs_sim, vs_tracker, vs_control, vs_analysis)."""

from dataclasses import replace

import numpy as np
import pytest

from vs_control.identification import SteppedSine, encoder_loop_gain
from vs_model.effects import make_effect
from vs_model.modelfile import builtin
from vs_model.sine import phasor, ratio_db_deg
from vs_sim.rig import SimRig
from vs_tracker.centroid import CentroidTracker

K_I = 100.0  # pixels per rad: a marker about 100 px from the axis


def identify(model, amplitude=0.2):
    """Closed-loop stepped sines on the encoder (Fig. 5); camera gain (dB) and phase (deg)."""
    rig, tracker = SimRig(model, seed=1), CentroidTracker()
    plan = SteppedSine.default(model.frame_rate, amplitudes=(amplitude,))
    r = plan.reference()
    kp = encoder_loop_gain(model.period * model.motor_parameters().velocity_gain)
    enc, cx = np.zeros(r.size), np.zeros(r.size)
    for k in range(r.size):
        frame = rig.advance()
        enc[k], cx[k] = frame.encoder, tracker.update(frame.image).x
        rig.respond(kp * (r[k] - frame.encoder))
    rows = []
    for s in plan.segments():
        sl = slice(s.measure_start, s.stop)
        pe = phasor(enc[sl] * K_I, s.frequency, model.frame_rate, s.measure_start)
        pc = phasor(cx[sl] - rig.centre[0], s.frequency, model.frame_rate, s.measure_start)
        rows.append((s.frequency, *ratio_db_deg(pc, pe)))
    return np.array(rows)


def rig_model(fs, *effects):
    m = replace(builtin("paper", fs), interaction_gain=K_I)
    for e in effects:
        m = m.with_effect(e)
    return m


@pytest.mark.parametrize("fs", [100.0, 200.0])
def test_averaging_filter_emerges_from_tracked_images(fs):
    res = identify(rig_model(fs, make_effect("encoder_quantization", counts=2000)))
    f = res[:, 0]
    assert f[0] == pytest.approx(0.01 * fs) and f[-1] == pytest.approx(0.2 * fs)
    assert np.allclose(res[:, 1], 20 * np.log10(np.cos(np.pi * f / fs)), atol=0.2)  # eq. (1)
    assert np.allclose(res[:, 2], -180 * f / fs, atol=1.0)


@pytest.mark.parametrize(
    "effect", [make_effect("delay", seconds=0.002), make_effect("exposure", fraction=0.5)]
)
def test_camera_effects_move_the_measurement_as_the_model_predicts(effect):
    model = rig_model(100.0, effect)
    res = identify(model)
    g, p = model.camera().bode(res[:, 0])
    assert np.allclose(res[:, 1], g, atol=0.2) and np.allclose(res[:, 2], p, atol=1.0)
    g0, p0 = rig_model(100.0).camera().bode(res[:, 0])
    assert np.max(np.abs(res[:, 2] - p0)) > 5.0  # the nominal model no longer fits the phase


def test_frame_delay_delivers_older_images():
    """A frame delay in the sim: the tracker measures the same motion two frames later."""

    u = np.r_[np.ones(5) * 20.0, -np.ones(5) * 10.0, np.zeros(5)]

    def centroids(model) -> list[float]:
        rig, out = SimRig(model), []
        for uk in u:
            out.append(CentroidTracker().update(rig.advance().image).x)
            rig.respond(uk)
        return out

    late = centroids(rig_model(100.0).with_effect(make_effect("frame_delay", frames=2)))
    now = centroids(rig_model(100.0))
    assert np.allclose(late[2:], now[:-2], atol=0.3)  # same motion, other read noise
    assert np.isnan(late[0]) and np.isnan(late[1])  # nothing exposed yet: dark frames
