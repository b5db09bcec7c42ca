"""A bag whose recorder was killed, cut anywhere, repaired: every message complete before the
cut is read back by rosbags and by an independent MCAP reader (mcap), nothing else; a
healthy bag is left alone, a failed repair leaves the bag as it was."""

from __future__ import annotations

import errno
import shutil
from pathlib import Path

import pytest
from mcap.reader import make_reader
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.errors import ReaderError

from vs_bags import repair as repair_module
from vs_bags.reader import read_series
from vs_bags.repair import RepairError, close_in_place, main_repair, repair, unclosed
from vs_bags.typestore import typestore
from vs_bags.writer import flush, header, joint_state, mcap_writer, point_stamped, serialize

JOINT, POINT = "sensor_msgs/msg/JointState", "geometry_msgs/msg/PointStamped"
NEVER = QosTime(sec=0, nsec=0)
LATCHED = Qos(
    QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL,
    NEVER, NEVER, QosLiveliness.AUTOMATIC, NEVER, False,
)  # fmt: skip
N = 600  # frames: each an encoder and a centroid message


def payload(topic: str, k: int) -> bytes:
    if topic == "/actuator/encoder":
        return serialize(joint_state(header(k * 0.002), 0.001 * k, -0.5 * k), JOINT)
    return serialize(point_stamped(header(k * 0.002), 100.0 + k, 7.0), POINT)


def record(bag: Path, frames: int = N, flush_every: int = 100, close: bool = False) -> None:
    """What the recorder writes: frames at 500 /s, flushed every `flush_every` frames; not
    closed (a recorder killed after its last flush) unless `close`."""
    w = mcap_writer(bag)
    enc = w.add_connection("/actuator/encoder", JOINT, typestore=typestore())
    cen = w.add_connection(
        "/tracker/centroid", POINT, typestore=typestore(), offered_qos_profiles=[LATCHED]
    )
    for k in range(frames):
        t = 1_700_000_000_000_000_000 + k * 2_000_000
        w.write(enc, t, payload("/actuator/encoder", k))
        w.write(cen, t + 1000, payload("/tracker/centroid", k))
        if (k + 1) % flush_every == 0:
            flush(w)
    if close:
        w.close()
    else:
        flush(w)
        w.abort()  # the file as a SIGKILL leaves it: no summary, no footer, no metadata


def by_rosbags(bag: Path) -> dict[str, list[bytes]]:
    out: dict[str, list[bytes]] = {}
    with Reader(bag) as r:
        for conn, _, raw in r.messages():
            out.setdefault(conn.topic, []).append(bytes(raw))
    return out


def by_mcap(bag: Path) -> dict[str, list[bytes]]:
    out: dict[str, list[bytes]] = {}
    (path,) = bag.glob("*.mcap")
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            out.setdefault(channel.topic, []).append(bytes(message.data))
    return out


def complete_before(original: bytes, cut: int) -> dict[str, list[bytes]]:
    """The messages whose bytes lie wholly before byte `cut` of the unclosed file (a message
    record ends with its data): what a repair must give back, no more, no less."""
    out: dict[str, list[bytes]] = {}
    for topic in ("/actuator/encoder", "/tracker/centroid"):
        for k in range(N):
            data = payload(topic, k)
            at = original.find(data)
            assert at > 0 and original.find(data, at + 1) < 0
            if at + len(data) <= cut:
                out.setdefault(topic, []).append(data)
    return out


@pytest.fixture
def killed(tmp_path) -> Path:
    bag = tmp_path / "bag"
    record(bag)
    return bag


def test_a_killed_recorders_bag_is_rebuilt_with_every_flushed_message(killed):
    assert unclosed(killed) and not (killed / "metadata.yaml").exists()
    with pytest.raises((ReaderError, FileNotFoundError)):  # rosbags cannot read it
        by_rosbags(killed)
    result = repair(killed)
    assert result.messages == {"/actuator/encoder": N, "/tracker/centroid": N}
    assert result.rewritten == ("bag.mcap", "metadata.yaml")
    assert (result.dropped_bytes, result.dropped_records, result.salvaged) == (0, 0, 0)
    assert not unclosed(killed) and sorted(p.name for p in killed.iterdir()) == [
        "bag.mcap",
        "metadata.yaml",
    ]
    expected = {t: [payload(t, k) for k in range(N)] for t in result.messages}
    assert by_rosbags(killed) == expected == by_mcap(killed)
    series = read_series(killed, {"/actuator/encoder": "position[0]"})["/actuator/encoder"]
    assert len(series) == N and series.value[-1] == pytest.approx(0.001 * (N - 1))
    with Reader(killed) as r:  # what reindex rebuilds: types, QoS, counts, span
        conns = {c.topic: c for c in r.connections}
        assert r.message_count == 2 * N
        assert r.start_time == 1_700_000_000_000_000_000
        assert r.duration == (N - 1) * 2_000_000 + 1000 + 1
    assert conns["/actuator/encoder"].msgtype == JOINT
    assert conns["/tracker/centroid"].ext.offered_qos_profiles == [LATCHED]
    assert conns["/tracker/centroid"].ext.serialization_format == "cdr"
    assert repair(killed).healthy  # and a second repair finds nothing to do


