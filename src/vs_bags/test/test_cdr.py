"""Bulk CDR decoding gives exactly what rosbags' per-message deserialiser gives."""

import math
from typing import Any

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer

from vs_bags.cdr import JOINT_STATE, POINT_STAMPED, decode, layout
from vs_bags.reader import read_series
from vs_bags.typestore import typestore

STORE = typestore()
Time = STORE.types["builtin_interfaces/msg/Time"]
Header = STORE.types["std_msgs/msg/Header"]
Point = STORE.types["geometry_msgs/msg/Point"]
PointStamped = STORE.types[POINT_STAMPED]
JointState = STORE.types[JOINT_STATE]


def point(k: int, frame: str = "camera", x: float | None = None, big: bool = False) -> bytes:
    msg = PointStamped(
        Header(Time(k // 500, (k % 500) * 2_000_000), frame),
        Point(128.0 + 0.01 * k if x is None else x, 2.0, 3.0),
    )
    return bytes(STORE.serialize_cdr(msg, POINT_STAMPED, little_endian=not big))


def joints(k: int, names=("j0",), pos=None, vel=None) -> bytes:
    f = np.array
    msg = JointState(
        Header(Time(k, 7 * k), "base"),
        list(names),
        f([0.001 * k] if pos is None else pos, dtype=float),
        f([-0.5 * k] if vel is None else vel, dtype=float),
        f([], dtype=float),
    )
    return bytes(STORE.serialize_cdr(msg, JOINT_STATE))


def slow_for(msgtype: str, field: str):
    def slow(raw: bytes) -> tuple[float, float]:
        msg: Any = STORE.deserialize_cdr(raw, msgtype)  # rosbags' classes: fields untyped
        st = msg.header.stamp
        obj = msg
        for part in field.split("."):
            if part.endswith("]"):
                name, i = part[:-1].split("[")
                seq = getattr(obj, name)
                obj = seq[int(i)] if len(seq) > int(i) else math.nan
            else:
                obj = getattr(obj, part)
        return st.sec + st.nanosec * 1e-9, float(obj)

    return slow


def same(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.array_equal(a, b, equal_nan=True))


def test_point_stamped_in_bulk_equals_the_deserialiser_and_odd_messages_go_to_it():
    """1000 regular messages in bulk; a longer frame_id (another length: its own group), a
    big-endian message (same length, refused by the encapsulation check: the deserialiser)
    and a NaN all come out as the deserialiser gives them."""
    raws = [point(k) for k in range(1000)]
    raws[10] = point(10, frame="camera_optical_frame")
    raws[20] = point(20, big=True)
    raws[30] = point(30, x=math.nan)
    for field in ("point.x", "point.y", "point.z"):
        slow = slow_for(POINT_STAMPED, field)
        stamp, value, n_slow = decode(raws, POINT_STAMPED, field, slow)
        ref = np.array([slow(r) for r in raws])
        assert same(stamp, ref[:, 0]) and same(value, ref[:, 1])
        # only the big-endian message: the longer frame_id is a group of its own, read in
        # bulk at its own offsets, and the NaN is a value like any other
        assert n_slow == 1
        assert math.isnan(value[30]) == (field == "point.x")


def test_joint_state_fields_at_their_offsets_and_a_missing_element_is_nan():
    raws = [joints(k) for k in range(500)]
    raws[5] = joints(5, names=("a", "b"), pos=[1.0, 2.0], vel=[3.0, 4.0])
    raws[6] = joints(6, vel=[])  # no velocity: velocity[0] is NaN, as the deserialiser says
    for field in ("position[0]", "velocity[0]", "position[1]", "effort[0]"):
        slow = slow_for(JOINT_STATE, field)
        stamp, value, _ = decode(raws, JOINT_STATE, field, slow)
        ref = np.array([slow(r) for r in raws])
        assert same(stamp, ref[:, 0]) and same(value, ref[:, 1]), field
    assert layout(raws[0], JOINT_STATE, "velocity[0]") is not None
    assert layout(raws[0], JOINT_STATE, "effort[0]") is None  # absent: the slow path's NaN
    assert layout(raws[0], JOINT_STATE, "name") is None
    assert layout(raws[0][:12], JOINT_STATE, "position[0]") is None  # truncated


def test_a_bag_reads_the_same_in_bulk_and_message_by_message(tmp_path):
    bag = tmp_path / "bag"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/tracker/centroid", POINT_STAMPED, typestore=STORE)
        e = w.add_connection("/actuator/encoder", JOINT_STATE, typestore=STORE)
        for k in range(2000):
            w.write(c, 10_000 + k * 2_000_000, point(k))
            w.write(e, 10_000 + k * 2_000_000 + 5, joints(k))
    wanted = {"/tracker/centroid": "point.x", "/actuator/encoder": "position[0]"}
    fast, full = read_series(bag, wanted), read_series(bag, wanted, bulk=False)
    for topic in wanted:
        for part in ("stamp", "received", "value"):
            assert same(getattr(fast[topic], part), getattr(full[topic], part)), (topic, part)
    assert len(fast["/tracker/centroid"]) == 2000


@pytest.mark.parametrize("field", ["header.stamp.sec", "point.w", "position"])
def test_fields_it_does_not_know_are_left_to_the_deserialiser(field):
    assert layout(point(1), POINT_STAMPED, field) is None
    assert layout(point(1), "std_msgs/msg/Float64", "data") is None
