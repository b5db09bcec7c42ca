"""Exact discretisation against brute-force simulation of the continuous motion and exposure."""

import numpy as np
import pytest
from scipy import signal

from vs_model.discretize import ContinuousMotion, exposure_averaged, hat_fir, sampled
from vs_model.effects import MotorParameters
from vs_model.errors import ModelError

T = 0.01
SUB = 1000  # fine steps per frame (h = 10 us); every timing below is a multiple of h


def brute_force(
    motion: ContinuousMotion, u: np.ndarray, command_lag: float, end_lag: float, width: float
) -> tuple[np.ndarray, np.ndarray]:
    """Encoder samples p(kT) and exposure means over [kT - end_lag - width, kT - end_lag].

    The motion is integrated exactly on the fine grid with the command switching at kT + lag.
    """
    h = T / SUB
    e_h, f1_h, _ = motion.integrals(h)
    g_h = f1_h @ motion.b
    n_fine = u.size * SUB
    x = np.zeros(motion.order)
    p = np.zeros(n_fine + 1)
    lag_steps = round(command_lag / h)
    for j in range(n_fine):
        k = (j - lag_steps) // SUB
        uj = u[k] if k >= 0 else 0.0
        x = e_h @ x + (g_h * uj).ravel()
        p[j + 1] = motion.c @ x
    enc = p[::SUB][: u.size]
    cam = np.zeros(u.size)
    e_steps, w_steps = round(end_lag / h), round(width / h)
    for k in range(u.size):
        hi = k * SUB - e_steps
        lo = hi - w_steps
        idx = np.arange(lo, hi + 1)
        vals = np.where(idx >= 0, p[np.clip(idx, 0, None)], 0.0)
        cam[k] = np.trapezoid(vals, dx=h) / width if w_steps else vals[-1]
    return enc, cam


@pytest.mark.parametrize(
    "tau, command_lag, end_lag, fraction",
    [
        (0.0, 0.0, 0.0, 1.0),  # the paper: eq. (1) and (2)
        (0.0, 0.0, 0.0013, 1.0),  # transport delay
        (0.0, 0.0, 0.0, 0.35),  # short exposure
        (0.0, 0.0037, 0.0021, 0.6),  # compute delay, transport delay and short exposure
        (0.0, 0.0, 0.0125, 1.0),  # delay longer than a frame
        (0.004, 0.0, 0.0, 1.0),  # motor lag: motion no longer piecewise linear
        (0.004, 0.0023, 0.0011, 0.8),
    ],
)
def test_exact_discretisation_matches_brute_force(tau, command_lag, end_lag, fraction):
    motion = MotorParameters(3.0, tau).motion()
    rng = np.random.default_rng(7)
    u = rng.normal(size=30)
    enc, cam = brute_force(motion, u, command_lag, end_lag, fraction * T)
    enc_model = sampled(motion, T, command_lag).filter(u)
    cam_model = exposure_averaged(motion, T, command_lag + end_lag, fraction * T).filter(u)
    scale = np.max(np.abs(enc))
    assert np.max(np.abs(enc_model - enc)) < 1e-9 * scale
    tol = 1e-9 if tau == 0.0 else 1e-6  # trapezoid is exact on piecewise-linear motion only
    assert np.max(np.abs(cam_model - cam)) < tol * scale


def test_paper_integrator_gives_eq1_and_eq2():
    motion = MotorParameters(2.0).motion()
    g = sampled(motion, T)
    assert np.allclose(g.num, [0.0, T * 2.0]) and np.allclose(g.den, [1.0, -1.0])  # eq. (2)
    c = exposure_averaged(motion, T, 0.0, T)
    assert np.allclose(c.num, [0.0, T, T]) and np.allclose(c.den, [1.0, -1.0])  # G(z) S(z)


