"""Fast discrete-time loop simulation (no ROS): a plant, a control law, saturation.

The control law is the runtime form of a :class:`~vs_control.synthesis.Controller`, used by the
simulation here and by the controller node alike. With a threshold (section IV.C.1 of the paper:
"we integrate the error only if its absolute value raises over a given threshold") the law is
split by partial fractions with S = (1 - z^-1) S'' and c = R(1) / S''(1) = T(1) / S''(1):

    u = c / (1 - z^-1) e  +  (Q_T r - Q_R y) / S'',   Q_X = (X - c S'') / (1 - z^-1),

and the integrator accumulates c e[k] only while |e[k]| > threshold. With threshold 0 this is
exactly S u = T r - R y.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from vs_model.errors import ModelError
from vs_model.transfer import DiscreteTransfer, padd, pmul, trim

from .synthesis import Controller


def shift_in(history: np.ndarray, value: float) -> None:
    """`history` (newest first) one sample older, `value` its newest: in place (np.roll
    allocates, and cost the live loop 8 us a call)."""
    history[1:] = history[:-1]
    history[0] = value


class _Fir:
    """Sum of coefficients times the latest inputs (newest first)."""

    def __init__(self, coefs: np.ndarray) -> None:
        self.c = np.asarray(coefs, dtype=float)
        self.x = np.zeros(self.c.size)

    def push(self, value: float) -> float:
        shift_in(self.x, value)
        return float(self.c @ self.x)

    def reset(self) -> None:
        self.x[:] = 0.0


class ControlLaw:
    """Per-sample S u = T r - R y, optionally with a thresholded integrator."""

    def __init__(
        self, controller: Controller, threshold: float = 0.0, limit: float = math.inf
    ) -> None:
        """`limit` bounds |u|; the recursion remembers the bounded u (anti-windup)."""
        if not (math.isfinite(threshold) and threshold >= 0.0):
            raise ModelError(f"integrator threshold must be >= 0, got {threshold}")
        if not limit > 0.0:
            raise ModelError(f"command limit must be > 0, got {limit}")
        self.limit = float(limit)
        self.controller = controller
        self.threshold = float(threshold)
        self._t = _Fir(controller.t)
        self._r = _Fir(controller.r)
        if threshold > 0.0:
            if controller.integrators() < 1:
                raise ModelError("an integrator threshold needs a controller with an integrator")
            one_minus = np.array([-1.0, 1.0])  # 1 - z^-1 in descending powers of z^-1

            def divide(p: np.ndarray) -> np.ndarray:
                return trim(np.polydiv(np.asarray(p)[::-1], one_minus)[0][::-1], 1e-14)

            s2 = divide(controller.s)
            r1, t1 = float(np.sum(controller.r)), float(np.sum(controller.t))
            if abs(r1 - t1) > 1e-9 * max(abs(r1), 1.0):
                raise ModelError("an integrator threshold needs T(1) = R(1) (unit static gain)")
            self._c = r1 / float(np.sum(s2))
            self._s_rest = s2
            self._qt = _Fir(divide(padd(controller.t, -self._c * s2)))
            self._qr = _Fir(divide(padd(controller.r, -self._c * s2)))
            self._v_hist = np.zeros(max(s2.size - 1, 1))
        self._u_hist = np.zeros(max(controller.s.size - 1, 1))
        self._x = 0.0

    def reset(self) -> None:
        """Back to rest."""
        self._t.reset()
        self._r.reset()
        self._u_hist[:] = 0.0
        self._x = 0.0
        if self.threshold > 0.0:
            self._qt.reset()
            self._qr.reset()
            self._v_hist[:] = 0.0

    def prime(self, reference: float, measurement: float) -> None:
        """Start bumplessly: as if r and y had held these values with u = 0 for ever.

        (T(1) r = R(1) y then gives u = 0 when r = y.) Otherwise a 2-DOF law starting from
        zero histories kicks the arm when signals are absolute pixel positions. Split for the
        thresholded integrator, the branch (Q_T r - Q_R y) / S'' rests at a value of its own,
        since Q_T(1) != Q_R(1) in general; the integrator starts at its opposite.
        """
        self.reset()
        self._t.x[:] = reference
        self._r.x[:] = measurement
        if self.threshold > 0.0:
            self._qt.x[:] = reference
            self._qr.x[:] = measurement
            rest = (
                float(np.sum(self._qt.c)) * reference - float(np.sum(self._qr.c)) * measurement
            ) / float(np.sum(self._s_rest))
            self._v_hist[:] = rest
            self._x = -rest

    def update(self, reference: float, measurement: float) -> float:
        """The command for this sample."""
        if self.threshold == 0.0:
            q = self._t.push(reference) - self._r.push(measurement)
            s = self.controller.s
            u = q - float(s[1:] @ self._u_hist[: s.size - 1])
        else:
            e = reference - measurement
            if abs(e) > self.threshold:
                self._x += self._c * e
            sr = self._s_rest
            q = self._qt.push(reference) - self._qr.push(measurement)
            v = q - float(sr[1:] @ self._v_hist[: sr.size - 1])
            shift_in(self._v_hist, v)
            u = self._x + v
        if abs(u) > self.limit:
            u = math.copysign(self.limit, u)
            if self.threshold > 0.0:  # back-calculation: the integrator holds what u allows
                self._x = u - v
        shift_in(self._u_hist, u)
        return u

    def replay(self, reference: np.ndarray, measurement: np.ndarray, applied: np.ndarray) -> None:
        """Take over a running loop (bumpless transfer): primed on the oldest sample, then
        stepped through the recorded samples (oldest first) with each one's command forced to
        the one `applied`, so the law's histories are the loop's real signals. With histories
        as long as the law's, a law replayed on its own signals goes on exactly as before."""
        r, y, u = (np.asarray(x, float) for x in (reference, measurement, applied))
        if not r.size == y.size == u.size > 0:
            raise ModelError("a replay needs as many references, measurements and commands")
        self.prime(float(r[0]), float(y[0]))
        for rk, yk, uk in zip(r.tolist(), y.tolist(), u.tolist()):
            self.update(rk, yk)
            self._u_hist[0] = uk
            if self.threshold > 0.0:
                self._v_hist[0] = uk - self._x

    def skip(self, reference: float, measurement: float, applied: float) -> None:
        """A sample the law did not see (its frame was missed): the histories advance as if
        `measurement` had been measured and `applied` commanded (what the plant got: the
        actuator held its last command), so the next update acts on what really happened."""
        self.update(reference, measurement)
        if self.threshold > 0.0:
            self._v_hist[0] = applied - self._x
        self._u_hist[0] = applied


