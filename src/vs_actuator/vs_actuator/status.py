"""What the actuator reports about itself, as plain data: the state it latches on
/actuator/state (active, inactive or stopped, and why) and the level and message of its
/diagnostics status."""

from __future__ import annotations

from dataclasses import dataclass

from .safety import StopState


@dataclass(frozen=True)
class ActuatorState:
    """The actuator's state: `state` 'active', 'inactive' or 'stopped'; `level` 'ok', 'warn'
    or 'error'; `why` in words; the stop's `source` ('' unless latched) and whether a stop
    request is still `asserted` on the stop topic; `since` the instant (s, the node's clock)
    it was last activated or reset, so that a controller tells a new activation (a restarted
    actuator) from the one it knew."""

    state: str
    level: str
    why: str
    source: str
    asserted: bool
    since: float = 0.0

    @property
    def message(self) -> str:
        """The status message: 'STATE: WHY'."""
        return f"{self.state}: {self.why}"

    def values(self) -> dict[str, object]:
        """The key-values of /actuator/state, in their order."""
        return {
            "state": self.state,
            "source": self.source,
            "stop_asserted": str(self.asserted).lower(),
            "active_since": f"{self.since:.6f}",
        }


def actuator_state(
    stop: StopState, active: bool, configured: bool, since: float = 0.0
) -> ActuatorState:
    """Stopped while the stop is latched, else active while activated, else inactive
    (configured or not); `since` the last activation or reset (s)."""
    if stop.latched:
        why = f"emergency stop from the {stop.source}" + (f": {stop.why}" if stop.why else "")
        return ActuatorState("stopped", "error", why, stop.source, stop.asserted, since)
    if active:
        return ActuatorState("active", "ok", "driving", stop.source, stop.asserted, since)
    why = "configured, not active" if configured else "unconfigured"
    return ActuatorState("inactive", "warn", why, stop.source, stop.asserted, since)


def actuator_status(
    stop: StopState, watchdog_tripped: bool, active: bool, last_reason: str
) -> tuple[str, str]:
    """(level 'ok', 'warn' or 'error', message) of the /diagnostics status: the stop first,
    then the watchdog, then inactivity; else the reason of the last drive applied."""
    if stop.latched:
        why = f": {stop.why}" if stop.why else ""
        return "error", f"emergency stop ({stop.source}{why})"
    if watchdog_tripped:
        return "warn", "watchdog: no commands"
    if not active:
        return "warn", "inactive"
    return "ok", last_reason
