"""Bulk decoding of fixed-layout CDR messages (PointStamped, JointState) with numpy.

A long recording holds about a million messages per topic; deserialising each one into an
object costs tens of microseconds. The messages of one topic almost always share one layout
(the same frame_id length, the same joint names), so every message of one byte length holds
its header stamp and a float64 field at the same offsets. Each group of equal length is read
as one 2-D byte array. The layout is checked (the CDR encapsulation, every length and count it
depends on) row by row, and the first row is checked against the full deserialiser; a row or a
group that does not fit goes to the full deserialiser, so the result is always the same as
deserialising every message.
"""

from __future__ import annotations

import re
import struct
from collections.abc import Callable, Sequence

import numpy as np

CDR_LE = b"\x00\x01"  # the encapsulation of little-endian plain CDR (what ROS 2 writes)
BODY = 4  # CDR alignment counts from the end of the 4-byte encapsulation header

POINT_STAMPED = "geometry_msgs/msg/PointStamped"
JOINT_STATE = "sensor_msgs/msg/JointState"
FIXED_LAYOUT = (POINT_STAMPED, JOINT_STATE)
_SEQ = re.compile(r"^(position|velocity|effort)\[(\d+)\]$")


def _align(pos: int, size: int) -> int:
    return pos + (-(pos - BODY) % size)


def _u32(raw: bytes, pos: int) -> int:
    return int(struct.unpack_from("<I", raw, pos)[0])


def layout(raw: bytes, msgtype: str, field: str) -> tuple[int, list[tuple[int, int]]] | None:
    """(offset of the float64 `field`, [(offset, value) of each u32 length or count the offset
    depends on]) in one CDR message; None for another type or field, another encapsulation,
    a missing element or a truncated message."""
    if msgtype not in FIXED_LAYOUT or raw[:2] != CDR_LE or len(raw) < 16:
        return None
    checks: list[tuple[int, int]] = []
    try:
        pos = BODY + 8  # header.stamp: int32 sec, uint32 nanosec
        n = _u32(raw, pos)  # header.frame_id: length with its NUL, then the characters
        checks.append((pos, n))
        pos += 4 + n
        if msgtype == POINT_STAMPED:
            axis = {"point.x": 0, "point.y": 1, "point.z": 2}.get(field)
            if axis is None:
                return None
            off = _align(pos, 8) + 8 * axis
        else:
            m = _SEQ.match(field)
            if m is None:
                return None
            pos = _align(pos, 4)
            names = _u32(raw, pos)
            checks.append((pos, names))
            pos += 4
            for _ in range(names):
                pos = _align(pos, 4)
                n = _u32(raw, pos)
                checks.append((pos, n))
                pos += 4 + n
            want, index = ("position", "velocity", "effort").index(m[1]), int(m[2])
            for seq in range(want + 1):
                pos = _align(pos, 4)
                count = _u32(raw, pos)
                checks.append((pos, count))
                pos += 4
                if seq < want:
                    pos = _align(pos, 8) + 8 * count if count else pos
            if index >= count:
                return None
            off = _align(pos, 8) + 8 * index
    except struct.error:
        return None
    return (off, checks) if off + 8 <= len(raw) else None


Deserialize = Callable[[bytes], tuple[float, float]]  # one message -> (stamp s, value)


def decode(
    raws: Sequence[bytes], msgtype: str, field: str, slow: Deserialize
) -> tuple[np.ndarray, np.ndarray, int]:
    """Header stamps (s) and `field` of every message, in order, and how many went to `slow`
    (the full deserialiser: messages this module cannot read in bulk)."""
    n = len(raws)
    stamp, value = np.empty(n), np.empty(n)
    lengths = np.fromiter(map(len, raws), dtype=np.int64, count=n)
    rest: list[int] = []
    for length in np.unique(lengths):
        idx = np.flatnonzero(lengths == length)
        first = raws[int(idx[0])]
        lay = layout(first, msgtype, field)
        if lay is None:
            rest.extend(idx.tolist())
            continue
        off, checks = lay
        rows = np.frombuffer(b"".join([raws[int(i)] for i in idx]), np.uint8).reshape(idx.size, -1)
        ok = (rows[:, 0] == CDR_LE[0]) & (rows[:, 1] == CDR_LE[1])
        for pos, v in checks:
            ok &= rows[:, pos : pos + 4].copy().view("<u4")[:, 0] == v
        sec = rows[:, BODY : BODY + 4].copy().view("<i4")[:, 0]
        nsec = rows[:, BODY + 4 : BODY + 8].copy().view("<u4")[:, 0]
        st = sec + nsec * 1e-9
        val = rows[:, off : off + 8].copy().view("<f8")[:, 0]
        ref = slow(first)  # the layout read as the full deserialiser reads it
        if not (ref[0] == st[0] and (ref[1] == val[0] or (np.isnan(ref[1]) and np.isnan(val[0])))):
            rest.extend(idx.tolist())
            continue
        stamp[idx[ok]], value[idx[ok]] = st[ok], val[ok]
        rest.extend(idx[~ok].tolist())
    for i in rest:
        stamp[i], value[i] = slow(raws[i])
    return stamp, value, len(rest)
