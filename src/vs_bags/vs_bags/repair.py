"""`vs bag repair BAG`: a rosbag2 MCAP bag whose recorder was killed made readable again.

What `ros2 bag reindex` rebuilds, from the MCAP data: metadata.yaml (topics with type,
serialization format, offered QoS and message count; start, duration, files). An MCAP file
without footer or summary (its writer never closed it) is written again with every record
complete before its cut, the complete messages of a truncated uncompressed chunk too, and the
message indexes, summary and footer rosbags needs. The repaired file replaces the original,
kept as `<name>.mcap.orig` until the bag reads back with rosbags; on any failure the bag is
left as it was and RepairError says why in one line.
"""

from __future__ import annotations

import os
import struct
import sys
from dataclasses import dataclass
from io import StringIO
from pathlib import Path
from typing import Any

from rosbags.rosbag2 import Reader
from rosbags.rosbag2.metadata import dump_qos_v9
from rosbags.rosbag2.storage_mcap import get_qos
from ruamel.yaml import YAML

from .mcap_index import McapDamage, Piece, Scan, Tally, layout, scan
from .mcap_scan import MAGIC
from .typestore import typestore

METADATA = "metadata.yaml"
ORIGINAL = ".orig"  # suffix of the original file while its repair is checked
BLOCK = 1 << 20  # bytes copied at a time


class RepairError(Exception):
    """The bag cannot be repaired (one line: what and why); it was left as it was."""


@dataclass(frozen=True)
class RepairResult:
    """What a repair found and did: messages recovered per topic, the truncated tails'
    bytes and incomplete records dropped, the messages kept of a truncated chunk, and the
    files written again (none: the bag was healthy, nothing changed)."""

    bag: Path
    messages: dict[str, int]
    dropped_bytes: int
    dropped_records: int
    salvaged: int
    rewritten: tuple[str, ...]

    @property
    def healthy(self) -> bool:
        return not self.rewritten

    def lines(self) -> list[str]:
        """What was done, in one to three lines."""
        total = sum(self.messages.values())
        if self.healthy:
            return [f"bag {self.bag} is healthy ({total} messages): nothing changed"]
        out = [f"bag {self.bag} repaired: {total} messages on {len(self.messages)} topics"]
        if self.dropped_bytes or self.salvaged:
            kept = f" ({self.salvaged} messages kept of a truncated chunk)" if self.salvaged else ""
            out.append(
                f"dropped the truncated tail: {self.dropped_bytes} bytes,"
                f" {self.dropped_records} incomplete records{kept}"
            )
        out.append("rewrote " + ", ".join(self.rewritten))
        return out


def _yaml() -> YAML:
    yaml = YAML(typ="safe")
    yaml.default_flow_style = False
    return yaml


def _old_metadata(bag: Path) -> dict[str, Any] | None:
    """metadata.yaml's rosbag2_bagfile_information, None if missing or unreadable."""
    try:
        info = _yaml().load((bag / METADATA).read_text())["rosbag2_bagfile_information"]
    except Exception:  # noqa: BLE001 - missing, truncated or not YAML: rebuilt
        return None
    return info if isinstance(info, dict) else None


def mcap_files(bag: Path) -> list[Path]:
    """The bag's MCAP files: those its metadata names, else every *.mcap in it, by name."""
    old = _old_metadata(bag)
    named = [bag / str(p) for p in (old or {}).get("relative_file_paths") or []]
    if named and all(p.is_file() and p.suffix == ".mcap" for p in named):
        return named
    return sorted(bag.glob("*.mcap"))


def unclosed(bag: str | Path) -> bool:
    """A bag folder whose MCAP files were not all closed, or that lacks metadata.yaml."""
    path = Path(bag)
    files = sorted(path.glob("*.mcap")) if path.is_dir() else []
    if not files:
        return False
    if not (path / METADATA).is_file():
        return True
    for f in files:
        with open(f, "rb") as fh:
            if fh.seek(0, 2) < 2 * len(MAGIC):
                return True
            fh.seek(-len(MAGIC), 2)
            if fh.read() != MAGIC:  # a closed MCAP file ends with its magic
                return True
    return False


def _scans(bag: Path, salvage: bool) -> list[Scan]:
    if not bag.is_dir():
        raise RepairError(f"not a bag: {bag} is not a folder")
    files = mcap_files(bag)
    if not files:
        what = (
            "a SQLite bag (`ros2 bag reindex` repairs those)"
            if any(bag.glob("*.db3"))
            else ("not a bag")
        )
        raise RepairError(f"{bag} holds no MCAP file: {what}")
    try:
        return [scan(f, salvage) for f in files]
    except McapDamage as exc:
        raise RepairError(f"cannot repair {bag}: {exc}") from None
    except OSError as exc:
        raise RepairError(f"cannot read {bag}: {exc.strerror} ({exc.filename})") from None