def test_motor_path_matches_scipy_zoh():
    for tau in (0.0, 0.002, 0.03):
        motion = MotorParameters(1.5, tau).motion()
        d = np.zeros((1, 1))
        sysd = signal.cont2discrete((motion.a, motion.b, motion.c.reshape(1, -1), d), T, "zoh")
        num, den = signal.ss2tf(*sysd[:4])
        f = np.linspace(1, 49, 25)
        _, h_ref = signal.freqz(num[0], den, worN=2 * np.pi * f * T)
        h = sampled(motion, T).frequency_response(f)
        assert np.allclose(h, h_ref, rtol=1e-9)


@pytest.mark.parametrize("fraction, lag_frames", [(1.0, 0.0), (0.5, 0.0), (1.0, 0.3), (0.7, 1.4)])
def test_hat_kernel_taps_equal_the_integrator_camera(fraction, lag_frames):
    motion = MotorParameters(1.0).motion()
    cam = exposure_averaged(motion, T, lag_frames * T, fraction * T)
    enc = sampled(motion, T)
    taps = hat_fir(fraction, lag_frames)
    f = np.linspace(0.5, 49.5, 30)
    fir = signal.freqz(taps, [1.0], worN=2 * np.pi * f * T)[1]
    assert np.allclose(cam.frequency_response(f) / enc.frequency_response(f), fir, atol=1e-12)


def test_short_exposure_taps_are_one_minus_half_a_and_half_a():
    assert np.allclose(hat_fir(0.4, 0.0)[:2], [0.8, 0.2])


def test_non_causal_requests_are_refused():
    motion = MotorParameters(1.0).motion()
    with pytest.raises(ModelError, match="non-causal"):
        sampled(motion, T, -0.001)
    with pytest.raises(ModelError, match="period must be positive"):
        exposure_averaged(motion, 0.0, 0.0, T)


@pytest.mark.parametrize("tau, frames_late", [(0.0, 0), (0.004, 0), (0.02, 2)])
def test_full_frame_average_matches_scipy_zoh_of_the_integrated_motion(tau, frames_late):
    """With W = T the mean is (q[k] - q[k-1]) / T, q = integral of p: (1 - z^-1)/T ZOH{G(s)/s}."""
    motion = MotorParameters(2.0, tau).motion()
    n = motion.order
    a = np.zeros((n + 1, n + 1))
    a[:n, :n] = motion.a
    a[n, :n] = motion.c  # q' = p
    b = np.vstack([motion.b, [[0.0]]])
    c = np.zeros((1, n + 1))
    c[0, n] = 1.0
    sysd = signal.cont2discrete((a, b, c, np.zeros((1, 1))), T, "zoh")
    num, den = signal.ss2tf(*sysd[:4])
    f = np.linspace(1, 49, 25)
    w = 2 * np.pi * f * T
    _, q = signal.freqz(num[0], den, worN=w)
    expected = q * (1 - np.exp(-1j * w)) / T * np.exp(-1j * w * frames_late)
    h = exposure_averaged(motion, T, frames_late * T, T).frequency_response(f)
    assert np.allclose(h, expected, rtol=1e-8)


@pytest.mark.parametrize("tau", [0.0, 0.004])
def test_propagate_matches_matrix_exponential(tau):
    motion = MotorParameters(2.5, tau).motion()
    x0 = np.arange(1.0, motion.order + 1.0)
    taus = np.array([0.0, 1e-4, 0.003, 0.02])
    xs, ps = motion.propagate(x0, 0.7, taus)
    for s, x in zip(taus, xs):
        e, f1, _ = motion.integrals(s)
        assert np.allclose(x, e @ x0 + (f1 @ motion.b).ravel() * 0.7, atol=1e-12)
    assert np.allclose(ps, xs @ motion.c)


def test_propagate_without_eigenbasis_falls_back_to_expm():
    double = ContinuousMotion(
        np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), np.array([1.0, 0.0])
    )
    _, ps = double.propagate(np.zeros(2), 2.0, np.array([0.5, 1.0]))
    assert np.allclose(ps, [0.25, 1.0])  # p = u t^2 / 2
