"""The one typestore (ROS 2 Jazzy's message definitions) of every bag this project reads or
writes."""

from __future__ import annotations

from functools import cache

from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore


@cache
def typestore() -> Typestore:
    """ROS 2 Jazzy's typestore, built once a process."""
    return get_typestore(Stores.ROS2_JAZZY)