def _topics(scans: list[Scan]) -> dict[str, tuple[str, str, bytes, int]]:
    """{topic: (type, serialization format, channel metadata, messages)} of every file."""
    out: dict[str, tuple[str, str, bytes, int]] = {}
    for s in scans:
        counts = s.tally().counts
        for cid, ch in s.channels.items():
            schema = s.schemas.get(ch.schema_id, b"")
            msgtype = schema[6 : 6 + int.from_bytes(schema[2:6], "little")].decode()
            before = out[ch.topic][3] if ch.topic in out else 0
            out[ch.topic] = (msgtype, ch.encoding, ch.metadata, before + counts.get(cid, 0))
    return out


def _channel_value(metadata: bytes, key: str) -> str:
    """The value of `key` in a channel's metadata map ('' if absent)."""
    pos = 0
    while pos + 4 <= len(metadata):
        (n,) = struct.unpack_from("<I", metadata, pos)
        k = metadata[pos + 4 : pos + 4 + n].decode()
        pos += 4 + n
        (m,) = struct.unpack_from("<I", metadata, pos)
        if k == key:
            return metadata[pos + 4 : pos + 4 + m].decode()
        pos += 4 + m
    return ""


def _type_hash(msgtype: str, metadata: bytes) -> str:
    given = _channel_value(metadata, "topic_type_hash")  # rosbag2's writer records it
    if given:
        return given
    try:
        return str(typestore().hash_rihs01(msgtype))
    except Exception:  # noqa: BLE001 - a type outside Jazzy's store: no hash known
        return ""


def _span(t: Tally) -> int:
    """Duration (ns) from the first message to the last, as rosbags' writer counts it."""
    return max(0, t.end - t.start) if t.total else 0


def build_metadata(scans: list[Scan], old: dict[str, Any] | None) -> dict[str, Any]:
    """rosbag2_bagfile_information (version 9) as rosbags' writer writes it, from the MCAP
    data; the ROS distribution and custom data kept from `old`."""
    files, total = [], Tally()
    for s in scans:
        t = s.tally()
        total.merge(t)
        files.append((s.path.name, t))
    topics = [
        {
            "topic_metadata": {
                "name": name,
                "type": msgtype,
                "serialization_format": encoding,
                "offered_qos_profiles": dump_qos_v9(get_qos(metadata)),
                "type_description_hash": _type_hash(msgtype, metadata),
            },
            "message_count": count,
        }
        for name, (msgtype, encoding, metadata, count) in _topics(scans).items()
    ]
    return {
        "version": 9,
        "storage_identifier": "mcap",
        "relative_file_paths": [name for name, _ in files],
        "duration": {"nanoseconds": _span(total)},
        "starting_time": {"nanoseconds_since_epoch": total.start},
        "message_count": total.total,
        "topics_with_message_count": topics,
        "compression_format": "",
        "compression_mode": "",
        "files": [
            {
                "path": name,
                "starting_time": {"nanoseconds_since_epoch": t.start},
                "duration": {"nanoseconds": _span(t)},
                "message_count": t.total,
            }
            for name, t in files
        ],
        "custom_data": (old or {}).get("custom_data"),
        "ros_distro": (old or {}).get("ros_distro") or os.environ.get("ROS_DISTRO", "jazzy"),
    }


def _fingerprint(info: dict[str, Any] | None) -> object:
    """What metadata.yaml must say right: files, topics (name, type, count), count, span."""
    if info is None:
        return None
    try:
        return (
            info["version"],
            info["storage_identifier"],
            list(info["relative_file_paths"]),
            int(info["message_count"]),
            int(info["starting_time"]["nanoseconds_since_epoch"]),
            int(info["duration"]["nanoseconds"]),
            sorted(
                (t["topic_metadata"]["name"], t["topic_metadata"]["type"], int(t["message_count"]))
                for t in info["topics_with_message_count"]
            ),
            [(f["path"], int(f["message_count"])) for f in info.get("files") or []],
        )
    except (KeyError, TypeError, ValueError):
        return "unreadable"


def write_metadata(bag: Path, info: dict[str, Any]) -> None:
    """metadata.yaml, replaced whole (a temporary file renamed over it)."""
    text = StringIO()
    _yaml().dump({"rosbag2_bagfile_information": info}, text)
    tmp = bag / (METADATA + ".tmp")
    tmp.write_text(text.getvalue())
    tmp.replace(bag / METADATA)


