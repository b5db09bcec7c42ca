"""Section II and III-C: the camera as an averaging filter (eq. 1, Fig. 1 and 2), its attenuation
and phase, and the stated ~1 ms delay."""

from __future__ import annotations

import math

import numpy as np

from vs_model.effects import TransportDelay
from vs_model.loop import LoopModel
from vs_model.modelfile import builtin
from vs_sim.render import Sensor, SensorConfig
from vs_sim.rig import SimRig
from vs_tracker.centroid import CentroidTracker

from ..offline import sim_model
from .claim import Claim
from .rigs import STATED_DELAY

# centroid_2d: a marker crossing (x, y) px during one exposure, along a line or a quarter arc
PATH_FROM, PATH_TO = (100.3, 110.7), (118.0, 120.1)  # 20.0 px apart
ARC_RADIUS = 20.0  # px
# attenuation_speed: (frequency Hz, amplitude px) at 100 frames/s, two pairs of equal peak speed
SINES = ((5.0, 8.0), (20.0, 2.0), (20.0, 20.0), (5.0, 80.0))
SINE_PERIODS = 20


def eq1() -> Claim:
    """Eq. (1) from the exposure integral."""
    cam = builtin("paper", 100.0).camera()
    return Claim(
        "eq1",
        "The camera is the averaging filter S(z) = (1 + z^-1)/2 (exposure over the frame).",
        "(1 + z^-1)/2",
        f"camera() from the exposure integral: num {np.round(cam.num, 12).tolist()}, "
        f"den {np.round(cam.den, 12).tolist()}",
        np.allclose(cam.num, [0.5, 0.5]) and np.allclose(cam.den, [1.0]),
        "derived exactly (vs_model.discretize) for motion that is linear within a frame: "
        "piecewise-constant velocity commands. A true sinusoid gives sinc(f T) instead "
        "(-0.58 dB at 20 Hz, 100 frames/s, not -1.84 dB): eq. (1) is exact for the ZOH "
        "loop, an approximation for smooth motion",
    )


def exposed_centroid(xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """The tracked centroid (px) of one noise-free frame exposed while the marker visited
    (xs, ys) at equal intervals."""
    image = Sensor(SensorConfig(read_noise=0.0)).render(xs, ys)
    c = CentroidTracker().update(image)
    return np.array([c.x, c.y])


def centroid_2d() -> Claim:
    """Fig. 2: the centroid of a marker moving along a line during the exposure."""
    t = (np.arange(400) + 0.5) / 400  # the exposure's instants
    a, b = np.array(PATH_FROM), np.array(PATH_TO)
    mid = (a + b) / 2.0
    line = np.linalg.norm(exposed_centroid(*(a[:, None] + np.outer(b - a, t))) - mid)
    accel = np.linalg.norm(exposed_centroid(*(a[:, None] + np.outer(b - a, t**2))) - mid)
    th = np.pi / 2 * t  # a quarter arc from (cx + R, cy) to (cx, cy + R)
    centre = a - [ARC_RADIUS, 0.0]
    arc_pts = centre[:, None] + ARC_RADIUS * np.array([np.cos(th), np.sin(th)])
    chord_mid = centre + ARC_RADIUS / 2.0
    arc = np.linalg.norm(exposed_centroid(*arc_pts) - chord_mid)
    arc_mean = np.linalg.norm(exposed_centroid(*arc_pts) - arc_pts.mean(axis=1))
    length = np.linalg.norm(b - a)
    return Claim(
        "centroid_2d",
        "In 2D, for motion along a line during the exposure, the extracted feature is the "
        "midpoint p'[k+1] = (p[k] + p[k+1])/2 (Fig. 2).",
        "midpoint of the two positions",
        f"rendered marker (2 px sigma, noise-free sensor) tracked after one exposure over a "
        f"{length:.1f} px diagonal line at constant speed: {line:.3f} px from the midpoint; "
        f"the same line from rest at constant acceleration: {accel:.2f} px; a quarter arc of "
        f"radius {ARC_RADIUS:g} px: {arc:.2f} px from its chord's midpoint, {arc_mean:.3f} px "
        "from the arc's mean position",
        bool(line < 0.1 and accel > 1.0 and arc > 1.0),
        "the centroid of the blurred marker is the time mean of its positions over the "
        "exposure: the midpoint for a line at constant speed (what remains is the pixel "
        "grid's and the threshold's bias); a curved path or a changing speed moves it off "
        "the midpoint, so eq. (1) also needs the speed constant within the frame (a ZOH "
        "velocity command gives both)",
        {"path": f"{length:.1f} px in one exposure", "marker": "2 px sigma, no read noise"},
    )


def att20() -> Claim:
    """Eq. (1)'s attenuation at 20 Hz, 100 frames/s."""
    g20 = float(builtin("paper", 100.0).camera().bode([20.0])[0][0])
    f25 = 100.0 / math.pi * math.acos(10 ** (-25 / 20))
    return Claim(
        "att20",
        "At 100 frames/s a 20 Hz component is attenuated by at least 25 dB.",
        ">= 25 dB",
        f"{-g20:.2f} dB",
        -g20 >= 25.0,
        f"|S| = |cos(pi f T)| = cos(0.2 pi) = 0.809, i.e. {g20:.2f} dB; 25 dB needs "
        f"f = {f25:.1f} Hz (0.48 fs), next to Nyquist",
    )


def tracked_sine(f: float, amplitude: float, fs: float = 100.0) -> float:
    """The gain (dB) from the marker's position to its tracked centroid for a sampled sine of
    f Hz and `amplitude` px, driven by ZOH velocity commands on the rig (no encoder)."""
    model = sim_model(fs).without_effect("encoder_quantization")
    rig, tracker = SimRig(model), CentroidTracker()
    n = int(round(SINE_PERIODS * fs / f)) + 1
    x = amplitude / model.interaction_gain * np.sin(2 * np.pi * f * np.arange(n + 1) / fs)
    c, pos = np.empty(n), np.empty(n)
    for k in range(n):
        frame = rig.advance()
        c[k], pos[k] = tracker.update(frame.image).x, frame.true_position
        rig.respond((x[k + 1] - x[k]) * fs / model.motor_velocity_gain)
    t = np.arange(1, n) / fs
    basis = np.column_stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t), np.ones(t.size)])
    hc = np.linalg.lstsq(basis, c[1:], rcond=None)[0]
    hx = np.linalg.lstsq(basis, pos[1:] * model.interaction_gain, rcond=None)[0]
    return float(20 * np.log10(np.hypot(*hc[:2]) / np.hypot(*hx[:2])))


