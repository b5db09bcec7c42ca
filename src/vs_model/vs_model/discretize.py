r"""Exact discretisation of a continuous motion seen by an encoder and by an exposing camera.

The actuator is a continuous LTI system  x' = A x + B u,  p = C x  (p: position, rad),
driven through a zero-order hold: u(t) = u[k] on [kT + tc, (k+1)T + tc), tc being the
compute delay. By time invariance the delayed-input response equals the undelayed one
observed tc earlier, so every measurement below is a functional of p0(t), the response to
the undelayed hold, evaluated before the sampling instant kT.

Within the sampling interval that starts at (k-m)T, with 0 <= s <= T,

    x((k-m)T + s) = e^{As} x[k-m] + F1(s) B u[k-m],      F1(s) = \int_0^s e^{Ar} dr,

and x[k] = z^{m} x[k-m] obeys x[k+1] = Phi x[k] + Gamma u[k], Phi = e^{AT}, Gamma = F1(T) B,
so  X(z) = (zI - Phi)^{-1} Gamma U(z).

Encoder (point sample at kT - tau):  with m = max(1, ceil(tau / T)) and s = mT - tau,

    p[k] = z^{-m} [ C e^{As} X(z) + C F1(s) B U(z) ].

Camera (exposure averaging over the window [kT - tau - W, kT - tau], W = a T): split the
window at the sample instants; the piece inside interval m covers s in [s1, s2] and gives

    (1/W) \int_{s1}^{s2} p dt
        = (1/W) z^{-m} [ C (F1(s2) - F1(s1)) X(z) + C (F2(s2) - F2(s1)) B U(z) ],
    F2(s) = \int_0^s F1(r) dr.

F1 and F2 come from one matrix exponential (Van Loan):
expm([[A, I, 0], [0, 0, I], [0, 0, 0]] s) = [[e^{As}, F1(s), F2(s)], ...].
Every term shares the denominator det(zI - Phi), so the command-to-centroid and command-to-
encoder transfer functions are exact rationals with the same poles, and the camera's own
transfer (encoder to centroid) is their ratio, whatever the motor dynamics.

Special case, the paper's integrator (A = 0, B = K_M, C = 1): the motion is piecewise linear
between samples, p(t) = sum_n p[n] Lambda(t/T - n) with the hat function Lambda, and the
centroid is the FIR filter  y[k] = sum_n c_n p[k-n],
c_n = (1/a) \int_{-d/T-a}^{-d/T} Lambda(v + n) dv.
With a = 1, d = 0 this is c_0 = c_1 = 1/2: eq. (1), S(z) = (1 + z^-1)/2. With a shorter
exposure a < 1 and d = 0: c_0 = 1 - a/2, c_1 = a/2 (less averaging, less lag).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy import linalg, signal

from .errors import ModelError
from .transfer import DiscreteTransfer, padd, shift


@dataclass(frozen=True)
class ContinuousMotion:
    """Continuous state-space model x' = A x + B u, position p = C x (SI units)."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray

    @property
    def order(self) -> int:
        """Number of states."""
        return int(self.a.shape[0])

    def driven_through(self, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> ContinuousMotion:
        """This motion with its drive first passed through the filter x_f' = a x_f + b u,
        output c x_f (the filter's states after the motion's; position still first)."""
        a, b, c = np.atleast_2d(a), np.reshape(b, (-1, 1)), np.ravel(c)
        n, m = self.order, a.shape[0]
        big = np.zeros((n + m, n + m))
        big[:n, :n] = self.a
        big[:n, n:] = self.b @ c[None, :]  # the filtered drive enters where the drive did
        big[n:, n:] = a
        drive = np.vstack([np.zeros((n, 1)), b])
        return ContinuousMotion(big, drive, np.concatenate([self.c, np.zeros(m)]))

    def integrals(self, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(e^{As}, F1(s), F2(s)) for 0 <= s."""
        n = self.order
        m = np.zeros((3 * n, 3 * n))
        m[:n, :n] = self.a
        m[:n, n : 2 * n] = np.eye(n)
        m[n : 2 * n, 2 * n :] = np.eye(n)
        e = linalg.expm(m * s)
        return e[:n, :n], e[:n, n : 2 * n], e[:n, 2 * n :]

    @functools.cached_property
    def _eig(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """(eigenvalues, eigenvectors, their inverse) of A, or None when its eigenvectors are
        ill-conditioned (A not diagonalisable); computed once per motion."""
        lam, v = np.linalg.eig(self.a)
        ok = np.linalg.cond(v) < 1e8
        return (lam, v, np.linalg.inv(v)) if ok else None

    def propagate(
        self, x0: np.ndarray, u: float, taus: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """States x(tau) = e^{A tau} x0 + F1(tau) B u for each tau >= 0 (shape (len(taus), n)).

        Also returns the positions C x(tau). Exact: eigen-decomposition when A is
        diagonalisable, batched matrix exponentials otherwise.
        """
        taus = np.atleast_1d(np.asarray(taus, dtype=float))
        n = self.order
        eig = self._eig
        bu = (self.b * u).ravel()
        if eig is not None:
            lam, v, vi = eig
            lt = np.outer(taus, lam)
            e = np.exp(lt)
            small = np.abs(lam) < 1e-12
            with np.errstate(divide="ignore", invalid="ignore"):
                f1 = np.where(small, taus[:, None], np.expm1(lt) / np.where(small, 1.0, lam))
            xs = np.real((e * (vi @ x0)) @ v.T + (f1 * (vi @ bu)) @ v.T)
        else:
            m = np.zeros((n + 1, n + 1))
            m[:n, :n] = self.a
            m[:n, n] = bu
            ex = linalg.expm(m[None, :, :] * taus[:, None, None])
            xs = ex[:, :n, :n] @ x0 + ex[:, :n, n]
        return xs, xs @ self.c


def _term(
    motion: ContinuousMotion, phi: np.ndarray, gamma: np.ndarray, cx: np.ndarray, du: float
) -> tuple[np.ndarray, np.ndarray]:
    """(num, den) in z^-1 of  cx (zI - Phi)^{-1} Gamma + du."""
    num, den = signal.ss2tf(phi, gamma, cx.reshape(1, -1), np.array([[du]]))
    return np.atleast_1d(num[0]), np.atleast_1d(den)


def _check(period: float, lag: float, width: float) -> None:
    if not period > 0.0:
        raise ModelError(f"sampling period must be positive, got {period}")
    if lag < 0.0:
        raise ModelError(f"non-causal request: the measurement would end {-lag} s after the sample")
    if width < 0.0:
        raise ModelError(f"exposure width must not be negative, got {width}")


def sampled(motion: ContinuousMotion, period: float, lag: float = 0.0) -> DiscreteTransfer:
    """Command u[k] to the position sampled at kT - lag (ZOH discretisation, lag >= 0)."""
    _check(period, lag, 0.0)
    phi, f1, _ = motion.integrals(period)
    gamma = f1 @ motion.b
    m = max(1, math.ceil(lag / period - 1e-12))
    s = m * period - lag
    es, f1s, _ = motion.integrals(s)
    num, den = _term(motion, phi, gamma, motion.c @ es, float((motion.c @ f1s @ motion.b)[0]))
    return DiscreteTransfer(shift(num, m), den, period)


def exposure_averaged(
    motion: ContinuousMotion, period: float, lag: float, width: float
) -> DiscreteTransfer:
    """Command u[k] to the mean position over [kT - lag - width, kT - lag]."""
    _check(period, lag, width)
    if width == 0.0:
        return sampled(motion, period, lag)
    phi, f1, _ = motion.integrals(period)
    gamma = f1 @ motion.b
    t0, t1 = -lag - width, -lag
    num = np.zeros(1)
    den = None
    m_hi = math.ceil((lag + width) / period) + 1
    for m in range(1, m_hi + 1):
        s1 = max(t0 + m * period, 0.0)
        s2 = min(t1 + m * period, period)
        if s2 <= s1:
            continue
        _, f1a, f2a = motion.integrals(s1)
        _, f1b, f2b = motion.integrals(s2)
        cx = motion.c @ (f1b - f1a) / width
        du = float((motion.c @ (f2b - f2a) @ motion.b)[0]) / width
        n_m, den = _term(motion, phi, gamma, cx, du)
        num = padd(num, shift(n_m, m))
    assert den is not None
    return DiscreteTransfer(num, den, period)


def hat_fir(fraction: float, lag_frames: float) -> np.ndarray:
    """FIR taps c_n of the camera for piecewise-linear motion (the integrator case).

    c_n = (1/a) * integral over v in [-lag-a, -lag] of Lambda(v + n), Lambda the unit hat.
    """
    if not 0.0 < fraction:
        raise ModelError(f"exposure fraction must be positive, got {fraction}")

    def hat_cdf(x: float) -> float:
        """Integral of the unit hat from -inf to x."""
        if x <= -1.0:
            return 0.0
        if x <= 0.0:
            return 0.5 * (x + 1.0) ** 2
        if x <= 1.0:
            return 1.0 - 0.5 * (1.0 - x) ** 2
        return 1.0

    lo, hi = -lag_frames - fraction, -lag_frames
    n_max = math.ceil(lag_frames + fraction) + 1
    taps = [(hat_cdf(hi + n) - hat_cdf(lo + n)) / fraction for n in range(n_max + 1)]
    return np.array(taps)
