"""Stamps: builtin_interfaces/Time to and from seconds."""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time


def to_stamp(seconds: float) -> Time:
    """builtin_interfaces/Time from seconds."""
    sec = math.floor(seconds)
    return Time(sec=int(sec), nanosec=int(round((seconds - sec) * 1e9)) % 1_000_000_000)


def from_stamp(stamp: Time) -> float:
    """Seconds from builtin_interfaces/Time."""
    return stamp.sec + stamp.nanosec * 1e-9
