"""Frame sources for the camera node: an OpenCV device, a video file, or an image folder.

Every frame comes out as a 2-D uint8 (mono8) array with its capture instant: for a device, the
wall-clock time when the grab returned (the end of the exposure for most drivers, to within the
driver's transfer time); for a file or folder, the start time plus k / frame rate.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

IMAGE_SUFFIXES = (".png", ".pgm", ".bmp", ".tif", ".tiff", ".jpg", ".jpeg")


class SourceError(Exception):
    """The source cannot be opened or read."""


def to_mono8(frame: np.ndarray) -> np.ndarray:
    """Any OpenCV frame (gray, BGR, BGRA, 16-bit) as 2-D uint8."""
    if frame.dtype == np.uint16:
        frame = (frame >> 8).astype(np.uint8)
    elif frame.dtype != np.uint8:
        frame = cv2.normalize(frame, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    if frame.ndim == 3 and frame.shape[2] == 3:
        return cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
    if frame.ndim == 3 and frame.shape[2] == 4:
        return cv2.cvtColor(frame, cv2.COLOR_BGRA2GRAY)
    if frame.ndim == 3 and frame.shape[2] == 1:
        return frame[:, :, 0]
    return np.ascontiguousarray(frame)


@dataclass(frozen=True)
class Capture:
    """One frame and its capture instant (s since the epoch)."""

    image: np.ndarray
    stamp: float
    index: int


@dataclass
class DeviceReport:
    """What the device did with the requested settings."""

    frame_rate_requested: float
    frame_rate_reported: float
    exposure_requested: float
    exposure_reported: float

    def lines(self) -> list[str]:
        """Human-readable lines, one per setting."""
        out = []
        if self.frame_rate_requested > 0:
            ok = abs(self.frame_rate_reported - self.frame_rate_requested) < 1e-3 * max(
                self.frame_rate_requested, 1.0
            )
            out.append(
                f"frame rate: requested {self.frame_rate_requested:g} Hz, device reports "
                f"{self.frame_rate_reported:g} Hz" + ("" if ok else " (not applied)")
            )
        if self.exposure_requested > 0:
            out.append(
                f"exposure: requested {self.exposure_requested:g} s, device reports "
                f"{self.exposure_reported:g} (driver units)"
            )
        return out


class Source:
    """Iterate over captures; `close()` releases the device."""

    frame_rate: float = 0.0
    report: DeviceReport | None = None
    live: bool = False

    def __iter__(self) -> Iterator[Capture]:
        raise NotImplementedError

    def close(self) -> None:
        """Release what the source holds."""


class FolderSource(Source):
    """Images of a folder in name order, at `frame_rate`."""

    def __init__(self, folder: Path, frame_rate: float) -> None:
        self.files = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        if not self.files:
            raise SourceError(f"no images ({', '.join(IMAGE_SUFFIXES)}) in folder {folder}")
        if frame_rate <= 0:
            raise SourceError("an image folder needs a frame_rate > 0")
        self.frame_rate = frame_rate

    def __iter__(self) -> Iterator[Capture]:
        t0 = time.time()
        for k, path in enumerate(self.files):
            img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
            if img is None:
                raise SourceError(f"cannot read image {path}")
            yield Capture(to_mono8(img), t0 + k / self.frame_rate, k)


class CaptureSource(Source):
    """cv2.VideoCapture on a device (index or path) or a video file."""

    def __init__(self, spec: str, frame_rate: float, exposure: float) -> None:
        path = Path(spec)
        self.live = spec.isdigit() or spec.startswith("/dev/")
        if not self.live and not path.is_file():
            raise SourceError(f"no such video file or device: {spec}")
        target: int | str = int(spec) if spec.isdigit() else spec
        self.cap = cv2.VideoCapture(target, cv2.CAP_V4L2 if self.live else cv2.CAP_ANY)
        if not self.cap.isOpened():
            raise SourceError(f"cannot open {'device' if self.live else 'video'} {spec}")
        if self.live:
            if frame_rate > 0:
                self.cap.set(cv2.CAP_PROP_FPS, frame_rate)
            if exposure > 0:
                self.cap.set(cv2.CAP_PROP_AUTO_EXPOSURE, 1)  # manual on V4L2
                self.cap.set(cv2.CAP_PROP_EXPOSURE, exposure * 1e4)  # V4L2: 100 us units
            self.report = DeviceReport(
                frame_rate,
                self.cap.get(cv2.CAP_PROP_FPS),
                exposure,
                self.cap.get(cv2.CAP_PROP_EXPOSURE),
            )
            self.frame_rate = self.cap.get(cv2.CAP_PROP_FPS) or frame_rate
        else:
            file_rate = self.cap.get(cv2.CAP_PROP_FPS) or 0.0
            self.frame_rate = frame_rate if frame_rate > 0 else file_rate
            if self.frame_rate <= 0:
                raise SourceError(f"{spec} has no frame rate: set frame_rate")

    def __iter__(self) -> Iterator[Capture]:
        t0 = time.time()
        k = 0
        while True:
            ok = self.cap.grab()
            now = time.time()
            if not ok:
                return
            ok, frame = self.cap.retrieve()
            if not ok or frame is None:
                return
            stamp = now if self.live else t0 + k / self.frame_rate
            yield Capture(to_mono8(frame), stamp, k)
            k += 1

    def close(self) -> None:
        self.cap.release()


def open_source(spec: str, frame_rate: float = 0.0, exposure: float = 0.0) -> Source:
    """A device index ('0'), a device path ('/dev/video0'), a video file or an image folder."""
    if not spec:
        raise SourceError("no source given (device index, /dev/videoN, video file or folder)")
    path = Path(spec)
    if path.is_dir():
        return FolderSource(path, frame_rate)
    return CaptureSource(spec, frame_rate, exposure)
