"""The hardware boundary as pure code: what reaches the motor, and why.

Every command passes, in order: emergency stop (latched), freshness after a reset (a command
stamped before the reset is refused), validity (finite), staleness (its stamp older than
`max_command_age` is refused), the future (its stamp more than `max_command_age` ahead of the
clock is refused: it would be held, and renew the watchdog, until then), order (a stamp
before the last decided command's is out of order: ignored, the drive unchanged; one more than
`max_command_age` before it restarts the sequence: the time base restarted), the command limit
(clipped), the rate limit (the drive changes by at most rate_limit times the time since the
last drive, and never by more than one frame period's worth: from zero at the start, after a
reset or a pause too) and the command limit again (a drive left above a lowered limit falls to
it at once) and the soft position limits (no drive further out of [position_min,
position_max], at once: the rate limit does not delay that zero; the last finite encoder
reading counts, and while the limits are set no drive at all without a reading from the last
`watchdog_periods` frame periods: `no_position`). The watchdog drives the motor to zero when
no valid command came for `watchdog_periods` frame periods.

The emergency stop follows machine-safety practice (IEC 60204-1, 9.2.5.3): a stop latches
whatever its source (a `true` on the stop topic, the stop service, a driver fault); a release of
the request (a `false` on the topic) clears nothing; only a deliberate reset clears the latch,
and it is refused while a stop request is still asserted; after a reset the motor moves only on
a command stamped after it.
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

    @property
    def bounded(self) -> bool:
        """Soft position limits are set (they need the encoder)."""
        return math.isfinite(self.position_min) or math.isfinite(self.position_max)


# The defaults a rig starts with (docs/integration.md, "Safe defaults"); unlimited is an
# explicit .inf.
# Command units are the motor's (rad/s at K_M = 1 rad/s per unit). The project's largest
# commands: 63 units (the identification at 500 frames/s, 0.1 rad up to 100 Hz), 55 units
# (the deadbeat's 10 px step at 500 frames/s with a 6 ms actuation delay), changing by at most
# 5e4 units/s; the defaults leave room above them and stop a runaway (the old limit was 1000).
DEFAULT_LIMITS = Limits(command_limit=100.0, rate_limit=1e5)


@dataclass(frozen=True)
class StopState:
    """Whether the stop is latched, by which source and why, and whether a stop request is
    still asserted (the stop topic's last value was `true`)."""

    latched: bool
    source: str  # 'topic', 'service', 'driver', ... ('' when not latched)
    why: str
    asserted: bool


@dataclass(frozen=True)
class Decision:
    """The output applied and the reason ('ok', 'clipped', 'rate', 'position_limit',
    'no_position', 'stale', 'future', 'out_of_order', 'invalid', 'before_reset', 'estop',
    'watchdog', 'inactive', 'driver_error'); 'out_of_order' leaves the drive as it was."""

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
        self.position_time = -math.inf  # when the last finite reading came, s
        self.last_stamp = -math.inf  # the last decided command's stamp, s
        self.estopped = False
        self.watchdog_tripped = False
        self.stop_source = ""
        self.stop_why = ""
        self.stop_asserted = False  # the stop topic's last value was true
        self.reset_at = -math.inf  # commands stamped at or before this are not fresh

    def emergency_stop(self, source: str = "service", why: str = "") -> Decision:
        """Latch the stop: zero until `reset`. A stop while latched keeps the first cause."""
        if not self.estopped:
            self.stop_source, self.stop_why = source, why
        self.estopped = True
        self.output = 0.0
        return Decision(0.0, "estop")

    def stop_request(self, asserted: bool, why: str = "") -> Decision | None:
        """The stop topic's value: `true` latches the stop (a Decision to apply); `false`
        only withdraws the request (the latch stays until `reset`): None."""
        self.stop_asserted = asserted
        return self.emergency_stop("topic", why) if asserted else None

    def reset(self, now: float) -> str | None:
        """Clear the latch at `now` (s); None if cleared, else why it is refused (a stop
        request still asserted). Afterwards only commands stamped after `now` move the
        motor, and the watchdog waits for the first of them."""
        if self.stop_asserted:
            return "a stop request is still asserted on the stop topic (publish false first)"
        self.estopped = False
        self.stop_source = self.stop_why = ""
        self.reset_at = now
        self.output = 0.0
        self.last_valid = None
        self.last_output_time = None
        self.watchdog_tripped = False
        return None

    def state(self) -> StopState:
        """The stop as the actuator's state topic reports it."""
        return StopState(self.estopped, self.stop_source, self.stop_why, self.stop_asserted)

    def set_limits(self, limits: Limits) -> None:
        """New limits (validated by Limits itself), from the next decision on."""
        self.limits = limits

    def encoder(self, position: float, now: float) -> bool:
        """The latest encoder reading, rad, come at `now` (s, the steady clock `command` is
        given); False (refused, the last finite one kept) if it is not finite."""
        if not math.isfinite(position):
            return False
        self.position = position
        self.position_time = now
        return True

    def position_known(self, now: float) -> bool:
        """An encoder reading came within the watchdog's window."""
        lim = self.limits
        return now - self.position_time <= lim.watchdog_periods * lim.frame_period

    def command(self, u: float, stamp: float, now: float, steady: float | None = None) -> Decision:
        """What to apply for a command stamped `stamp` arriving at `now` (s, the stamps'
        clock); `steady` (s, a monotonic clock; default `now`) times the watchdog, the rate
        limit and the encoder's age, so that a step of the stamps' clock cannot hold them."""
        t = now if steady is None else steady
        lim = self.limits
        if self.estopped:
            return Decision(0.0, "estop")
        if stamp <= self.reset_at:  # decided before the reset: not a fresh command
            return self._hold_zero("before_reset")
        if not math.isfinite(u):
            return self._hold_zero("invalid")
        if now - stamp > lim.max_command_age:
            return self._hold_zero("stale")
        if stamp - now > lim.max_command_age:
            return self._hold_zero("future")
        if stamp < self.last_stamp and self.last_stamp - stamp <= lim.max_command_age:
            return Decision(self.output, "out_of_order")
        self.last_stamp = stamp
        reason = "ok"
        v = max(-lim.command_limit, min(lim.command_limit, u))
        if v != u:
            reason = "clipped"
        if math.isfinite(lim.rate_limit):
            last = self.last_output_time
            since = lim.frame_period if last is None or t < last else t - last
            step = lim.rate_limit * min(since, lim.frame_period)
            if abs(v - self.output) > step:
                v = self.output + math.copysign(step, v - self.output)
                reason = "rate"
                if abs(v) > lim.command_limit:  # from above a limit lowered since
                    v, reason = math.copysign(lim.command_limit, v), "clipped"
        p = self.position
        if lim.bounded and not self.position_known(t):
            v, reason = 0.0, "no_position"
        elif (p >= lim.position_max and v > 0) or (p <= lim.position_min and v < 0):
            v, reason = 0.0, "position_limit"
        self.last_valid = t
        self.watchdog_tripped = False
        return self._apply(v, reason, t)

    def tick(self, now: float) -> Decision | None:
        """Call periodically with the steady clock `command` was given (s): a Decision when
        the watchdog trips, else None."""
        lim = self.limits
        if self.last_valid is None or self.watchdog_tripped or self.estopped:
            return None  # nothing to stop: no command yet, tripped already, or stopped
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
