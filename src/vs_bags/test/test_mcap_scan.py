"""The MCAP scan gives the raw messages rosbags gives, in rosbags' order, or refuses."""

from pathlib import Path

import pytest
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

from vs_bags.mcap_scan import McapScanError, scan
from vs_bags.reader import read_series
from vs_bags.typestore import typestore

STORE = typestore()
F64 = "std_msgs/msg/Float64"
BIG = "std_msgs/msg/String"


def write(bag: Path, compressed: bool = False) -> None:
    """Two wanted topics and a large unwanted one, interleaved, with log times out of order
    across writes and repeated within a topic (the order rosbags gives must be kept)."""
    w = Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP)
    if compressed:
        w.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with w:
        a = w.add_connection("/a", F64, typestore=STORE)
        b = w.add_connection("/ns/b", F64, typestore=STORE)
        big = w.add_connection("/big", BIG, typestore=STORE)
        f64, text = STORE.types[F64], STORE.types[BIG]
        for k in range(3000):
            t = 1_000_000 * k + (500_000 if k % 7 == 0 else 0)  # some written late
            w.write(a, t, bytes(STORE.serialize_cdr(f64(float(k)), F64)))
            w.write(b, t // 2 * 2, bytes(STORE.serialize_cdr(f64(-float(k)), F64)))
            if k % 100 == 0:
                w.write(big, t, bytes(STORE.serialize_cdr(text("x" * 200_000), BIG)))


def by_rosbags(bag: Path, topics: set[str]) -> dict:
    out: dict = {t: ([], []) for t in topics}
    with Reader(bag) as r:
        conns = [c for c in r.connections if c.topic in topics]
        for c, t, raw in r.messages(connections=conns):
            out[c.topic][0].append(bytes(raw))
            out[c.topic][1].append(t)
    return out


@pytest.mark.parametrize("compressed", [False, True], ids=["plain", "zstd"])
def test_the_scan_gives_rosbags_messages_in_rosbags_order(tmp_path, compressed):
    write(tmp_path / "bag", compressed)
    files = sorted((tmp_path / "bag").glob("*.mcap"))
    got = scan(files, {"/a", "/ns/b"})
    want = by_rosbags(tmp_path / "bag", {"/a", "/ns/b"})
    assert got == want and len(got["/a"][0]) == 3000


def test_a_file_the_scan_cannot_read_is_refused_and_read_series_still_reads_it(tmp_path):
    write(tmp_path / "bag")
    (f,) = (tmp_path / "bag").glob("*.mcap")
    with pytest.raises(McapScanError, match="is not an MCAP file"):
        bad = tmp_path / "x.mcap"
        bad.write_bytes(b"not mcap at all")
        scan([bad], {"/a"})
    data = f.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(McapScanError):  # a record runs past the end
        scan([cut], {"/a"})
    # a bag of the scan's: the fast path; SQLite bags and refusals take rosbags' path
    sqlite = tmp_path / "sq"
    with Writer(sqlite, version=9, storage_plugin=StoragePlugin.SQLITE3) as w:
        pts = w.add_connection("/p", "geometry_msgs/msg/PointStamped", typestore=STORE)
        msg = STORE.types["geometry_msgs/msg/PointStamped"]
        head = STORE.types["std_msgs/msg/Header"]
        tm, pt = STORE.types["builtin_interfaces/msg/Time"], STORE.types["geometry_msgs/msg/Point"]
        for k in range(50):
            m = msg(head(tm(k, 0), "c"), pt(float(k), 0.0, 0.0))
            w.write(pts, k, bytes(STORE.serialize_cdr(m, "geometry_msgs/msg/PointStamped")))
    s = read_series(sqlite, {"/p": "point.x"})["/p"]
    assert s.value.tolist() == [float(k) for k in range(50)]
