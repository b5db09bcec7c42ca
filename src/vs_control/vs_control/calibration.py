"""The preliminary procedure of the paper: identify K_M and K_I from a few constant-command moves.

The motor is driven by +a, 0, -a, 0 for `frames` frames each. Then
- K_M from the encoder: p[k+1] - p[k] = T K_M u[k] (eq. 2), least squares over all frames;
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
    """K_M (rad/s per unit command), K_I (pixels per rad) and the fits' rms residuals."""

    motor_velocity_gain: float
    interaction_gain: float
    encoder_rms: float
    image_rms: float

    def to_model_file(self, frame_rate: float) -> dict[str, object]:
        """A model-file mapping with the identified gains and the paper's camera."""
        return {
            "frame_rate": frame_rate,
            "motor_velocity_gain": self.motor_velocity_gain,
            "interaction_gain": self.interaction_gain,
            "effects": [{"effect": "exposure", "fraction": 1.0}],
        }


def estimate(u: np.ndarray, encoder: np.ndarray, centroid: np.ndarray, fs: float) -> Calibration:
    """Fit eq. (2) and eq. (1) to the recorded command, encoder and centroid (same frames)."""
    u, p, c = (np.asarray(x, dtype=float) for x in (u, encoder, centroid))
    if not (u.size == p.size == c.size) or u.size < 6:
        raise ModelError("command, encoder and centroid must have the same length (>= 6)")
    dp = np.diff(p)
    uu = u[:-1]
    ok = np.isfinite(dp) & np.isfinite(uu)
    if not np.any(np.abs(uu[ok]) > 0):
        raise ModelError("no motion commanded: cannot identify K_M")
    k_m = float(uu[ok] @ dp[ok] / (uu[ok] @ uu[ok])) * fs
    enc_rms = float(np.sqrt(np.mean((dp[ok] - uu[ok] * k_m / fs) ** 2)))
    mean_p = 0.5 * (p[1:] + p[:-1])
    cc = c[1:]
    ok = np.isfinite(cc) & np.isfinite(mean_p)
    if np.count_nonzero(ok) < 4 or np.ptp(mean_p[ok]) == 0:
        raise ModelError("the marker was not seen moving: cannot identify K_I")
    a = np.column_stack([mean_p[ok], np.ones(np.count_nonzero(ok))])
    (k_i, offset), *_ = np.linalg.lstsq(a, cc[ok], rcond=None)
    img_rms = float(np.sqrt(np.mean((cc[ok] - a @ np.array([k_i, offset])) ** 2)))
    return Calibration(k_m, float(k_i), enc_rms, img_rms)
