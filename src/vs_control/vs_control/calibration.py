"""The preliminary procedure of the paper: identify K_M and K_I from a few constant-command moves.

The motor is driven by +a, 0, -a, 0 for `frames` frames each. Then
- K_M from the encoder: eq. (2) with the command taking effect a delay d after its sample
  (the actuation delay of a live graph, a rig's latency): p[k+1] - p[k] = sum_i h_i u[k-i],
  least squares over lags 0 to half a move; K_M = fs sum_i h_i and d = T sum_i i h_i / sum_i h_i
  (a delay of (m + f) T puts (1 - f) T K_M on lag m and f T K_M on lag m + 1). Fitting lag 0
  alone, as eq. (2) reads, biased K_M low by the share of each move the delay shifts out of it
  (0.949 for K_M = 1 at 100 frames/s with a 6 ms delay);
- K_I from the image: the centroid is K_I (p[k] + p[k-1]) / 2 + c (eq. 1; the mean of the
  motion, so the half-frame lag does not bias the slope), least squares.
The residual rms says how well eq. (1) and (2) describe the rig.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vs_model.errors import ModelError


def calibration_commands(frames: int, amplitude: float) -> np.ndarray:
    """+a, 0, -a, 0, each `frames` long."""
    if frames < 3 or not amplitude > 0:
        raise ModelError("calibration needs frames >= 3 and amplitude > 0")
    a = amplitude
    return np.concatenate(
        [np.full(frames, a), np.zeros(frames), np.full(frames, -a), np.zeros(frames)]
    )


@dataclass(frozen=True)
class Calibration:
    """K_M (rad/s per unit command), K_I (pixels per rad), the fits' rms residuals and the
    measured actuation delay (s)."""

    motor_velocity_gain: float
    interaction_gain: float
    encoder_rms: float
    image_rms: float
    actuation_delay: float = 0.0  # s from a command's sample to its taking effect, measured

    def to_model_file(self, frame_rate: float) -> dict[str, object]:
        """A model-file mapping with the identified gains and the paper's camera."""
        return {
            "frame_rate": frame_rate,
            "motor_velocity_gain": self.motor_velocity_gain,
            "interaction_gain": self.interaction_gain,
            "effects": [{"effect": "exposure", "fraction": 1.0}],
        }


def motor_response(u: np.ndarray, p: np.ndarray, lags: int) -> tuple[np.ndarray, float]:
    """h_0..h_lags with p[k+1] - p[k] = sum_i h_i u[k-i], least squares over the frames where
    every term is finite, and the fit's rms residual (rad); ModelError without motion."""
    dp = np.diff(p)
    rows = np.arange(lags, dp.size)
    a = np.column_stack([u[rows - i] for i in range(lags + 1)])
    ok = np.isfinite(dp[rows]) & np.all(np.isfinite(a), axis=1)
    if not np.any(np.abs(a[ok]) > 0):
        raise ModelError("no motion commanded: cannot identify K_M")
    h, *_ = np.linalg.lstsq(a[ok], dp[rows][ok], rcond=None)
    return h, float(np.sqrt(np.mean((dp[rows][ok] - a[ok] @ h) ** 2)))


def estimate(
    u: np.ndarray, encoder: np.ndarray, centroid: np.ndarray, fs: float, lags: int | None = None
) -> Calibration:
    """Fit eq. (2), delayed, and eq. (1) to the recorded command, encoder and centroid (same
    frames); `lags` (default: an eighth of the frames, half a move, at least 2) bounds the
    delay the fit can see, in frames."""
    u, p, c = (np.asarray(x, dtype=float) for x in (u, encoder, centroid))
    if not (u.size == p.size == c.size) or u.size < 6:
        raise ModelError("command, encoder and centroid must have the same length (>= 6)")
    lags = max(2, u.size // 8) if lags is None else lags
    h, enc_rms = motor_response(u, p, min(lags, u.size - 3))
    k_m = float(h.sum()) * fs
    delay = float(np.arange(h.size) @ h / h.sum()) / fs
    mean_p = 0.5 * (p[1:] + p[:-1])
    cc = c[1:]
    ok = np.isfinite(cc) & np.isfinite(mean_p)
    if np.count_nonzero(ok) < 4 or np.ptp(mean_p[ok]) == 0:
        raise ModelError("the marker was not seen moving: cannot identify K_I")
    a = np.column_stack([mean_p[ok], np.ones(np.count_nonzero(ok))])
    (k_i, offset), *_ = np.linalg.lstsq(a, cc[ok], rcond=None)
    img_rms = float(np.sqrt(np.mean((cc[ok] - a @ np.array([k_i, offset])) ** 2)))
    return Calibration(k_m, float(k_i), enc_rms, img_rms, delay)
