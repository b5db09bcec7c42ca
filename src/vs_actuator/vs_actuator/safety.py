"""The hardware boundary as pure code: what reaches the motor, and why.

Every command passes, in order: emergency stop (latched), validity (finite), staleness (its stamp
older than `max_command_age` is refused), the command limit (clipped), the soft position limits
(no drive further out of [position_min, position_max]) and the rate limit. The watchdog drives the
motor to zero when no valid command came for `watchdog_periods` frame periods.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Limits:
    """Limits in command units, seconds and rad."""

    command_limit: float = 1e3
    rate_limit: float = math.inf  # command units per second
    position_min: float = -math.inf
    position_max: float = math.inf
    frame_period: float = 0.01
    watchdog_periods: int = 5
    max_command_age: float = 0.1

    def __post_init__(self) -> None:
        if not self.command_limit > 0:
            raise ValueError(f"command_limit must be > 0, got {self.command_limit}")
        if not self.rate_limit > 0:
            raise ValueError(f"rate_limit must be > 0, got {self.rate_limit}")
        if not self.position_min < self.position_max:
            raise ValueError("position_min must be below position_max")
        if not (self.frame_period > 0 and self.watchdog_periods >= 1 and self.max_command_age > 0):
            raise ValueError("frame_period, watchdog_periods and max_command_age must be positive")


@dataclass(frozen=True)
class Decision:
    """The output applied and the reason ('ok', 'clipped', 'rate', 'position_limit',
    'stale', 'invalid', 'estop', 'watchdog')."""

    output: float
    reason: str


class ActuatorSafety:
    """Decides the drive from commands, the encoder and the clock."""

    def __init__(self, limits: Limits) -> None:
        self.limits = limits
        self.output = 0.0
        self.last_valid: float | None = None
        self.last_output_time: float | None = None
        self.position = math.nan
        self.estopped = False
        self.watchdog_tripped = False

    def emergency_stop(self) -> Decision:
        """Latch the stop: zero until `reset`."""
        self.estopped = True
        self.output = 0.0
        return Decision(0.0, "estop")

    def reset(self) -> None:
        """Release the emergency stop."""
        self.estopped = False

    def encoder(self, position: float) -> None:
        """The latest encoder reading, rad."""
        self.position = position

    def command(self, u: float, stamp: float, now: float) -> Decision:
        """What to apply for a command stamped `stamp` arriving at `now` (seconds)."""
        lim = self.limits
        if self.estopped:
            return Decision(0.0, "estop")
        if not math.isfinite(u):
            return self._hold_zero("invalid")
        if now - stamp > lim.max_command_age:
            return self._hold_zero("stale")
        reason = "ok"
        v = max(-lim.command_limit, min(lim.command_limit, u))
        if v != u:
            reason = "clipped"
        p = self.position
        if (p >= lim.position_max and v > 0) or (p <= lim.position_min and v < 0):
            v, reason = 0.0, "position_limit"
        if math.isfinite(lim.rate_limit) and self.last_output_time is not None:
            dt = max(now - self.last_output_time, 0.0)
            step = lim.rate_limit * dt
            if abs(v - self.output) > step:
                v = self.output + math.copysign(step, v - self.output)
                reason = "rate"
        self.last_valid = now
        self.watchdog_tripped = False
        return self._apply(v, reason, now)

    def tick(self, now: float) -> Decision | None:
        """Call periodically: a Decision when the watchdog trips, else None."""
        lim = self.limits
        if self.last_valid is None or self.watchdog_tripped:
            return None
        if now - self.last_valid > lim.watchdog_periods * lim.frame_period:
            self.watchdog_tripped = True
            return self._apply(0.0, "watchdog", now)
        return None

    def _hold_zero(self, reason: str) -> Decision:
        self.output = 0.0
        return Decision(0.0, reason)

    def _apply(self, v: float, reason: str, now: float) -> Decision:
        self.output = v
        self.last_output_time = now
        return Decision(v, reason)
