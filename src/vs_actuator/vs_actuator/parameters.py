"""The actuator node's parameters: one table (docs/parameters.md is generated from it), the
groups its set-parameters callback treats alike, and what they make: the limits, the driver."""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Mapping

from vs_common.parameters import (
    Parameter,
    ParameterSchema,
    ParameterValues,
    actuation_delay_parameter,
    qos_parameter,
)

from .drivers import Driver, NullDriver, SerialDriver, SimDriver
from .safety import DEFAULT_LIMITS, Limits

DRIVERS = ("null", "sim", "serial")
# read in on_configure: settable while unconfigured only
CONFIGURE_PARAMETERS = ("driver", "port", "expect_ack", "board_watchdog_periods")
# applied at runtime, validated together (vs_actuator.safety.Limits)
LIMIT_PARAMETERS = (
    "command_limit",
    "rate_limit",
    "position_min",
    "position_max",
    "watchdog_periods",
    "max_command_age",
)


LIM = DEFAULT_LIMITS
PARAMETERS = ParameterSchema(
    Parameter("driver", "null", "motor driver (read at configure)", choices=DRIVERS, runtime=True),
    Parameter("port", "", "serial: device path (read at configure)", runtime=True),
    Parameter("expect_ack", False, "serial: wait for OK after each line", runtime=True),
    Parameter(
        "board_watchdog_periods",
        10,
        "serial: the board's own watchdog, frame periods (0: the board has none)",
        0,
        100000,
        runtime=True,
    ),
    Parameter("frame_rate", 100.0, "loop rate, Hz (watchdog unit)", 1.0, 5000.0),
    actuation_delay_parameter(),
    Parameter(
        "command_limit",
        LIM.command_limit,
        "|drive| max (.inf: none)",
        1e-9,
        math.inf,
        runtime=True,
    ),
    Parameter(
        "rate_limit",
        LIM.rate_limit,
        "drive change per s (.inf: none)",
        1e-9,
        math.inf,
        runtime=True,
    ),
    Parameter(
        "position_min", math.nan, "soft limit, rad or m (-.inf: none; NaN: unset)", runtime=True
    ),
    Parameter(
        "position_max", math.nan, "soft limit, rad or m (.inf: none; NaN: unset)", runtime=True
    ),
    Parameter(
        "watchdog_periods",
        LIM.watchdog_periods,
        "frames without command",
        1,
        10000,
        runtime=True,
    ),
    Parameter(
        "max_command_age",
        LIM.max_command_age,
        "older commands refused, s",
        1e-6,
        1e3,
        runtime=True,
    ),
    Parameter(
        "stop_file",
        "",
        "a latched stop kept here, so a restarted actuator starts stopped ('': none)",
    ),
    Parameter(
        "autostart",
        False,
        "configure and activate at start (false: a lifecycle manager drives it)",
    ),
    qos_parameter("applied", "best_effort"),
    qos_parameter("drive", "best_effort"),
    qos_parameter("command", "best_effort"),
    qos_parameter("encoder", "best_effort"),
)


def limits_from(values: Mapping[str, object], frame_period: float) -> Limits:
    """The limits of the LIMIT_PARAMETERS `values` (ValueError if invalid, TypeError for a
    value of another kind); an unset position limit (NaN) is none."""
    v = ParameterValues({n: values[n] for n in LIMIT_PARAMETERS})
    lo, hi = v.number("position_min"), v.number("position_max")
    return Limits(
        command_limit=v.number("command_limit"),
        rate_limit=v.number("rate_limit"),
        position_min=-math.inf if math.isnan(lo) else lo,
        position_max=math.inf if math.isnan(hi) else hi,
        frame_period=frame_period,
        watchdog_periods=v.integer("watchdog_periods"),
        max_command_age=v.number("max_command_age"),
    )


def configure_refusal(names: Collection[str], configured: bool) -> str | None:
    """Why a set of the parameters `names` is refused (a driver parameter while configured),
    or None."""
    early = sorted(set(names) & set(CONFIGURE_PARAMETERS))
    if early and configured:
        return (
            f"{early[0]} is read at configure: deactivate and clean up the node, set it,"
            " configure again"
        )
    return None


def driver_maker(
    values: Mapping[str, object],
    frame_period: float,
    send: Callable[[float, float], None],
    now: Callable[[], float],
) -> Callable[[], Driver]:
    """What opens the driver of the CONFIGURE_PARAMETERS `values`: the sim driver sends
    through `send` (drive, instant), stops at `now()`."""
    v = ParameterValues(values)
    name = v.text("driver")
    if name == "sim":
        return lambda: SimDriver(send, now)
    if name == "serial":
        return lambda: SerialDriver(
            v.text("port"),
            v.flag("expect_ack"),
            board_watchdog=v.integer("board_watchdog_periods") * frame_period,
        )
    return NullDriver
