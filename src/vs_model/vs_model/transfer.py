"""Discrete-time transfer functions as polynomials in z^-1.

H(z) = (b0 + b1 z^-1 + ... + bm z^-m) / (a0 + a1 z^-1 + ... + an z^-n), coefficients in
ascending powers of z^-1 (the convention of the paper and of ``scipy.signal.lfilter``/``freqz``),
normalised so that a0 = 1.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy import signal

from .errors import ModelError

ArrayLike = Sequence[float] | np.ndarray


def trim(p: ArrayLike, tol: float = 0.0) -> np.ndarray:
    """Drop trailing (highest-power) coefficients whose magnitude is at most ``tol``."""
    p = np.atleast_1d(np.asarray(p, dtype=float))
    scale = max(float(np.max(np.abs(p))), 1e-300) if p.size else 1.0
    n = p.size
    while n > 1 and abs(p[n - 1]) <= tol * scale:
        n -= 1
    return p[:n].copy()


def padd(a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """Sum of two polynomials in z^-1."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    out = np.zeros(max(a.size, b.size))
    out[: a.size] += a
    out[: b.size] += b
    return out


def pmul(a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """Product of two polynomials in z^-1."""
    return np.convolve(np.asarray(a, dtype=float), np.asarray(b, dtype=float))


def shift(p: ArrayLike, n: int) -> np.ndarray:
    """Multiply a polynomial by z^-n (n >= 0)."""
    return np.concatenate([np.zeros(n), np.asarray(p, dtype=float)])


def z_roots(p: ArrayLike) -> np.ndarray:
    """Roots in the z-plane of p(z^-1) = 0, leading zero coefficients (pure delays) excluded."""
    p = trim(p)
    nz = 0
    while nz < p.size - 1 and p[nz] == 0.0:
        nz += 1
    p = p[nz:]
    if p.size <= 1:
        return np.zeros(0, dtype=complex)
    # p0 + p1 w + ... + pn w^n with w = 1/z  ->  p0 z^n + ... + pn = 0.
    return np.roots(p).astype(complex)


def from_z_roots(roots: ArrayLike, gain: float = 1.0) -> np.ndarray:
    """Polynomial in z^-1 equal to gain * prod(1 - r z^-1) (real coefficients)."""
    roots = np.asarray(roots, dtype=complex)
    p = np.real_if_close(np.poly(roots), tol=1e6) if roots.size else np.ones(1)
    return gain * np.real(p)


@dataclass(frozen=True)
class DiscreteTransfer:
    """A rational transfer function in z^-1 with sampling period ``dt`` seconds."""

    num: np.ndarray
    den: np.ndarray
    dt: float

    def __post_init__(self) -> None:
        num = trim(self.num, 1e-13)
        den = trim(self.den, 1e-13)
        if den.size == 0 or not np.any(den):
            raise ModelError("transfer function with a zero denominator")
        if not np.all(np.isfinite(num)) or not np.all(np.isfinite(den)):
            raise ModelError("transfer function with non-finite coefficients")
        if den[0] == 0.0:
            raise ModelError("non-causal transfer function: denominator has no z^0 term")
        num, den = num / den[0], den / den[0]
        num.flags.writeable = den.flags.writeable = False  # immutable: models cache them
        object.__setattr__(self, "num", num)
        object.__setattr__(self, "den", den)
        object.__setattr__(self, "dt", float(self.dt))

    @staticmethod
    def gain(k: float, dt: float) -> DiscreteTransfer:
        """A static gain."""
        return DiscreteTransfer(np.array([float(k)]), np.array([1.0]), dt)

    @staticmethod
    def delay(n: int, dt: float) -> DiscreteTransfer:
        """z^-n."""
        return DiscreteTransfer(shift([1.0], n), np.array([1.0]), dt)

    def _check_dt(self, other: DiscreteTransfer) -> None:
        if not np.isclose(self.dt, other.dt, rtol=1e-12, atol=0.0):
            raise ModelError(f"sampling periods differ: {self.dt} s and {other.dt} s")

    def __mul__(self, other: DiscreteTransfer | float) -> DiscreteTransfer:
        if isinstance(other, DiscreteTransfer):
            self._check_dt(other)
            return DiscreteTransfer(pmul(self.num, other.num), pmul(self.den, other.den), self.dt)
        return DiscreteTransfer(self.num * float(other), self.den, self.dt)

    __rmul__ = __mul__

    def __add__(self, other: DiscreteTransfer) -> DiscreteTransfer:
        self._check_dt(other)
        num = padd(pmul(self.num, other.den), pmul(other.num, self.den))
        return DiscreteTransfer(num, pmul(self.den, other.den), self.dt)

    def __truediv__(self, other: DiscreteTransfer) -> DiscreteTransfer:
        """self / other, with common factors z^-k removed."""
        self._check_dt(other)
        num = pmul(self.num, other.den)
        den = pmul(self.den, other.num)
        k = 0
        while k < min(num.size, den.size) - 1 and num[k] == 0.0 and den[k] == 0.0:
            k += 1
        num, den = num[k:], den[k:]
        if den[0] == 0.0:
            raise ModelError("the quotient is non-causal (the divisor has more delay)")
        return DiscreteTransfer(num, den, self.dt)

    def feedback(self, backward: DiscreteTransfer | None = None) -> DiscreteTransfer:
        """Closed loop self / (1 + self * backward), negative feedback (unit if None)."""
        back = backward if backward is not None else DiscreteTransfer.gain(1.0, self.dt)
        self._check_dt(back)
        num = pmul(self.num, back.den)
        den = padd(pmul(self.den, back.den), pmul(self.num, back.num))
        return DiscreteTransfer(num, den, self.dt)

    def minreal(self, tol: float = 1e-7) -> DiscreteTransfer:
        """Cancel pole-zero pairs closer than ``tol`` (relative) and common delays."""
        zeros, poles = list(self.zeros()), list(self.poles())
        kept_zeros = []
        for z in zeros:
            dist = [abs(z - p) for p in poles]
            if dist and min(dist) <= tol * max(1.0, abs(z)):
                poles.pop(int(np.argmin(dist)))
            else:
                kept_zeros.append(z)
        lead = self.input_delay()
        gain = self.num[lead]
        num = shift(from_z_roots(kept_zeros, gain), lead)
        return DiscreteTransfer(num, from_z_roots(poles), self.dt)

    def input_delay(self) -> int:
        """Number of leading zero coefficients of the numerator (whole-sample delay)."""
        nz = np.flatnonzero(self.num)
        return int(nz[0]) if nz.size else 0

    def zeros(self) -> np.ndarray:
        """Finite zeros in the z-plane (pure delays excluded)."""
        return z_roots(self.num)

    def poles(self) -> np.ndarray:
        """All poles in the z-plane, including those at the origin that come from delays."""
        order = max(self.num.size, self.den.size) - 1
        den = np.zeros(order + 1)
        den[: self.den.size] = self.den
        return np.roots(den).astype(complex) if order > 0 else np.zeros(0, dtype=complex)

    def is_stable(self, margin: float = 0.0) -> bool:
        """True when every pole lies strictly inside the circle of radius 1 - margin."""
        p = self.poles()
        return bool(np.all(np.abs(p) < 1.0 - margin)) if p.size else True

    def dc_gain(self) -> float:
        """H(z = 1); inf when there is a pole at z = 1."""
        d = float(np.sum(self.den))
        n = float(np.sum(self.num))
        if abs(d) < 1e-14 * max(1.0, np.sum(np.abs(self.den))):
            return float("inf") if n != 0 else float("nan")
        return n / d

    def frequency_response(self, f_hz: ArrayLike) -> np.ndarray:
        """Complex H(e^{j 2 pi f dt}) at the frequencies ``f_hz`` (Hz)."""
        w = 2.0 * np.pi * np.atleast_1d(np.asarray(f_hz, dtype=float)) * self.dt
        _, h = signal.freqz(self.num, self.den, worN=w)
        return h

    def bode(self, f_hz: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Gain in dB and phase in degrees, unwrapped along ``f_hz`` (taken in the given order)."""
        h = self.frequency_response(f_hz)
        with np.errstate(divide="ignore"):
            gain_db = 20.0 * np.log10(np.abs(h))
        return gain_db, np.degrees(np.unwrap(np.angle(h)))

    def to_scipy(self) -> signal.TransferFunction:
        """The same system as a discrete ``scipy.signal.TransferFunction`` (a ``dlti``,
        descending powers of z)."""
        n = max(self.num.size, self.den.size)
        num, den = np.zeros(n), np.zeros(n)
        num[: self.num.size] = self.num
        den[: self.den.size] = self.den
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", signal.BadCoefficients)  # leading zeros are delays
            return signal.TransferFunction(num, den, dt=self.dt)

    def filter(self, x: ArrayLike) -> np.ndarray:
        """Response to the input sequence x from rest."""
        return signal.lfilter(self.num, self.den, np.asarray(x, dtype=float))

    def filter_stable(self, x: ArrayLike) -> np.ndarray:
        """x through the stable filter whose frequency response is this transfer's: poles
        outside the unit circle are applied anticausally (an inverse of sampling zeros that
        lie there: the encoder-to-centroid transfer once the motion's relative degree is 3).
        The same as `filter` when every pole is inside or on the circle."""
        inside, outside = self._stable_split
        x = np.asarray(x, dtype=float)
        if outside.size == 0:
            return signal.lfilter(self.num, self.den, x)
        y = signal.lfilter(self.num, inside, x).astype(complex)
        for r in outside:  # 1 / (1 - r z^-1) = -(z / r) / (1 - z / r), run backwards in time
            v = signal.lfilter([1.0], [1.0, -1.0 / r], y[::-1])[::-1]
            y = np.concatenate([-v[1:] / r, [0.0]])
        return np.real(y)

    @cached_property
    def _stable_split(self) -> tuple[np.ndarray, np.ndarray]:
        """(the denominator's factor with the poles inside or on the unit circle, the poles
        outside it)."""
        poles = np.roots(self.den) if self.den.size > 1 else np.zeros(0)
        out = np.abs(poles) > 1.0
        return np.real(np.poly(poles[~out])) * self.den[0], poles[out]

    def step(self, n: int) -> np.ndarray:
        """First n samples of the unit-step response."""
        return self.filter(np.ones(n))
