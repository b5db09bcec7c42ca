"""Least-squares sinusoid at a known frequency: the phasor of a measured signal.

The fits solve with the pseudo-inverse of their basis, kept for the last bases used (up to
BASIS_CACHE_BYTES): a diagnosis measures hundreds of candidate models' predictions on the same
segments at the same frequencies, so the basis of a segment is factorised once, and each
later fit is a matrix-vector product.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable

import numpy as np

BASIS_CACHE_BYTES = 512 * 2**20
_CACHE: OrderedDict[tuple[object, ...], np.ndarray] = OrderedDict()
_cached_bytes = 0


Basis = Callable[[], np.ndarray]


def factor(
    kind: str,
    kk: np.ndarray,
    f_hz: float,
    fs: float,
    build: Basis,
    make: Callable[[np.ndarray], np.ndarray] = np.linalg.pinv,
) -> np.ndarray:
    """make(build()): a factorisation of basis `kind` at sample indices kk, cached (a run of
    consecutive indices is keyed by its ends; one with gaps also by its indices' hash)."""
    global _cached_bytes
    key: tuple[object, ...] = (kind, f_hz, fs, kk.size, int(kk[0]), int(kk[-1]))
    if int(kk[-1]) - int(kk[0]) + 1 != kk.size:
        key += (hash(kk.tobytes()),)
    hit = _CACHE.get(key)
    if hit is not None:
        _CACHE.move_to_end(key)
        return hit
    p = make(build())
    _CACHE[key] = p
    _cached_bytes += p.nbytes
    while _cached_bytes > BASIS_CACHE_BYTES and len(_CACHE) > 1:
        _, old = _CACHE.popitem(last=False)
        _cached_bytes -= old.nbytes
    return p


def fit(
    kind: str, x: np.ndarray, kk: np.ndarray, f_hz: float, fs: float, build: Basis
) -> np.ndarray:
    """Least-squares coefficients of x (finite, at sample indices kk) on the basis that
    `build()` makes for (kind, kk, f_hz, fs): the same bases give the same factorisation."""
    coef: np.ndarray = factor(kind, kk, f_hz, fs, build) @ x
    return coef


def phasor(x: np.ndarray, f_hz: float, fs: float, t0_index: int = 0) -> complex:
    """A with x[k] ~ Re(A exp(j 2 pi f (k + t0_index) / fs)) + offset + drift * k.

    Fit over all samples given (use whole periods for the least leakage); NaNs are skipped.
    """
    x = np.asarray(x, dtype=float)
    k = np.arange(x.size) + t0_index
    ok = np.isfinite(x)
    if np.count_nonzero(ok) < 4:
        raise ValueError("fewer than 4 finite samples to fit a sinusoid")
    w = 2.0 * np.pi * f_hz / fs
    kk = k[ok]

    def basis() -> np.ndarray:
        return np.column_stack([np.cos(w * kk), -np.sin(w * kk), np.ones(kk.size), kk - kk.mean()])

    coef = fit("phasor", x[ok], kk, f_hz, fs, basis)
    return complex(coef[0], coef[1])


def ratio_db_deg(out: complex, inp: complex) -> tuple[float, float]:
    """Gain (dB) and phase (deg, in (-180, 180]) of out / inp."""
    h = out / inp
    return 20.0 * float(np.log10(abs(h))), float(np.degrees(np.angle(h)))
