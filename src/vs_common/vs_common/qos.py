"""QoS profiles by name, so that every topic's QoS is a plain string parameter.

- `sensor_data`: best effort, keep last 5, volatile (rclpy's sensor-data profile);
- `best_effort`: best effort, keep last 1 (the loop topics: only the newest sample matters);
- `reliable`: reliable, keep last 10 (what a default `ros2 bag record` or viewer expects);
- `newest`: reliable, keep last 1: a reader that falls behind takes the newest sample, never
  a queue of stale ones (the tracker's images);
- `latched`: reliable, transient local, keep last 1 (references and settings).
"""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

PROFILES = ("sensor_data", "best_effort", "reliable", "newest", "latched")


def profile(name: str) -> QoSProfile:
    """The QoS profile of that name; ValueError naming the choices otherwise."""
    if name == "sensor_data":
        return qos_profile_sensor_data
    if name == "best_effort":
        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT
        )
    if name == "reliable":
        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE
        )
    if name == "newest":
        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE
        )
    if name == "latched":
        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
    raise ValueError(f"unknown QoS profile '{name}' (choices: {', '.join(PROFILES)})")


def deep(qos: QoSProfile, depth: int) -> QoSProfile:
    """`qos` with a keep-last queue of at least `depth` messages (a copy: rclpy's profiles
    are shared objects)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=max(qos.depth, depth),
        reliability=qos.reliability,
        durability=qos.durability,
    )
