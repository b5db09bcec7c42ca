"""The simulated rig: a continuous-time actuator carrying a marker, an exposing camera, an encoder.

The physics comes from a vs_model `LoopModel` (its effects are the rig's truth), each piece
composed there from the effects' hooks: the motor's continuous motion (`motion`), the command
maps (`map_command`), the exposure window every row shares (`frame_exposure_window`) and each
row's own lag (`row_lag`, a rolling shutter), the encoder (`map_encoder`), the image mapping
(`image_position`: K_I, or the effects' image maps in turn) and `frame_lag` (the driver stamps
and delivers a frame that many frames after its exposure).

Timeline: frame k is sampled at t_k = k T. The encoder reads the position at t_k; the image of
frame k integrates the marker over [t_k - lag - D, t_k - lag]. A command takes effect at the time
the caller gives (lockstep: t_k + compute_delay; realtime: its arrival), held until the next.
Like a real camera the rig keeps time: frames the caller cannot take are skipped (not rendered),
while the motion goes on.

Rendering: for the integrator under a global shutter without an image map the marker moves
straight along a row at constant speed between commands, and the image is the exposure integral
in closed form (`Sensor.render_path`); otherwise it is the midpoint rule over instants spread
over the exposure (`Sensor.render`).
"""

from __future__ import annotations

import bisect
import math
import operator
from collections import deque
from dataclasses import dataclass

import numpy as np

from vs_model.effects import EncoderQuantization, parse_effect
from vs_model.errors import ModelError
from vs_model.loop import LoopModel
from vs_model.testbed import TESTBED

from .render import Sensor, SensorConfig

RIG = TESTBED  # the simulated rig's constants (vs_model.testbed)


