"""What the actuator's parameters make: the limits, the driver, and which sets are refused."""

from __future__ import annotations

import math

import pytest

from vs_actuator.drivers import NullDriver, SimDriver
from vs_actuator.parameters import (
    LIMIT_PARAMETERS,
    PARAMETERS,
    configure_refusal,
    driver_maker,
    limits_from,
)

DEFAULTS = {p.name: p.default for p in PARAMETERS.params}


def test_unset_position_limits_are_none_and_the_defaults_are_the_safe_ones():
    lim = limits_from({n: DEFAULTS[n] for n in LIMIT_PARAMETERS}, frame_period=0.002)
    assert lim.position_min == -math.inf and lim.position_max == math.inf and not lim.bounded
    assert (lim.command_limit, lim.rate_limit, lim.frame_period) == (100.0, 1e5, 0.002)


def test_limits_invalid_together_are_refused():
    values = {**{n: DEFAULTS[n] for n in LIMIT_PARAMETERS}, "position_min": 1.0}
    with pytest.raises(ValueError, match="position_min must be below position_max"):
        limits_from({**values, "position_max": 0.0}, 0.01)


def test_driver_parameters_are_refused_once_configured():
    assert configure_refusal(["port", "command_limit"], configured=False) is None
    why = configure_refusal(["command_limit", "port"], configured=True)
    assert why is not None and why.startswith("port is read at configure")
    assert configure_refusal(["command_limit"], configured=True) is None


def test_the_driver_named_is_the_one_made():
    sent: list[tuple[float, float]] = []
    make = driver_maker(
        {**DEFAULTS, "driver": "sim"}, 0.01, lambda u, at: sent.append((u, at)), float
    )
    driver = make()
    assert isinstance(driver, SimDriver) and driver.timed
    driver.apply(1.0, 2.0)
    assert sent == [(1.0, 2.0)]
    assert isinstance(driver_maker(DEFAULTS, 0.01, print, float)(), NullDriver)
