"""Centroid of the illuminated pixels in an area of interest (the paper's vision algorithm).

Pixels above `threshold` count; their centre of mass is intensity-weighted (default) or binary,
computed with OpenCV image moments, to sub-pixel precision. The area of interest follows the
marker; when the marker is not in it the whole image is searched in the same frame, and when no
pixel is above threshold anywhere the marker is lost (NaN) until it returns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

WEIGHTINGS = ("intensity", "binary")


class ImageError(ValueError):
    """The image cannot be tracked (wrong shape, type or size)."""


@dataclass(frozen=True)
class TrackerConfig:
    """Threshold (DN), weighting, half-size of the area of interest (px), minimum pixel count."""

    threshold: int = 20
    weighting: str = "intensity"
    roi_half_size: int = 32
    min_pixels: int = 3

    def __post_init__(self) -> None:
        if not 0 <= self.threshold < 255:
            raise ValueError(f"threshold must be in [0, 255), got {self.threshold}")
        if self.weighting not in WEIGHTINGS:
            raise ValueError(f"weighting must be one of {WEIGHTINGS}, got '{self.weighting}'")
        if self.roi_half_size < 2:
            raise ValueError(f"roi_half_size must be >= 2 pixels, got {self.roi_half_size}")
        if self.min_pixels < 1:
            raise ValueError(f"min_pixels must be >= 1, got {self.min_pixels}")


@dataclass(frozen=True)
class Centroid:
    """Marker position in pixels ((0, 0) = centre of the top-left pixel); NaN when lost."""

    x: float
    y: float
    pixels: int
    searched_full_image: bool

    @property
    def lost(self) -> bool:
        """True when no marker was found."""
        return math.isnan(self.x)


LOST = Centroid(math.nan, math.nan, 0, True)


def centre_of_mass(
    image: np.ndarray, config: TrackerConfig, x0: int = 0, y0: int = 0
) -> tuple[float, float, int] | None:
    """(x, y, count) of the pixels above threshold, offset by (x0, y0); None if too few."""
    _, above = cv2.threshold(image, config.threshold, 255, cv2.THRESH_TOZERO)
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

    def update(self, image: np.ndarray) -> Centroid:
        """Track the marker in this image."""
        img = self.check(image)
        h = self.config.roi_half_size
        if self.last is not None:
            cx, cy = int(round(self.last[0])), int(round(self.last[1]))
            x0, y0 = max(cx - h, 0), max(cy - h, 0)
            x1, y1 = min(cx + h + 1, img.shape[1]), min(cy + h + 1, img.shape[0])
            if x1 > x0 and y1 > y0:
                found = centre_of_mass(img[y0:y1, x0:x1], self.config, x0, y0)
                if found is not None and not self._touches_edge(found, x0, y0, x1, y1, img):
                    self.last = found[:2]
                    return Centroid(found[0], found[1], found[2], False)
        found = centre_of_mass(img, self.config)
        if found is None:
            self.last = None
            return LOST
        self.last = found[:2]
        return Centroid(found[0], found[1], found[2], True)

    def _touches_edge(
        self, found: tuple[float, float, int], x0: int, y0: int, x1: int, y1: int, img: np.ndarray
    ) -> bool:
        """True when lit pixels reach a border of the area of interest that is not the image's."""
        roi = img[y0:y1, x0:x1] > self.config.threshold
        inner = [
            (x0 > 0, roi[:, 0]),
            (x1 < img.shape[1], roi[:, -1]),
            (y0 > 0, roi[0, :]),
            (y1 < img.shape[0], roi[-1, :]),
        ]
        return any(is_inner and bool(edge.any()) for is_inner, edge in inner)
