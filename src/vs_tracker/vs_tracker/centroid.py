"""Centroid of the illuminated pixels in an area of interest (the paper's vision algorithm).

Pixels above `threshold` count; their centre of mass is intensity-weighted (default) or binary,
computed with OpenCV image moments, to sub-pixel precision. The area of interest follows the
marker; when the marker is not in it the whole image is searched in the same frame, and when no
pixel is above threshold anywhere the marker is lost (NaN) until it returns.

A fast marker is faint: the exposure spreads its light along its path. The simulator's spot
(2 px sigma, 200 DN peak at rest) moving 79 px in one exposure, as a 22.5 px deadbeat step at
100 frames/s makes it, peaks 12 to 13 DN above the background (20 DN with the noise): below a
fixed threshold of 20 it is lost. So a region whose brightest pixel is below threshold /
`peak_fraction` is thresholded at `peak_fraction` of that peak above the background, never
above `threshold` and never below the noise floor (background + `noise_sigmas` noise sd, both
measured in the image). A marker whose peak is at least threshold / `peak_fraction` (every
still or slow one) is thresholded at `threshold`, as in the paper; with `peak_fraction` 0
every marker is. Fewer than `min_pixels` pixels above threshold in the whole image (hot
pixels) are no marker: they are left out and the rest of the image is searched again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

WEIGHTINGS = ("intensity", "binary")
NOISE_SAMPLES = 4096  # pixels (a regular grid) the dark level and the noise are measured on
CLIP_SIGMAS = 4.0  # the noise sd leaves out pixels beyond this many sd (the marker's)


class ImageError(ValueError):
    """The image cannot be tracked (wrong shape, type or size)."""


@dataclass(frozen=True)
class TrackerConfig:
    """Threshold (DN), weighting, half-size of the area of interest (px), minimum pixel count;
    for a faint marker the threshold as a fraction of its peak above the background and the
    noise floor in noise sd above it."""

    threshold: int = 20
    weighting: str = "intensity"
    roi_half_size: int = 32
    min_pixels: int = 3
    peak_fraction: float = 0.5
    noise_sigmas: float = 5.0

    def __post_init__(self) -> None:
        if not 0 <= self.threshold < 255:
            raise ValueError(f"threshold must be in [0, 255), got {self.threshold}")
        if self.weighting not in WEIGHTINGS:
            raise ValueError(f"weighting must be one of {WEIGHTINGS}, got '{self.weighting}'")
        if self.roi_half_size < 2:
            raise ValueError(f"roi_half_size must be >= 2 pixels, got {self.roi_half_size}")
        if self.min_pixels < 1:
            raise ValueError(f"min_pixels must be >= 1, got {self.min_pixels}")
        if not 0.0 <= self.peak_fraction < 1.0:
            raise ValueError(f"peak_fraction must be in [0, 1), got {self.peak_fraction}")
        if not (math.isfinite(self.noise_sigmas) and self.noise_sigmas >= 0.0):
            raise ValueError(f"noise_sigmas must be >= 0, got {self.noise_sigmas}")


@dataclass(frozen=True)
class Centroid:
    """Marker position in pixels ((0, 0) = centre of the top-left pixel); NaN when lost.
    `threshold`: the pixels above it counted (DN; below the configured one for a faint
    marker; -1 when lost)."""

    x: float
    y: float
    pixels: int
    searched_full_image: bool
    threshold: int = -1

    @property
    def lost(self) -> bool:
        """True when no marker was found."""
        return math.isnan(self.x)


LOST = Centroid(math.nan, math.nan, 0, True)


def dark_level(image: np.ndarray) -> tuple[float, float]:
    """(background, noise sd) in DN: the median of a grid of about NOISE_SAMPLES pixels and
    the rms deviation from it of those within CLIP_SIGMAS sd (iterated: the marker's pixels
    are left out)."""
    stride = max(1, math.isqrt(image.size // NOISE_SAMPLES))
    grid = image[stride // 2 :: stride, stride // 2 :: stride]
    counts = np.bincount(grid.ravel(), minlength=256).astype(float)  # a histogram of DN
    below = np.cumsum(counts)
    n = below[-1]
    # the median: the mean of the middle two values (of the middle one for an odd count)
    background = 0.5 * float(
        np.searchsorted(below, (n + 1) // 2) + np.searchsorted(below, n // 2 + 1)
    )
    dev = np.abs(np.arange(256) - background)
    sd = math.sqrt(float(counts @ dev**2) / n)
    for _ in range(3):
        kept = np.where(dev <= CLIP_SIGMAS * sd + 0.5, counts, 0.0)  # + 0.5 DN: a quantised
        sd = math.sqrt(float(kept @ dev**2) / float(kept.sum()))  # neighbour stays
    return background, sd


def centre_of_mass(
    image: np.ndarray,
    config: TrackerConfig,
    x0: int = 0,
    y0: int = 0,
    threshold: int | None = None,
) -> tuple[float, float, int] | None:
    """(x, y, count) of the pixels above threshold (default: the config's), offset by (x0, y0);
    None if too few."""
    t = config.threshold if threshold is None else threshold
    _, above = cv2.threshold(image, t, 255, cv2.THRESH_TOZERO)
    count = int(cv2.countNonZero(above))
    if count < config.min_pixels:
        return None
    m = cv2.moments(above, binaryImage=config.weighting == "binary")
    if m["m00"] <= 0.0:
        return None
    return x0 + m["m10"] / m["m00"], y0 + m["m01"] / m["m00"], count


class CentroidTracker:
    """Stateful tracker: the area of interest follows the last position."""

    def __init__(self, config: TrackerConfig | None = None) -> None:
        self.config = config or TrackerConfig()
        self.last: tuple[float, float] | None = None
        self._dark: tuple[float, float] | None = None  # this image's, measured when needed

    def reset(self) -> None:
        """Forget the last position (the next frame is searched whole)."""
        self.last = None

    @staticmethod
    def check(image: np.ndarray) -> np.ndarray:
        """The image as a 2-D uint8 array, or ImageError."""
        if not isinstance(image, np.ndarray) or image.ndim != 2 or image.dtype != np.uint8:
            shape = getattr(image, "shape", None)
            dtype = getattr(image, "dtype", type(image).__name__)
            raise ImageError(f"expected a 2-D uint8 (mono8) image, got {dtype} of shape {shape}")
        if image.size == 0:
            raise ImageError("empty image")
        return image

    def threshold_for(self, region: np.ndarray, image: np.ndarray) -> int:
        """The threshold (DN) for a region of the image: `threshold`, or for a region whose
        brightest pixel is below threshold / peak_fraction, peak_fraction of that peak above
        the background, at least the noise floor and at most `threshold`."""
        c = self.config
        peak = float(region.max())
        if c.peak_fraction == 0.0 or c.peak_fraction * peak >= c.threshold:
            return c.threshold  # the background is >= 0: the rule gives threshold
        if self._dark is None:
            self._dark = dark_level(image)
        background, sd = self._dark
        floor = background + c.noise_sigmas * sd
        level = max(floor, background + c.peak_fraction * (peak - background))
        return min(c.threshold, math.floor(level))

    def update(self, image: np.ndarray) -> Centroid:
        """Track the marker in this image."""
        img = self.check(image)
        self._dark = None
        h = self.config.roi_half_size
        if self.last is not None:
            cx, cy = int(round(self.last[0])), int(round(self.last[1]))
            x0, y0 = max(cx - h, 0), max(cy - h, 0)
            x1, y1 = min(cx + h + 1, img.shape[1]), min(cy + h + 1, img.shape[0])
            if x1 > x0 and y1 > y0:
                roi = img[y0:y1, x0:x1]
                t = self.threshold_for(roi, img)
                found = centre_of_mass(roi, self.config, x0, y0, t)
                if found is not None and not self._touches_edge(roi, t, x0, y0, x1, y1, img):
                    self.last = found[:2]
                    return Centroid(found[0], found[1], found[2], False, t)
        t = self.threshold_for(img, img)
        found = centre_of_mass(img, self.config, threshold=t)
        if found is None and t == self.config.threshold:
            # the few pixels above threshold (hot pixels: too few for a marker) set the peak;
            # without them the image may hold a faint marker
            rest = img.copy()
            rest[rest > t] = 0
            t_rest = self.threshold_for(rest, img)
            if t_rest < t:
                t, found = t_rest, centre_of_mass(rest, self.config, threshold=t_rest)
        if found is None:
            self.last = None
            return LOST
        self.last = found[:2]
        return Centroid(found[0], found[1], found[2], True, t)

    @staticmethod
    def _touches_edge(
        roi: np.ndarray, threshold: int, x0: int, y0: int, x1: int, y1: int, img: np.ndarray
    ) -> bool:
        """True when lit pixels reach a border of the area of interest that is not the image's."""
        lit = roi > threshold
        inner = [
            (x0 > 0, lit[:, 0]),
            (x1 < img.shape[1], lit[:, -1]),
            (y0 > 0, lit[0, :]),
            (y1 < img.shape[0], lit[-1, :]),
        ]
        return any(is_inner and bool(edge.any()) for is_inner, edge in inner)
