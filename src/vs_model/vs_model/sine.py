"""Least-squares sinusoid at a known frequency: the phasor of a measured signal."""

from __future__ import annotations

import numpy as np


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
    basis = np.column_stack([np.cos(w * kk), -np.sin(w * kk), np.ones(kk.size), kk - kk.mean()])
    coef, *_ = np.linalg.lstsq(basis, x[ok], rcond=None)
    return complex(coef[0], coef[1])


def ratio_db_deg(out: complex, inp: complex) -> tuple[float, float]:
    """Gain (dB) and phase (deg, in (-180, 180]) of out / inp."""
    h = out / inp
    return 20.0 * float(np.log10(abs(h))), float(np.degrees(np.angle(h)))
