"""The recorder reads header stamps from raw CDR (to count frames missing from the bag)."""

import pytest

from vs_bags.typestore import typestore
from vs_recorder.recorder_node import header_stamp


@pytest.mark.parametrize("little_endian", [True, False])
def test_header_stamp_of_serialized_messages_of_either_byte_order(little_endian):
    ts = typestore()
    Time = ts.types["builtin_interfaces/msg/Time"]
    Header = ts.types["std_msgs/msg/Header"]
    Point = ts.types["geometry_msgs/msg/Point"]
    PointStamped = ts.types["geometry_msgs/msg/PointStamped"]
    msg = PointStamped(Header(Time(1797433305, 22075211), "camera"), Point(1.0, 2.0, 0.0))
    msgtype = "geometry_msgs/msg/PointStamped"
    data = bytes(ts.serialize_cdr(msg, msgtype, little_endian=little_endian))
    assert header_stamp(data) == pytest.approx(1797433305.022075211, abs=1e-9)
