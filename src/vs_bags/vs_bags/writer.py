"""Writing bags as the graph's recorder would: an MCAP writer (flushed), the messages of the loop's
topics (headers stamped in seconds, JointState, PointStamped, mono8 Image)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer

from .typestore import typestore

EMPTY = np.zeros(0)


def mcap_writer(bag: str | Path) -> Writer:
    """An opened MCAP writer (rosbag2 version 9) at `bag`; the caller closes it."""
    writer = Writer(Path(bag), version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    return writer


def header(stamp_s: float, frame_id: str = "") -> Any:
    """std_msgs/Header stamped `stamp_s` seconds (to the nanosecond)."""
    t = typestore().types
    sec = math.floor(stamp_s)
    nanosec = int(round((stamp_s - sec) * 1e9))
    if nanosec == 1_000_000_000:
        sec, nanosec = sec + 1, 0
    stamp = t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)
    return t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)


def joint_state(h: Any, position: float | None, velocity: float | None) -> Any:
    """sensor_msgs/JointState of the one joint `arm` (the graph's encoder and command)."""
    return typestore().types["sensor_msgs/msg/JointState"](
        header=h,
        name=["arm"],
        position=np.array([position]) if position is not None else EMPTY,
        velocity=np.array([velocity]) if velocity is not None else EMPTY,
        effort=EMPTY,
    )


def point_stamped(h: Any, x: float, y: float = 0.0, z: float = 0.0) -> Any:
    """geometry_msgs/PointStamped (the tracker's centroid)."""
    t = typestore().types
    return t["geometry_msgs/msg/PointStamped"](
        header=h, point=t["geometry_msgs/msg/Point"](x=x, y=y, z=z)
    )


def mono8(h: Any, pixels: np.ndarray) -> Any:
    """sensor_msgs/Image, mono8, of a 2-D uint8 array."""
    return typestore().types["sensor_msgs/msg/Image"](
        header=h,
        height=pixels.shape[0],
        width=pixels.shape[1],
        encoding="mono8",
        is_bigendian=0,
        step=pixels.shape[1],
        data=np.ascontiguousarray(pixels, dtype=np.uint8).reshape(-1),
    )


def serialize(msg: Any, msgtype: str) -> bytes:
    """The message's CDR bytes, as a recorder stores them."""
    return bytes(typestore().serialize_cdr(msg, msgtype))


def flush(writer: Writer) -> None:
    """Write the MCAP writer's pending chunk and flush its file: a process killed afterwards
    leaves every message written so far on disk (rosbags otherwise holds up to 1 MiB of
    them in memory until the chunk fills or the bag closes). OSError if the disk is full."""
    storage: Any = writer.storage
    chunk = getattr(storage, "chunk", None)
    if chunk is None:
        return  # not rosbags' MCAP writer (or closed): nothing known to flush
    if chunk.msgs:
        storage.close_chunk()
    storage.bio.flush()