def rig_model(
    base: LoopModel, effects: list[str] | tuple[str, ...] = (), encoder_counts: int | None = None
) -> LoopModel:
    """The rig's physics: `base` with the rig's encoder (`encoder_counts`, default RIG's; 0:
    an ideal encoder) unless `base` has one, then `effects` (NAME:PARAM=VALUE strings), each
    added or replacing the effect of its name. The sim node and the offline rig both build
    their physics here, so the same effects give the same experiment."""
    counts = RIG.encoder_counts if encoder_counts is None else encoder_counts
    model = base
    if counts > 0 and not any(e.name == EncoderQuantization.name for e in base.effects):
        model = model.with_effect(EncoderQuantization(counts=counts))
    for spec in filter(None, (e.strip() for e in effects)):
        model = model.with_effect(parse_effect(spec))
    return model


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
        self.skipped = 0  # frames passed over by advance(index), never rendered
        self.sensor = Sensor(sensor or SensorConfig(), seed)
        c = self.sensor.config
        self.centre = centre or ((c.width - 1) / 2.0, (c.height - 1) / 2.0)
        self.period = model.period
        self._command_lag = model.command_lag()
        self.motion = model.motion()
        # the paper's integrator x' = K_M u: x(tau) = x0 + K_M u tau, exact (a fast path)
        m = self.motion
        self._integrator = m.order == 1 and not np.any(m.a)
        self._b, self._c = float(m.b.ravel()[0]), float(m.c.ravel()[0])
        self.k_i = model.interaction_gain
        # a row-by-row exposure (rolling shutter): each image row's own lag, s
        self._rolling = model.has_maps("row_lag")
        rows = np.arange(self.sensor.config.height, dtype=float)
        self._row_lags = np.asarray(model.row_lag(rows)) if self._rolling else np.zeros(0)
        self._row_lag0 = max(float(np.max(self._row_lags)), 0.0) if self._rolling else 0.0
        base = model.frame_exposure_window()
        self.end_lag, self.duration = base.end_lag, base.duration
        self.frame_lag = model.frame_lag()
        self.samples_per_sigma = samples_per_sigma
        self._px_per_drive = model.motor_parameters().velocity_gain * abs(
            model.small_signal_interaction()
        )
        self._command_maps = model.has_maps("map_command")
        self._encoder_maps = model.has_maps("map_encoder")
        # an effect mapping the arm into the image (projection, a user's lens model)
        self._image_maps = model.has_maps("map_image", "map_image_row")
        # straight motion along a row, one exposure window: the image in closed form
        self._linear_path = self._integrator and not self._rolling and not self._image_maps
        self._halves: dict[int, np.ndarray] = {}  # n -> (0.5, 1.5, ..., n - 0.5)
        x0 = np.zeros(self.motion.order)
        x0[0] = initial_position  # position is the first state
        self._seg_t: list[float] = [-math.inf]
        self._seg_x: list[np.ndarray] = [x0]
        self._seg_u: list[float] = [0.0]
        self._pending: list[tuple[float, float]] = []
        self._held = 0.0  # the command the board applied last (from _seg_t[-1] on)
        self._exposed: deque[tuple[int, np.ndarray]] = deque()  # awaiting delivery (frame_delay)
        self.k = -1

    def switched(self, model: LoopModel) -> SimRig:
        """A rig with `model`'s physics that goes on from this one's state at the next frame:
        the motion, the commands pending and held, the frames awaiting delivery, the sensor and
        its noise stream (ModelError if the frame rate or the motion's order changes: an
        effect adding motor dynamics cannot switch mid-run)."""
        if model.frame_rate != self.model.frame_rate:
            raise ModelError("the physics can switch mid-run only at the same frame rate")
        new = SimRig(
            model, self.sensor.config, centre=self.centre, board_watchdog=self.board_watchdog
        )
        if new.motion.order != self.motion.order:
            raise ModelError(
                "the new physics changes the motion's order (motor dynamics): it cannot switch"
                " mid-run"
            )
        new.sensor = self.sensor
        new.samples_per_sigma = self.samples_per_sigma
        for name in ("k", "skipped", "board_stops", "last_board_stop", "_held"):
            setattr(new, name, getattr(self, name))
        new._seg_t, new._seg_x, new._seg_u = list(self._seg_t), list(self._seg_x), list(self._seg_u)
        new._pending = list(self._pending)
        new._exposed = self._exposed.copy()
        return new

    # Commands.
    def drive(self, command: float) -> float:
        """The effective drive of a command after the nonlinear command maps."""
        if not self._command_maps:
            return float(command)
        return float(self.model.map_command(np.asarray(float(command))))

    def command(self, u: float, at: float) -> None:
        """Apply command u from time `at` (s) on; times before the last applied event are moved
        up to it (the past cannot change)."""
        if not math.isfinite(u):
            raise ModelError(f"command must be finite, got {u}")
        bisect.insort(self._pending, (float(at), float(u)))

    def respond(self, u: float) -> None:
        """Apply u as the command computed from the current frame (lockstep timing):
        from t_k + compute_delay on."""
        self.command(u, self.k * self.period + self._command_lag)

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
        if self._integrator:
            return np.array([self._seg_x[i][0] + tau * (self._b * self._seg_u[i])])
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
        if self._integrator:
            return (self._seg_x[i][0] + taus * (self._b * self._seg_u[i])) * self._c
        return self.motion.propagate(self._seg_x[i], self._seg_u[i], taus)[1]

    # Geometry.
    def to_pixels(self, position: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Image (x, y) of the marker for arm positions."""
        position = np.asarray(position, dtype=float)
        if not self._image_maps:
            return self.centre[0] + self.k_i * position, np.full(position.shape, self.centre[1])
        x, y = self.model.image_position(position)
        return self.centre[0] + x, self.centre[1] + y

    def _half(self, n: int) -> np.ndarray:
        """(0.5, 1.5, ..., n - 0.5), cached."""
        h = self._halves.get(n)
        if h is None:
            h = self._halves[n] = np.arange(n) + 0.5
        return h

    def _pieces(self, t_k: float, n: int) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        """The exposure window split where a command takes effect: the motion segment of the
        first piece (the others follow it one by one), then the pieces' start times, lengths
        (s) and instant counts, in proportion to their lengths (at least 2)."""
        b = t_k - self.end_lag
        a = b - self.duration
        st = self._seg_t
        i0 = bisect.bisect_right(st, a) - 1
        i1 = bisect.bisect_left(st, b, i0 + 1)
        if i1 == i0 + 1:  # one piece
            ln = b - a
            return (
                i0,
                np.array([a]),
                np.array([ln]),
                np.array([max(2, round(n * ln / self.duration))]),
            )
        edges = np.array([a, *st[i0 + 1 : i1], b])
        lengths = edges[1:] - edges[:-1]
        counts = np.maximum(2, np.round(n * lengths / self.duration).astype(int))
        return i0, edges[:-1], lengths, counts

    def _instants_of(
        self, starts: np.ndarray, lengths: np.ndarray, counts: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Midpoint instants of the pieces and their weights (summing to 1)."""
        if counts.size == 1:
            c = int(counts[0])
            times = starts[0] + self._half(c) * (lengths[0] / c)
            return times, np.full(c, lengths[0] / (c * self.duration))
        times = np.concatenate(
            [e0 + self._half(c) * (ln / c) for e0, ln, c in zip(starts, lengths, counts.tolist())]
        )
        return times, np.repeat(lengths / (counts * self.duration), counts)

    def _exposure_instants(self, t_k: float, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Instants spread over the exposure, and their weights (summing to 1).

        The window is split where a command takes effect, each piece getting instants in
        proportion to its length: the motion is smooth inside a piece (linear for the
        integrator), so the midpoint rule there is exact for the mean position. With a rolling
        shutter the instants have one row per image row, shape (rows, N).
        """
        if self.duration == 0.0:
            times, weights = np.array([t_k - self.end_lag]), np.ones(1)
        else:
            times, weights = self._instants_of(*self._pieces(t_k, n)[1:])
        if not self._rolling:
            return times, weights
        return times[None, :] - self._row_lags[:, None], weights

    def _position(self, i: int, t: float) -> float:
        """True position at time t inside motion segment i (the integrator)."""
        t0 = self._seg_t[i]
        tau = t - t0 if t0 != -math.inf else 0.0
        return (self._seg_x[i][0] + tau * (self._b * self._seg_u[i])) * self._c

    def _path(
        self, t_k: float, n: int
    ) -> tuple[list[float], list[float], list[float], list[float]]:
        """The integrator's exposure as pieces of linear motion, split where a command takes
        effect: the position at each piece's start and end, the piece's share of the exposure
        (one still piece for an instantaneous exposure), and the positions at the first and
        last of each piece's midpoint instants (`_exposure_instants` with n)."""
        b = t_k - self.end_lag
        a = b - self.duration
        st = self._seg_t
        i0 = bisect.bisect_right(st, a) - 1
        if self.duration == 0.0:
            p = self._position(i0, b)
            return [p], [p], [1.0], [p]
        starts = [a, *st[i0 + 1 : bisect.bisect_left(st, b, i0 + 1)]]
        ends = [*starts[1:], b]
        p_from, p_to, weights, visits = [], [], [], []
        for j, (t0, t1) in enumerate(zip(starts, ends)):
            ln = t1 - t0
            c = max(2, round(n * ln / self.duration))
            p_from.append(self._position(i0 + j, t0))
            p_to.append(self._position(i0 + j, t1))
            weights.append(ln / self.duration)
            visits.append(self._position(i0 + j, t0 + 0.5 * (ln / c)))
            visits.append(self._position(i0 + j, t0 + (c - 0.5) * (ln / c)))
        return p_from, p_to, weights, visits

    def _instants(self, t_k: float) -> int:
        """How many instants keep the spot's step below sigma / samples_per_sigma.

        The path is bounded by the fastest drive acting during the exposure (the velocity never
        exceeds K_M |u|, with or without a lag) times the pixels per rad.
        """
        if self.duration == 0.0:
            return 1
        a = t_k - self.end_lag - self.duration - self._row_lag0
        i0 = max(bisect.bisect_right(self._seg_t, a) - 1, 0)
        u_max = max(map(abs, self._seg_u[i0:]))
        path = u_max * self._px_per_drive * self.duration
        step = self.sensor.config.spot_sigma / self.samples_per_sigma
        return int(min(max(16, math.ceil(path / step)), 2048))

    def advance(self, index: int | None = None) -> Frame:
        """Produce frame `index` (default: the next one): encoder and image at t_k = k T.

        Frames between the last one and `index` are skipped: never rendered nor returned,
        while the motion, the pending commands and the board watchdog run on.
        """
        k = self.k + 1 if index is None else operator.index(index)
        if k <= self.k:
            raise ModelError(f"frame index {k} is not after the last frame {self.k}")
        self.skipped += k - self.k - 1
        self.k = k
        t_k = k * self.period
        self._apply_pending(t_k)
        if self._linear_path:
            p_k = self._position(len(self._seg_t) - 1, t_k)
            p_from, p_to, weights, visits = self._path(t_k, self._instants(t_k))
            x0, ki = self.centre[0], self.k_i
            xa = [x0 + ki * p for p in p_from]
            xb = [x0 + ki * p for p in p_to]
            # the mean of linear motion over a piece is the mean of its ends
            mean_x = math.fsum(w * 0.5 * (a + b) for a, b, w in zip(xa, xb, weights))
            mean_px = (mean_x, self.centre[1])
            px, py = x0 + ki * p_k, self.centre[1]
            seen = [x0 + ki * p for p in visits]  # the pixels cut as for the instants (same noise)
            extent = (min(seen), max(seen))
            image = self.sensor.render_path(xa, xb, self.centre[1], weights, extent)
        else:
            times, w = self._exposure_instants(t_k, self._instants(t_k))
            both = self.positions(np.append(times.ravel(), t_k))
            p_k = float(both[-1])
            xs, ys = self.to_pixels(both[:-1].reshape(times.shape))
            if xs.ndim == 1:
                mean_px = (float(xs @ w), float(ys @ w))
            else:
                mean_px = (float((xs @ w).mean()), float((ys @ w).mean()))
            pxs, pys = self.to_pixels(np.array([p_k]))
            px, py = float(pxs[0]), float(pys[0])
            image = self.sensor.render(xs, ys, w)
        enc = p_k
        if self._encoder_maps:
            enc = float(self.model.map_encoder(np.asarray(p_k)))
        image = self._deliver(k, image)
        self._prune(t_k)
        return Frame(k, t_k, image, float(enc), float(p_k), (px, py), mean_px)

    def _deliver(self, k: int, image: np.ndarray) -> np.ndarray:
        """The image delivered at frame k, whose own exposure gave `image`: the one exposed
        frame_lag frames earlier, or a dark frame when that frame was before the first or
        skipped."""
        if self.frame_lag == 0:
            return image
        self._exposed.append((k, image))
        due = k - self.frame_lag
        while self._exposed[0][0] < due:  # exposed, but its delivery frame was skipped
            self._exposed.popleft()
        if self._exposed[0][0] == due:
            return self._exposed.popleft()[1]
        return self.sensor.blank()

    def _prune(self, t_k: float) -> None:
        """Forget motion segments no exposure window can reach any more."""
        reach = self.end_lag + self.duration + self.period + self._row_lag0
        keep_from = t_k - reach
        while len(self._seg_t) > 2 and self._seg_t[1] <= keep_from:
            del self._seg_t[0], self._seg_x[0], self._seg_u[0]
