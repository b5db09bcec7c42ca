"""Exposure-integrated rendering of a bright marker: the motion blur is in the pixels.

The sensor integrates the light of a Gaussian spot (pixel-integrated, so sub-pixel positions are
exact) while the marker moves. `render`: the integral is the mean of the spot over N instants
spread uniformly over each row's exposure window (midpoint rule, N chosen so the spot moves less
than a fifth of its width between instants). `render_path`: for a spot moving straight along a
row at constant speed (piece by piece) the integral in closed form, the limit of the former.
Only the rows and columns within `margin_sigmas` of the marker's path are rendered.

Noise: the dark frame is one of 8 pre-drawn background + read_noise frames (a different one
each time, in random order); the rendered rows and columns get fresh Gaussian read noise (DN)
on the signal, then rounding and clipping to 0..255.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.special import ndtr

_INV_SQRT_2PI = 1.0 / math.sqrt(2.0 * math.pi)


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
    return cdf[:, 1:] - cdf[:, :-1]


def _ndtr_integral(z: np.ndarray) -> np.ndarray:
    """Integral of the standard normal cdf from -inf to z: z ndtr(z) + pdf(z)."""
    pdf = z * z
    pdf *= -0.5
    np.exp(pdf, out=pdf)
    pdf *= _INV_SQRT_2PI
    g = ndtr(z)
    g *= z
    g += pdf
    return g


def _floats(values: Sequence[float] | np.ndarray) -> list[float]:
    """The values as a flat list of floats."""
    if isinstance(values, list):
        return [float(v) for v in values]
    return np.asarray(values, dtype=float).ravel().tolist()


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
        self._pad = config.margin_sigmas * config.spot_sigma
        band = math.ceil(2.0 * self._pad) + 2  # columns that hold an instant's spot
        self._band = np.arange(band)
        self._band_edges = (np.arange(band + 1) - 0.5) / config.spot_sigma
        self._amp = config.spot_peak * 2.0 * np.pi * config.spot_sigma**2  # light of a still spot
        self._col_edges = (np.arange(config.width + 1) - 0.5) / config.spot_sigma
        self._row_edges = (np.arange(config.height + 1) - 0.5) / config.spot_sigma
        self._rows: tuple[tuple[float, int, int], np.ndarray] = ((math.nan, 0, 0), np.zeros(0))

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
        (0, 0) the centre of the top-left pixel. Visits at non-finite positions give no light.
        """
        img = self.blank()
        xs = np.asarray(xs, dtype=float)
        ys = np.asarray(ys, dtype=float)
        n = xs.shape[-1]
        w = np.full(n, 1.0 / n) if weights is None else np.asarray(weights, dtype=float)
        if xs.ndim == 1:
            lit = self._global(xs, ys, w)
        else:
            lit = self._rolling(xs, ys, w)
        return self._expose(img, lit)

    def render_path(
        self,
        x_from: Sequence[float] | np.ndarray,
        x_to: Sequence[float] | np.ndarray,
        y: float,
        weights: Sequence[float] | np.ndarray,
        extent: tuple[float, float] | None = None,
    ) -> np.ndarray:
        """A frame exposed while the spot centre moved along row y, at constant speed from
        x_from[j] to x_to[j] during piece j of the exposure, weighted by the piece's share of it
        (summing to 1). The exposure integral is exact (closed form): the limit of `render`
        with ever more instants. Pieces with non-finite ends give no light. The columns
        rendered are those within the margin of `extent` (x range, pixels; default: of the
        path's ends)."""
        c, pad, s = self.config, self._pad, self.config.spot_sigma
        img = self.blank()
        pieces = [
            (a, b, w)
            for a, b, w in zip(_floats(x_from), _floats(x_to), _floats(weights))
            if math.isfinite(a) and math.isfinite(b)
        ]
        if not pieces or not math.isfinite(y):
            return img
        if extent is None or not all(map(math.isfinite, extent)):
            extent = (min(min(a, b) for a, b, _ in pieces), max(max(a, b) for a, b, _ in pieces))
        x0 = max(math.floor(extent[0] - pad), 0)
        x1 = min(math.ceil(extent[1] + pad) + 1, c.width)
        y0 = max(math.floor(y - pad), 0)
        y1 = min(math.ceil(y + pad) + 1, c.height)
        if x1 <= x0 or y1 <= y0:
            return img  # the marker is outside the image
        edges = self._col_edges[x0 : x1 + 1]  # (e - 0.5) / sigma
        cdf = None  # exposure mean of the spot's cdf at each column edge
        for a, b, w in pieces:
            a, b = a / s, b / s
            if abs(b - a) > 1e-4:  # moving: (1 / dz) * integral of ndtr over [z_b, z_a]
                g = _ndtr_integral(edges - np.array([[a], [b]]))
                piece = np.subtract(g[0], g[1], out=g[0])
                piece *= w / (b - a)
            else:  # still (to 1e-10): the spot at the piece's midpoint
                piece = ndtr(edges - 0.5 * (a + b))
                piece *= w
            cdf = piece if cdf is None else np.add(cdf, piece, out=cdf)
        assert cdf is not None
        if self._rows[0] != (y, y0, y1):
            rows = ndtr(self._row_edges[y0 : y1 + 1] - y / s)
            self._rows = ((y, y0, y1), np.subtract(rows[1:], rows[:-1]) * self._amp)
        gy = self._rows[1]  # the light per row, for the last row visited
        return self._expose(img, (np.multiply.outer(gy, cdf[1:] - cdf[:-1]), y0, x0))

    def _expose(self, img: np.ndarray, lit: tuple[np.ndarray, int, int] | None) -> np.ndarray:
        """Add read noise to the signal (DN, top-left pixel row, column), round, clip, paste."""
        if lit is None:
            return img  # the marker is outside the image
        signal, y0, x0 = lit
        c = self.config
        roi = np.add(signal, c.background, out=signal)
        roi += c.read_noise * self.rng.standard_normal(signal.shape)
        np.rint(roi, out=roi)
        np.maximum(roi, 0.0, out=roi)
        img[y0 : y0 + roi.shape[0], x0 : x0 + roi.shape[1]] = np.minimum(roi, 255.0, out=roi)
        return img

    def _global(
        self, xs: np.ndarray, ys: np.ndarray, w: np.ndarray
    ) -> tuple[np.ndarray, int, int] | None:
        """Signal (DN) of a global-shutter exposure and its top-left pixel (row, column)."""
        c, pad = self.config, self._pad
        x_lo, x_hi, y_lo, y_hi = xs.min(), xs.max(), ys.min(), ys.max()
        if not all(math.isfinite(v) for v in (x_lo, x_hi, y_lo, y_hi)):
            finite = np.isfinite(xs) & np.isfinite(ys)
            if not finite.any():
                return None
            xs, ys, w = xs[finite], ys[finite], w[finite]
            x_lo, x_hi, y_lo, y_hi = xs.min(), xs.max(), ys.min(), ys.max()
        x0 = max(math.floor(x_lo - pad), 0)
        x1 = min(math.ceil(x_hi + pad) + 1, c.width)
        y0 = max(math.floor(y_lo - pad), 0)
        y1 = min(math.ceil(y_hi + pad) + 1, c.height)
        if x1 <= x0 or y1 <= y0:
            return None
        if y_lo == y_hi:  # one row of motion (or none): the spot is separable
            cdf = ndtr((np.arange(y0, y1 + 1) - 0.5 - y_lo) / c.spot_sigma)
            gy = (cdf[1:] - cdf[:-1]) * self._amp
            return np.multiply.outer(gy, self._columns(xs, w, x0, x1)), y0, x0
        gx = pixel_profile(xs, x0, x1 - x0, c.spot_sigma)  # (N, w)
        gy = pixel_profile(ys, y0, y1 - y0, c.spot_sigma)  # (N, h)
        return ((gy * w[:, None]).T @ gx) * self._amp, y0, x0

    def _columns(self, xs: np.ndarray, w: np.ndarray, x0: int, x1: int) -> np.ndarray:
        """Weighted sum of the visits' pixel profiles over columns x0..x1-1.

        Each visit is integrated over the band of columns within the margin of its centre;
        visits whose band misses those columns are left out.
        """
        c, pad = self.config, self._pad
        if xs.min() < x0 - pad - 1 or xs.max() > x1 + pad:
            keep = (xs > x0 - pad - 1) & (xs < x1 + pad)
            xs, w = xs[keep], w[keep]
        out = np.zeros(x1 - x0)
        if xs.size == 0:
            return out
        first = np.floor(xs - pad)
        cdf = ndtr(((first - xs) / c.spot_sigma)[:, None] + self._band_edges)
        share = (cdf[:, 1:] - cdf[:, :-1]) * w[:, None]
        base = int(first.min())
        cols = (first - base).astype(np.intp)[:, None] + self._band
        gx = np.bincount(cols.ravel(), share.ravel())
        lo, hi = max(base, x0), min(base + gx.size, x1)
        if hi > lo:
            out[lo - x0 : hi - x0] = gx[lo - base : hi - base]
        return out

    def _rolling(
        self, xs: np.ndarray, ys: np.ndarray, w: np.ndarray
    ) -> tuple[np.ndarray, int, int] | None:
        """Signal (DN) of a rolling-shutter exposure (one row of instants per image row)."""
        c, pad = self.config, self._pad
        finite = np.isfinite(xs) & np.isfinite(ys)
        if not np.any(finite):
            return None
        if not finite.all():  # no light from those visits: put them far off the image
            xs, ys = np.where(finite, xs, -1e9), np.where(finite, ys, -1e9)
        x0 = max(int(np.floor(np.min(xs[finite]) - pad)), 0)
        x1 = min(int(np.ceil(np.max(xs[finite]) + pad)) + 1, c.width)
        y0 = max(int(np.floor(np.min(ys[finite]) - pad)), 0)
        y1 = min(int(np.ceil(np.max(ys[finite]) + pad)) + 1, c.height)
        if x1 <= x0 or y1 <= y0:
            return None
        rows = np.arange(y0, y1)
        xr, yr = xs[rows], ys[rows]  # (h, N)
        gx = pixel_profile(xr.ravel(), x0, x1 - x0, c.spot_sigma).reshape(*xr.shape, -1)
        edges = rows.astype(float)
        gy = ndtr((edges[:, None] + 0.5 - yr) / c.spot_sigma) - ndtr(
            (edges[:, None] - 0.5 - yr) / c.spot_sigma
        )
        return np.einsum("ri,ric->rc", gy * w[None, :], gx) * self._amp, y0, x0