@pytest.mark.parametrize("fraction", [0.02, 0.13, 0.31, 0.5, 0.55, 0.77, 0.9, 0.97, 0.999])
def test_a_file_cut_anywhere_keeps_every_message_complete_before_the_cut(tmp_path, fraction):
    """Cuts inside chunks' messages, their headers and their message indexes: the complete
    messages of the truncated (uncompressed) chunk are kept too."""
    bag = tmp_path / "bag"
    record(bag, flush_every=170)
    path = bag / "bag.mcap"
    original = path.read_bytes()
    cut = int(len(original) * fraction)
    path.write_bytes(original[:cut])
    result = repair(bag)
    expected = complete_before(original, cut)
    assert result.messages == {t: len(expected.get(t, [])) for t in result.messages}
    assert 0 < result.dropped_bytes + 9 * result.salvaged < cut and result.dropped_records <= 1
    assert by_rosbags(bag) == expected == by_mcap(bag)


def test_a_cut_in_every_byte_of_a_message_loses_that_message_only(tmp_path):
    bag = tmp_path / "bag"
    record(bag, frames=3, flush_every=10)
    path = bag / "bag.mcap"
    original = path.read_bytes()
    last = payload("/tracker/centroid", 2)
    end = original.find(last) + len(last)
    for cut in range(end - len(last) - 31, end + 1):  # its record: opcode, lengths, data
        shutil.rmtree(bag, ignore_errors=True)
        bag.mkdir()
        path.write_bytes(original[:cut])
        result = repair(bag)
        assert result.messages["/tracker/centroid"] == (3 if cut == end else 2), cut
        assert result.messages["/actuator/encoder"] == 3
        # cut at its end, the chunk is whole (its message indexes are rebuilt)
        assert result.salvaged == (0 if cut == end else 5)


def test_a_closed_bag_without_its_footer_or_metadata_is_rebuilt(tmp_path):
    bag = tmp_path / "bag"
    record(bag, close=True)
    path = bag / "bag.mcap"
    path.write_bytes(path.read_bytes()[:-37])  # the footer record and the closing magic
    (bag / "metadata.yaml").unlink()
    result = repair(bag)
    assert result.messages == {"/actuator/encoder": N, "/tracker/centroid": N}
    assert by_rosbags(bag) == by_mcap(bag)


def test_a_healthy_bag_is_left_alone_and_a_stale_metadata_is_rewritten(tmp_path):
    bag = tmp_path / "bag"
    record(bag, close=True)
    before = {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in bag.iterdir()}
    result = repair(bag)
    assert result.healthy and result.rewritten == ()
    assert result.lines() == [f"bag {bag} is healthy ({2 * N} messages): nothing changed"]
    assert {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in bag.iterdir()} == before
    meta = bag / "metadata.yaml"
    meta.write_text(meta.read_text().replace(f"message_count: {N}", "message_count: 3"))
    assert repair(bag).rewritten == ("metadata.yaml",)
    assert meta.read_bytes() == before["metadata.yaml"][0]  # as rosbags wrote it
    assert (bag / "bag.mcap").read_bytes() == before["bag.mcap"][0]


@pytest.mark.parametrize("what", ["missing", "file", "empty folder", "not mcap", "empty mcap"])
def test_not_a_bag_is_a_one_line_error_and_nothing_is_touched(tmp_path, what):
    bag = tmp_path / "bag"
    if what == "file":
        bag.write_text("x")
    elif what != "missing":
        bag.mkdir()
    if what == "not mcap":
        (bag / "bag.mcap").write_bytes(b"not an mcap file at all")
    if what == "empty mcap":
        (bag / "bag.mcap").write_bytes(b"")
    before = sorted(tmp_path.rglob("*"))
    with pytest.raises(RepairError) as exc:
        repair(bag)
    assert "\n" not in str(exc.value) and str(bag) in str(exc.value)
    assert sorted(tmp_path.rglob("*")) == before


def test_a_failed_repair_leaves_the_original_untouched(killed, monkeypatch):
    original = (killed / "bag.mcap").read_bytes()

    def fails(*_args: object) -> None:
        raise OSError(errno.EIO, "Input/output error")

    monkeypatch.setattr(repair_module, "_check", fails)
    with pytest.raises(RepairError, match="left as it was"):
        repair(killed)
    assert sorted(p.name for p in killed.iterdir()) == ["bag.mcap"]
    assert (killed / "bag.mcap").read_bytes() == original


def test_main_repair_says_what_it_did_in_a_few_lines(killed, capsys, tmp_path):
    assert main_repair(str(killed)) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == f"bag {killed} repaired: {2 * N} messages on 2 topics"
    assert out[-1] == "rewrote bag.mcap, metadata.yaml" and len(out) <= 3
    assert main_repair(str(tmp_path / "nothing")) == 1
    err = capsys.readouterr().err.splitlines()
    assert err == [f"vs bag repair: not a bag: {tmp_path / 'nothing'} is not a folder"]


def test_a_full_disk_closes_the_file_where_it_lies(tmp_path, monkeypatch):
    """The recorder's writer failed mid-chunk: the file is cut after its last complete chunk
    and closed there; where the summary does not fit, the last chunk goes too."""
    bag = tmp_path / "bag"
    record(bag, flush_every=100)
    path = bag / "bag.mcap"
    original = path.read_bytes()
    path.write_bytes(original[: len(original) - 6000])  # in the last chunk (frames 500-599)
    write = repair_module._write
    calls: list[int] = []

    def full_once(*args: object, **kw: object) -> None:
        calls.append(1)
        if len(calls) == 1:
            raise OSError(errno.EFBIG, "File too large")
        write(*args, **kw)

    monkeypatch.setattr(repair_module, "_write", full_once)
    result = close_in_place(bag)
    assert result.messages == {"/actuator/encoder": 400, "/tracker/centroid": 400}
    assert (
        by_rosbags(bag)
        == by_mcap(bag)
        == {t: [payload(t, k) for k in range(400)] for t in result.messages}
    )
    assert not unclosed(bag)
