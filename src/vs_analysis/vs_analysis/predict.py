"""What a model predicts for a recorded identification, at the measured points.

Linear models: the exact frequency responses of `LoopModel.camera()` and `.motor()`. Models with
static maps (effects overriding `map_command`, `map_encoder` or `map_image`, such as a dead
zone, an asymmetric gain, saturation, encoder quantisation, projection): the measured input is
run through the model in the time domain and the prediction is measured with the same
estimator as the data (`frequency.response`, same segments), so amplitude dependence and the
describing-function gain come out as they do on the rig.

The time-domain predictions (`predicted_motion`, `predicted_centroid`) also give the overlay in
the report. The motor path is simulated from the measured command, restarted at each segment from
the measured encoder (an open-loop integrator would drift).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vs_model.loop import LoopModel
from vs_model.transfer import DiscreteTransfer

from .frequency import ByIdentity, Point, Segment, response
from .multisine import Layout, bla, points

_FILLED: ByIdentity[np.ndarray] = ByIdentity(4)


def _filled(x: np.ndarray) -> np.ndarray:
    """Missing samples held at the last value (what a ZOH driver does with a lost command);
    read-only, kept while x is among the last few arrays (ByIdentity)."""
    out = _FILLED.get(x, (), lambda: _hold_last(x))
    out.flags.writeable = False
    return out


def _hold_last(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=float).copy()
    ok = np.isfinite(x)
    if not ok.any():
        return np.zeros_like(x)
    idx = np.where(ok, np.arange(x.size), 0)
    np.maximum.accumulate(idx, out=idx)
    x = x[idx]
    x[: np.argmax(ok)] = x[np.argmax(ok)]
    return x


def predicted_motion(
    model: LoopModel, command: np.ndarray, encoder: np.ndarray, segs: list[Segment]
) -> tuple[np.ndarray, np.ndarray]:
    """Encoder reading and exposure-averaged position (rad, centroid / K_I) predicted from the
    measured command, segment by segment (NaN outside segments); each segment starts from the
    position whose predicted readings match the measured ones on average."""
    u = model.map_command(_filled(command))
    h_enc = model.motor()
    h_img = model.centroid() * (1.0 / model.small_signal_interaction())
    enc = _filled(encoder)
    out_enc, out_img = np.full(u.size, np.nan), np.full(u.size, np.nan)
    for s in segs:
        a, b = s.crossings[0], min(s.crossings[-1] + 1, u.size)
        moved = h_enc.filter_stable(u[a:b])
        x0 = float(np.mean(enc[a:b] - moved))  # the start position that fits the readings best
        out_enc[a:b] = model.map_encoder(x0 + moved)
        out_img[a:b] = x0 + h_img.filter_stable(u[a:b])
    return out_enc, out_img


def predicted_centroid(model: LoopModel, encoder: np.ndarray) -> np.ndarray:
    """Centroid (px, about the mean) predicted from the measured encoder by the camera model."""
    enc = _filled(encoder)
    centre = float(np.mean(enc))
    k_i = model.small_signal_interaction()
    img = k_i * (enc - centre)
    if model.has_maps("map_image"):  # the image maps composed as the simulator composes them
        img = model.image_position(enc)[0] - model.image_position(np.array(centre))[0]
    return model.camera().filter_stable(img / k_i) * k_i


@dataclass
class Prediction:
    """The model's complex responses at the measured camera and motor points."""

    camera: np.ndarray
    motor: np.ndarray
    # 2nd and 3rd harmonics of the output relative to f, shape (points, 2); zero when linear
    camera_harmonics: np.ndarray | None = None
    motor_harmonics: np.ndarray | None = None


def _match(points: list[Point], predicted: list[Point]) -> tuple[np.ndarray, np.ndarray]:
    by_segment = {p.start: p for p in predicted}
    h = np.array([by_segment[p.start].h if p.start in by_segment else np.nan + 0j for p in points])
    harm = np.array(
        [
            (by_segment[p.start].harmonic2, by_segment[p.start].harmonic3)
            if p.start in by_segment
            else (np.nan, np.nan)
            for p in points
        ]
    ).reshape(-1, 2)
    return h, harm


def _linear_harmonics(h: DiscreteTransfer, points: list[Point], fs: float) -> np.ndarray:
    """A linear path passes the input's harmonics through: |H(nf) / H(f)| times the input's."""
    f = np.array([p.f_hz for p in points])
    if f.size == 0:
        return np.zeros((0, 2))
    resp = h.frequency_response(np.concatenate([f, 2 * f, 3 * f])).reshape(3, -1)
    ins = np.array([(p.input_harmonic2, p.input_harmonic3) for p in points]).reshape(-1, 2)
    ratio = np.abs(resp[1:] / resp[0]).T  # (points, 2)
    return np.where(np.column_stack([2 * f, 3 * f]) < fs / 2, ratio * ins, 0.0)


def predict(
    model: LoopModel,
    fs: float,
    camera: list[Point],
    motor: list[Point],
    series: tuple[np.ndarray, np.ndarray, np.ndarray, list[Segment]] | None = None,
    layout: Layout | None = None,
) -> Prediction:
    """Model responses at the measured points; `series` = (encoder, centroid, command,
    segments) is needed when the model has static maps, and a multisine's `layout` (its
    realisations are then the segments) to measure the prediction as the data was."""

    def measured(u: np.ndarray, y: np.ndarray, segs: list[Segment]) -> list[Point]:
        if layout is not None:
            return points(bla(u, y, layout, fs), layout)
        return response(u, y, segs, fs, uncertainty=False)

    model = model.with_frame_rate(fs)
    cam = model.camera().frequency_response([p.f_hz for p in camera])
    mot = model.motor().frequency_response([p.f_hz for p in motor])
    cam_h = _linear_harmonics(model.camera(), camera, fs)
    mot_h = _linear_harmonics(model.motor(), motor, fs)
    if series is not None:
        enc, _, cmd, segs = series
        if model.has_maps("map_command", "map_encoder"):
            x, img = predicted_motion(model, cmd, enc, segs)
            mot, mot_h = _match(motor, measured(cmd, x, segs))
            if model.has_maps("map_encoder"):  # the encoder is no longer the true motion
                cam, cam_h = _match(camera, measured(x, img, segs))
        if model.has_maps("map_image"):
            c = predicted_centroid(model, enc)
            cam, cam_h = _match(camera, measured(enc, c, segs))
            cam = cam / model.small_signal_interaction()
    return Prediction(np.asarray(cam), np.asarray(mot), cam_h, mot_h)