def _write(pieces: list[Piece], source: Path, dest: Path, start: int = 0) -> None:
    """The pieces (ranges of `source`, new bytes) from byte `start` of `dest` on."""
    with open(source, "rb") as src, open(dest, "r+b" if start else "wb") as out:
        out.seek(start)
        out.truncate()
        for piece in pieces:
            if isinstance(piece, bytes):
                out.write(piece)
                continue
            src.seek(piece[0])
            left = piece[1] - piece[0]
            while left > 0:
                block = src.read(min(BLOCK, left))
                if not block:
                    raise OSError(f"{source.name} ended before byte {piece[1]}")
                out.write(block)
                left -= len(block)
        out.flush()
        os.fsync(out.fileno())


def _check(bag: Path, expected: dict[str, int]) -> None:
    """rosbags opens the bag and reads `expected` messages per topic from it."""
    got: dict[str, int] = dict.fromkeys(expected, 0)
    with Reader(bag) as reader:
        for conn, _, _ in reader.messages():
            got[conn.topic] = got.get(conn.topic, 0) + 1
    if got != expected:
        raise RepairError(f"the repaired bag reads {got}, not {expected}")


def _result(bag: Path, scans: list[Scan], rewritten: list[str]) -> RepairResult:
    return RepairResult(
        bag,
        {name: v[3] for name, v in _topics(scans).items()},
        sum(s.dropped_bytes for s in scans),
        sum(s.dropped_records for s in scans),
        sum(s.salvaged for s in scans),
        tuple(rewritten),
    )


def repair(bag: str | Path) -> RepairResult:
    """Make the MCAP bag `bag` readable again (see the module); RepairError if it cannot."""
    path = Path(bag)
    scans = _scans(path, salvage=True)
    old = _old_metadata(path)
    info = build_metadata(scans, old)
    broken = [s for s in scans if not s.closed]
    stale = _fingerprint(old) != _fingerprint(info)
    if not broken and not stale:
        return _result(path, scans, [])
    saved = (path / METADATA).read_bytes() if (path / METADATA).is_file() else None
    moved: list[Scan] = []
    try:
        for s in broken:
            tmp = s.path.with_name(s.path.name + ".repairing")
            _write(layout(s), s.path, tmp)
            if not scan(tmp).closed:
                raise RepairError(f"the rewritten {s.path.name} does not read back")
            s.path.rename(s.path.with_name(s.path.name + ORIGINAL))
            moved.append(s)
            tmp.rename(s.path)
        write_metadata(path, info)
        _check(path, _result(path, scans, []).messages)
    except Exception as exc:
        _restore(path, moved, saved)
        line = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise RepairError(f"cannot repair {path}: {line} (left as it was)") from None
    for s in moved:
        s.path.with_name(s.path.name + ORIGINAL).unlink()
    return _result(path, scans, [s.path.name for s in broken] + ([METADATA] if stale else []))


def _restore(bag: Path, moved: list[Scan], saved: bytes | None) -> None:
    """Put back the originals of a failed repair and its old metadata.yaml."""
    for s in moved:
        s.path.with_name(s.path.name + ORIGINAL).replace(s.path)
    for leftover in bag.glob("*.repairing"):
        leftover.unlink()
    meta = bag / METADATA
    if saved is None:
        meta.unlink(missing_ok=True)
    else:
        meta.write_bytes(saved)


def close_in_place(bag: str | Path) -> RepairResult:
    """Close the unclosed last MCAP file of `bag` where it lies (its writer could write no
    more: a full disk, a file size limit): cut it after its last complete chunk, append
    the summary and footer, write metadata.yaml. Where that does not fit, the chunks at the
    end are dropped one by one until it does. RepairError if nothing can be closed."""
    path = Path(bag)
    scans = _scans(path, salvage=False)
    s = scans[-1]
    while not s.closed:
        pieces = layout(s)
        head = pieces[0]
        if not isinstance(head, tuple) or any(isinstance(p, tuple) for p in pieces[1:]):
            raise RepairError(f"{s.path.name} cannot be closed in place")
        try:
            _write(pieces[1:], s.path, s.path, start=head[1])
            s.closed = True
        except OSError as exc:
            if not s.pieces:
                raise RepairError(f"cannot close {s.path.name}: {exc.strerror}") from None
            last = s.pieces.pop()
            s.dropped_bytes += max(last.end, getattr(last, "index_end", 0)) - last.start
    try:
        write_metadata(path, build_metadata(scans, _old_metadata(path)))
    except OSError as exc:
        raise RepairError(f"cannot write {path / METADATA}: {exc.strerror}") from None
    return _result(path, scans, [s.path.name, METADATA])


def main_repair(bag: str) -> int:
    """`vs bag repair BAG`: repair, print what was done; exit status 0, or 1 with one line."""
    try:
        result = repair(bag)
    except RepairError as exc:
        print(f"vs bag repair: {exc}", file=sys.stderr)
        return 1
    print("\n".join(result.lines()))
    return 0
