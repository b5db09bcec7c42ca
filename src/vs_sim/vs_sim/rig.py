"""The simulated rig: a continuous-time actuator carrying a marker, an exposing camera, an encoder.

The physics comes from a vs_model `LoopModel` (its effects are the rig's truth): the motor's
continuous motion (K_M, `motor_gain`, `motor_lag`), the command maps (`dead_zone`,
`asymmetric_gain`, `saturation`), the exposure window (`exposure`, `delay`, `rolling_shutter`
row by row), the encoder (`encoder_quantization`), the image mapping (K_I or `projection`) and
`frame_delay` (the driver stamps and delivers a frame that many frames after its exposure).

Timeline: frame k is sampled at t_k = k T. The encoder reads the position at t_k; the image of
frame k integrates the marker over [t_k - lag - D, t_k - lag]. A command takes effect at the time
the caller gives (lockstep: t_k + compute_delay; realtime: its arrival), held until the next.
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from vs_model.effects import RollingShutter
from vs_model.errors import ModelError
from vs_model.loop import LoopModel

from .render import Sensor, SensorConfig


@dataclass(frozen=True)
class Frame:
    """One frame of the rig: what the camera and the encoder deliver, and the ground truth."""

    index: int
    stamp: float  # s, sampling instant of the delivered frame
    image: np.ndarray  # uint8 (height, width)
    encoder: float  # rad (m for a linear stage), quantised
    true_position: float  # rad, at the sampling instant
    true_pixel: tuple[float, float]  # (x, y) of the marker at the sampling instant
    exposure_mean_pixel: tuple[float, float]  # mean (x, y) over the exposure of this image


class SimRig:
    """Advance frame by frame; commands are events on the continuous timeline."""

    def __init__(
        self,
        model: LoopModel,
        sensor: SensorConfig | None = None,
        initial_position: float = 0.0,
        centre: tuple[float, float] | None = None,
        seed: int = 0,
        samples_per_sigma: float = 5.0,
        board_watchdog: float = 0.0,
    ) -> None:
        if not board_watchdog >= 0.0:
            raise ModelError(f"board_watchdog must be >= 0 s, got {board_watchdog}")
        self.model = model
        self.board_watchdog = float(board_watchdog)
        self.board_stops = 0  # times the motor board's own watchdog zeroed the drive
        self.last_board_stop: tuple[float, float] | None = None  # (last command, stop), s
        self.sensor = Sensor(sensor or SensorConfig(), seed)
        c = self.sensor.config
        self.centre = centre or ((c.width - 1) / 2.0, (c.height - 1) / 2.0)
        self.period = model.period
        self.motion = model.motion()
        self.k_i = model.interaction_gain
        rolling = model.effect("rolling_shutter")
        self.rolling: RollingShutter | None = rolling  # type: ignore[assignment]
        base = model.without_effect("rolling_shutter").exposure_window()
        self.end_lag, self.duration = base.end_lag, base.duration
        self.frame_lag = model.frame_lag()
        self.samples_per_sigma = samples_per_sigma
        radius = model.effect("projection")
        self._px_per_drive = model.motor_parameters().velocity_gain * (
            radius["radius"] if radius is not None else abs(self.k_i)
        )
        x0 = np.zeros(self.motion.order)
        x0[0] = initial_position  # position is the first state
        self._seg_t: list[float] = [-math.inf]
        self._seg_x: list[np.ndarray] = [x0]
        self._seg_u: list[float] = [0.0]
        self._pending: list[tuple[float, float]] = []
        self._held = 0.0  # the command the board applied last (from _seg_t[-1] on)
        self._frames: deque[np.ndarray] = deque()
        self.k = -1

    # Commands.
    def drive(self, command: float) -> float:
        """The effective drive of a command after the nonlinear command maps."""
        u = np.asarray(float(command))
        for e in self.model.effects:
            u = e.map_command(u)
        return float(u)

    def command(self, u: float, at: float) -> None:
        """Apply command u from time `at` (s) on; times before the last applied event are moved
        up to it (the past cannot change)."""
        if not math.isfinite(u):
            raise ModelError(f"command must be finite, got {u}")
        bisect.insort(self._pending, (float(at), float(u)))

    def respond(self, u: float) -> None:
        """Apply u as the command computed from the current frame (lockstep timing):
        from t_k + compute_delay on."""
        self.command(u, self.k * self.period + self.model.command_lag())

    def _board_expiry(self) -> float:
        """When the board's watchdog zeroes a non-zero drive nobody renewed (inf: never)."""
        on = self.board_watchdog > 0.0 and self._held != 0.0
        return self._seg_t[-1] + self.board_watchdog if on else math.inf

    def _apply_pending(self, until: float) -> None:
        while True:
            due = self._pending[0][0] if self._pending else math.inf
            expiry = self._board_expiry()
            if expiry <= until and expiry < due:
                # the motor board's own watchdog: no command line for board_watchdog s
                self.last_board_stop = (self._seg_t[-1], expiry)
                self.board_stops += 1
                t, u = expiry, 0.0
            elif due <= until:
                t, u = self._pending.pop(0)
            else:
                return
            self._held = u
            t = max(t, self._seg_t[-1])
            x = self._state_at(t)
            self._seg_t.append(t)
            self._seg_x.append(x)
            self._seg_u.append(self.drive(u))

    def _state_at(self, t: float) -> np.ndarray:
        i = len(self._seg_t) - 1
        tau = 0.0 if self._seg_t[i] == -math.inf else t - self._seg_t[i]
        xs, _ = self.motion.propagate(self._seg_x[i], self._seg_u[i], np.array([tau]))
        return xs[0]

    def positions(self, times: np.ndarray) -> np.ndarray:
        """True positions at the given times (s), all before the next pending event."""
        times = np.asarray(times, dtype=float)
        flat = times.ravel()
        seg = np.searchsorted(self._seg_t, flat, side="right") - 1
        lo, hi = int(seg.min()), int(seg.max())
        if lo == hi:
            return self._propagate(lo, flat).reshape(times.shape)
        out = np.empty(flat.size)
        for i in range(lo, hi + 1):
            sel = seg == i
            if sel.any():
                out[sel] = self._propagate(i, flat[sel])
        return out.reshape(times.shape)

    def _propagate(self, i: int, times: np.ndarray) -> np.ndarray:
        t0 = self._seg_t[i]
        taus = times - t0 if t0 != -math.inf else np.zeros_like(times)
        return self.motion.propagate(self._seg_x[i], self._seg_u[i], taus)[1]

    # Geometry.
    def to_pixels(self, position: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Image (x, y) of the marker for arm positions."""
        position = np.asarray(position, dtype=float)
        x = self.k_i * position
        y = np.zeros_like(x)
        for e in self.model.effects:
            if e.name == "projection":
                x = e.map_image(position, self.k_i)
                y = e.map_image_row(position)
        return self.centre[0] + x, self.centre[1] + y

    def _exposure_instants(self, t_k: float, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Instants spread over the exposure, and their weights (summing to 1).

        The window is split where a command takes effect, each piece getting instants in
        proportion to its length: the motion is smooth inside a piece (linear for the
        integrator), so the midpoint rule there is exact for the mean position. With a rolling
        shutter the instants have one row per image row, shape (rows, N).
        """
        b = t_k - self.end_lag
        a = b - self.duration
        if self.duration == 0.0:
            times, weights = np.array([b]), np.ones(1)
        else:
            cuts = [t for t in self._seg_t if a < t < b]
            edges = np.array([a, *cuts, b])
            lengths = np.diff(edges)
            counts = np.maximum(2, np.round(n * lengths / self.duration).astype(int))
            times = np.concatenate(
                [e0 + (np.arange(c) + 0.5) * (ln / c) for e0, ln, c in zip(edges, lengths, counts)]
            )
            weights = np.repeat(lengths / (counts * self.duration), counts)
        if self.rolling is None:
            return times, weights
        rows = np.arange(self.sensor.config.height)
        return times[None, :] - np.asarray(self.rolling.row_lag(rows))[:, None], weights

    def _instants(self, t_k: float) -> int:
        """How many instants keep the spot's step below sigma / samples_per_sigma.

        The path is bounded by the fastest drive acting during the exposure (the velocity never
        exceeds K_M |u|, with or without a lag) times the pixels per rad.
        """
        if self.duration == 0.0:
            return 1
        b = t_k - self.end_lag
        a = b - self.duration - (float(self.rolling.row_lag(0.0)) if self.rolling else 0.0)
        i0 = max(int(np.searchsorted(self._seg_t, a, side="right")) - 1, 0)
        u_max = max(abs(u) for u in self._seg_u[i0:])
        path = u_max * self._px_per_drive * self.duration
        step = self.sensor.config.spot_sigma / self.samples_per_sigma
        return int(min(max(16, math.ceil(path / step)), 2048))

    def advance(self) -> Frame:
        """Produce the next frame (encoder and image at t_k = k T)."""
        self.k += 1
        t_k = self.k * self.period
        self._apply_pending(t_k)
        times, weights = self._exposure_instants(t_k, self._instants(t_k))
        both = self.positions(np.append(times.ravel(), t_k))
        xs, ys = self.to_pixels(both[:-1].reshape(times.shape))
        image = self.sensor.render(xs, ys, weights)
        p_k = float(both[-1])
        enc = np.asarray(p_k)
        for e in self.model.effects:
            enc = e.map_encoder(enc)
        px, py = self.to_pixels(np.array([p_k]))
        mean_px = (
            float(np.sum(xs * weights, axis=-1).mean()),
            float(np.sum(ys * weights, axis=-1).mean()),
        )
        self._frames.append(image)
        delivered = self._frames.popleft() if len(self._frames) > self.frame_lag else None
        if delivered is None:
            delivered = self.sensor.blank()
        self._prune(t_k)
        return Frame(self.k, t_k, delivered, float(enc), p_k, (float(px[0]), float(py[0])), mean_px)

    def _prune(self, t_k: float) -> None:
        """Forget motion segments no exposure window can reach any more."""
        reach = self.end_lag + self.duration + self.period
        if self.rolling is not None:
            reach += float(self.rolling.row_lag(0.0))
        keep_from = t_k - reach
        while len(self._seg_t) > 2 and self._seg_t[1] <= keep_from:
            del self._seg_t[0], self._seg_x[0], self._seg_u[0]