@dataclass
class LoopRun:
    """Time series of one simulated run (sample k at time k dt)."""

    dt: float
    reference: np.ndarray
    output: np.ndarray
    command: np.ndarray
    extra: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def time(self) -> np.ndarray:
        """Sample instants, s."""
        return np.arange(self.output.size) * self.dt

    @property
    def error(self) -> np.ndarray:
        """r - y."""
        e: np.ndarray = self.reference - self.output
        return e


def simulate(
    plant: DiscreteTransfer,
    law: ControlLaw,
    reference: np.ndarray,
    saturation: float | None = None,
    extra: dict[str, DiscreteTransfer] | None = None,
    divergence: float = 1e9,
) -> LoopRun:
    """Close the loop sample by sample; `extra` outputs are driven by the applied command.

    A diverging run stops early once |y| exceeds `divergence` (the rest is NaN).
    """
    if plant.num.size and plant.num[0] != 0.0:
        raise ModelError("the plant must have at least one sample of delay to close the loop")
    ref = np.asarray(reference, dtype=float)
    n = ref.size
    y, u = np.full(n, np.nan), np.full(n, np.nan)
    b, a = plant.num, plant.den
    u_hist = np.zeros(b.size)
    y_hist = np.zeros(max(a.size - 1, 1))
    law.reset()
    for k in range(n):
        yk = float(b[1:] @ u_hist[: b.size - 1]) - float(a[1:] @ y_hist[: a.size - 1])
        y[k] = yk
        if not abs(yk) < divergence:
            break
        uk = law.update(ref[k], yk)
        if saturation is not None:
            uk = float(np.clip(uk, -saturation, saturation))
        u[k] = uk
        u_hist = np.roll(u_hist, 1)
        u_hist[0] = uk
        y_hist = np.roll(y_hist, 1)
        y_hist[0] = yk
    applied = np.nan_to_num(u, nan=0.0)
    outs = {name: tf.filter(applied) for name, tf in (extra or {}).items()}
    return LoopRun(plant.dt, ref, y, u, outs)


def steps(n: int, changes: list[tuple[int, float]]) -> np.ndarray:
    """A reference of n samples that jumps to value v at sample k for each (k, v)."""
    r = np.zeros(n)
    for k, v in sorted(changes):
        r[k:] = v
    return r


@dataclass(frozen=True)
class StepMetrics:
    """Settling (2 % band of the step, in samples and s) and overshoot (% of the step)."""

    start: int
    settling_samples: int | None
    settling_time: float | None
    overshoot_percent: float


def step_metrics(run: LoopRun, band: float = 0.02) -> list[StepMetrics]:
    """Metrics of each step in the reference, measured on the output."""
    r, y = run.reference, run.output
    jumps = [k for k in range(1, r.size) if r[k] != r[k - 1]]
    if r.size and r[0] != 0.0:
        jumps = [0] + jumps
    out = []
    for i, k0 in enumerate(jumps):
        k1 = jumps[i + 1] if i + 1 < len(jumps) else r.size
        before = r[k0 - 1] if k0 > 0 else 0.0
        size = r[k0] - before
        seg = y[k0:k1]
        if size == 0 or not np.all(np.isfinite(seg)):
            out.append(StepMetrics(k0, None, None, math.inf))
            continue
        outside = np.flatnonzero(np.abs(seg - r[k0]) > band * abs(size))
        settled = 0 if outside.size == 0 else int(outside[-1]) + 1
        ok = settled < seg.size
        over = max(0.0, float(np.max((seg - r[k0]) * np.sign(size)))) / abs(size) * 100.0
        out.append(StepMetrics(k0, settled if ok else None, settled * run.dt if ok else None, over))
    return out


def closed_loop_response(controller: Controller, plant: DiscreteTransfer, n: int) -> np.ndarray:
    """Step response of the linear closed loop B T / (A S + B R), for cross-checks."""
    num = pmul(plant.num, controller.t)
    den = padd(pmul(plant.den, controller.s), pmul(plant.num, controller.r))
    return DiscreteTransfer(num, den, plant.dt).step(n)