def attenuation_speed() -> Claim:
    """The camera's attenuation against the marker's speed and frequency."""
    cam = builtin("paper", 100.0).camera()
    rows = [(f, a, 2 * np.pi * f * a, tracked_sine(f, a)) for f, a in SINES]
    eq1 = {f: float(cam.bode([f])[0][0]) for f, _ in SINES}
    return Claim(
        "attenuation_speed",
        "The exposure time attenuates the camera's response when the object in the image is "
        "moving fast.",
        "an attenuation for fast motion",
        "tracked centroid over true position at 100 frames/s: "
        + "; ".join(f"{f:g} Hz, {a:g} px (peak {v:.0f} px/s): {g:.2f} dB" for f, a, v, g in rows)
        + "; eq. (1): "
        + ", ".join(f"{g:.2f} dB at {f:g} Hz" for f, g in eq1.items()),
        False,
        "the attenuation is |cos(pi f T)|, a function of the frequency alone: at the same peak "
        "speed the 20 Hz sine loses 1.8 dB and the 5 Hz one 0.1 dB, and ten times the speed at "
        "one frequency changes nothing (eq. 1 is linear). 'Moving fast' holds only as "
        "'moving at a high frequency'",
        {"amplitudes": ", ".join(f"{a:g} px at {f:g} Hz" for f, a in SINES)},
    )


def half_frame_delay() -> Claim:
    """A half-frame delay against S(z): same phase, and on ZOH motion the same gain."""
    cam100 = builtin("paper", 100.0)
    half = LoopModel(100.0, effects=(TransportDelay(seconds=0.005),), name="half-frame delay")
    (g_s,), (p_s,) = cam100.camera().bode([20.0])
    (g_d,), (p_d,) = half.camera().bode([20.0])
    ideal = math.degrees(-2 * math.pi * 20.0 * 0.005)  # e^{-j w T/2}: 0 dB at any f
    return Claim(
        "half_frame_delay",
        "A delay of T/2 has the same phase as S(z) but no gain loss: the camera is not a delay.",
        "same phase, no attenuation",
        f"at 20 Hz, 100 frames/s: S(z) {g_s:.2f} dB, {p_s:.1f} deg; an ideal half-frame "
        f"delay e^(-j w T/2) 0.00 dB, {ideal:.1f} deg; but a 5 ms transport delay on this "
        f"rig's motion (velocity held over each frame) {g_d:.2f} dB, {p_d:.1f} deg",
        abs(p_s - ideal) < 0.05 and g_s < -1.0,
        "true of the ideal delay (S(e^{jwT}) = cos(wT/2) e^{-jwT/2}: its phase times a real "
        "gain below 1). On the loop's own signals it is not a contrast: with the velocity "
        "held over each frame the position is piecewise linear, so a sample half a frame "
        "late is the mean of two samples, exactly S(z). Exposure and delay are then "
        "indistinguishable (only d/T + a/2 is seen); smooth motion or a motor lag "
        "separates them",
    )


def phase_of_delay(fs: float, f: float) -> float:
    """deg the stated delay adds to the camera's phase at f (piecewise-linear motion)."""
    cam = builtin("paper", 100.0).with_frame_rate(fs)
    delayed = cam.with_effect(TransportDelay(seconds=STATED_DELAY))
    return float(delayed.camera().bode([f])[1][0] - cam.camera().bode([f])[1][0])


def delay_correction() -> Claim:
    """The stated ~1 ms correction and the two frame rates' fits."""
    lag = {fs: phase_of_delay(fs, f) for fs, f in ((100.0, 20.0), (200.0, 40.0))}
    return Claim(
        "delay_correction",
        "The measured phase was compensated for about 1 ms of internal delay; at 200 frames/s "
        "the fit is very satisfactory, at 100 frames/s 'measurement errors appeared' at high "
        "frequency.",
        "~1 ms compensated; 100 frames/s deviates at high frequency (measurement errors)",
        "an uncorrected 1 ms lowers the phase by 360 f x 1 ms: -7.2 deg at 20 Hz (100 "
        "frames/s, top of its range), -14.4 deg at 40 Hz (200 frames/s); on the loop's "
        f"piecewise-linear motion {lag[100.0]:.1f} and {lag[200.0]:.1f} deg",
        True,
        "consistent: the paper names no cause beyond 'measurement errors', and nothing here "
        "contradicts it. The computation narrows the cause: a fixed delay moves the phase by "
        "the same angle at a given frequency whatever the frame rate, so over each rate's "
        "range (to 0.2 fs) a residual delay error would deviate twice as much at 200 frames/s: "
        "it cannot be why 100 frames/s fits worse. Something scaling with the frame period "
        "would (an exposure not lasting the whole frame, a delay of a fixed fraction of a "
        "frame); the paper does not say which",
        {"delay": f"{STATED_DELAY * 1e3:g} ms (the paper's 'about 1 ms')"},
    )
