"""Exposure-integrated rendering of a bright marker: the motion blur is in the pixels.

The sensor integrates the light of a Gaussian spot (pixel-integrated, so sub-pixel positions are
exact) while the marker moves; the integral is the mean of the spot over N instants spread
uniformly over each row's exposure window (midpoint rule, N chosen so the spot moves less than
a fifth of its width between instants). Only the rows and columns the marker crosses are
rendered; the rest of the frame is a pre-drawn dark, noisy background.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import ndtr


@dataclass(frozen=True)
class SensorConfig:
    """Image size (pixels), spot width and brightness (DN for a still marker), noise (DN)."""

    width: int = 256
    height: int = 256
    spot_sigma: float = 2.0
    spot_peak: float = 200.0
    background: float = 4.0
    read_noise: float = 1.5
    margin_sigmas: float = 5.0


def pixel_profile(centres: np.ndarray, first: int, count: int, sigma: float) -> np.ndarray:
    """Fraction of a unit 1-D Gaussian falling in pixels first..first+count-1, per centre.

    Pixel j covers [j - 0.5, j + 0.5]; returns shape (len(centres), count).
    """
    edges = np.arange(first, first + count + 1, dtype=float) - 0.5
    cdf = ndtr((edges[None, :] - np.asarray(centres, dtype=float)[:, None]) / sigma)
    return np.diff(cdf, axis=1)


class Sensor:
    """Renders frames into uint8 images with read noise, quantisation and saturation at 255."""

    def __init__(self, config: SensorConfig, seed: int = 0) -> None:
        self.config = config
        self.rng = np.random.default_rng(seed)
        bank = config.background + config.read_noise * self.rng.standard_normal(
            (8, config.height, config.width)
        )
        self._bank = np.clip(np.rint(bank), 0, 255).astype(np.uint8)
        self._next = 0

    def blank(self) -> np.ndarray:
        """A dark frame with read noise."""
        self._next = (self._next + 1 + int(self.rng.integers(self._bank.shape[0] - 1))) % (
            self._bank.shape[0]
        )  # a different bank frame each time, in random order
        return self._bank[self._next].copy()

    def render(
        self, xs: np.ndarray, ys: np.ndarray, weights: np.ndarray | None = None
    ) -> np.ndarray:
        """A frame exposed while the spot centre visited (xs, ys), each visit weighted.

        xs, ys: shape (N,) for a global shutter, or (rows, N) with one row of instants per image
        row (rolling shutter); weights (N,) sum to 1 (uniform if None). Positions in pixels,
        (0, 0) the centre of the top-left pixel.
        """
        c = self.config
        img = self.blank()
        pad = c.margin_sigmas * c.spot_sigma
        finite = np.isfinite(xs) & np.isfinite(ys)
        if not np.any(finite):
            return img
        x0 = max(int(np.floor(np.min(xs[finite]) - pad)), 0)
        x1 = min(int(np.ceil(np.max(xs[finite]) + pad)) + 1, c.width)
        y0 = max(int(np.floor(np.min(ys[finite]) - pad)), 0)
        y1 = min(int(np.ceil(np.max(ys[finite]) + pad)) + 1, c.height)
        if x1 <= x0 or y1 <= y0:
            return img  # the marker is outside the image
        amp = c.spot_peak * 2.0 * np.pi * c.spot_sigma**2  # total light of a still spot
        n = xs.shape[-1]
        w = np.full(n, 1.0 / n) if weights is None else np.asarray(weights, dtype=float)
        if xs.ndim == 1:
            gx = pixel_profile(xs, x0, x1 - x0, c.spot_sigma)  # (N, w)
            gy = pixel_profile(ys, y0, y1 - y0, c.spot_sigma)  # (N, h)
            signal = ((gy * w[:, None]).T @ gx) * amp
        else:
            rows = np.arange(y0, y1)
            xr, yr = xs[rows], ys[rows]  # (h, N)
            gx = pixel_profile(xr.ravel(), x0, x1 - x0, c.spot_sigma).reshape(*xr.shape, -1)
            edges = rows.astype(float)
            gy = ndtr((edges[:, None] + 0.5 - yr) / c.spot_sigma) - ndtr(
                (edges[:, None] - 0.5 - yr) / c.spot_sigma
            )
            signal = np.einsum("ri,ric->rc", gy * w[None, :], gx) * amp
        noise = c.read_noise * self.rng.standard_normal(signal.shape)
        roi = np.clip(np.rint(c.background + signal + noise), 0, 255)
        img[y0:y1, x0:x1] = roi.astype(np.uint8)
        return img
