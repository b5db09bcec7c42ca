"""Read a rosbag2 bag (MCAP or SQLite, written by any recorder) into time series.

Each topic becomes stamps (header stamps, s), receive times (log times, s) and the fields asked
for. Bad bags give BagError with one line saying what to do.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.reader import DirectoryReader
from rosbags.typesys.store import Typestore

from .cdr import decode
from .mcap_scan import McapScanError, scan
from .typestore import typestore


class BagError(Exception):
    """The bag cannot be read or lacks what the analysis needs."""


@dataclass(frozen=True)
class Series:
    """One topic: header stamps (s), log times (s) and a value per message."""

    stamp: np.ndarray
    received: np.ndarray
    value: np.ndarray

    def __len__(self) -> int:
        return int(self.stamp.size)


def _value(msg: object, field: str) -> float:
    obj: Any = msg  # a field of the message, then of that field...
    for part in field.split("."):
        if part.endswith("]"):
            name, idx = part[:-1].split("[")
            seq = getattr(obj, name)
            obj = seq[int(idx)] if len(seq) > int(idx) else float("nan")
        else:
            obj = getattr(obj, part)
    return float(obj)


def match_topics(
    present: list[str], wanted: list[str], namespace: str | None = None
) -> dict[str, str]:
    """{wanted topic: the bag's topic}. A wanted '/tracker/centroid' is the bag's topic of that
    name, or the one in a namespace ('/left/tracker/centroid') when it is the only one; with
    `namespace` given, only the topic in it. Several namespaces and none chosen: BagError."""
    out = {}
    for want in wanted:
        tail = "/" + want.strip("/")
        if namespace is not None:
            ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
            hits = [t for t in present if t == ns + tail]
        elif tail in present:
            hits = [tail]
        else:
            hits = [t for t in present if t.endswith(tail)]
        if len(hits) > 1:
            raise BagError(
                f"the bag holds {tail} in several namespaces ({', '.join(sorted(hits))}):"
                " choose one (--namespace)"
            )
        if hits:
            out[want] = hits[0]
    return out


def open_reader(bag: str | Path) -> Reader:
    """An open rosbags Reader, or BagError saying in one line why the bag cannot be opened."""
    path = Path(bag)
    if not path.exists():
        raise BagError(f"no bag at {bag}")
    try:
        reader = Reader(path)
        reader.open()
    except Exception as exc:  # rosbags raises several types for broken bags
        raise BagError(
            f"cannot open bag {bag}: {str(exc).splitlines()[0]} "
            f"(is it complete? a bag whose recorder was killed: `vs bag repair {bag}`)"
        ) from None
    return reader


@contextmanager
def reading(bag: str | Path, trouble: str = "is corrupt or truncated") -> Iterator[Reader]:
    """An open Reader for a with-block; anything rosbags raises inside it becomes one BagError
    line, "bag BAG <trouble>: <what rosbags said>"; the reader is closed either way."""
    reader = open_reader(bag)
    try:
        yield reader
    except BagError:
        raise
    except Exception as exc:  # rosbags and the decoders raise many types
        raise BagError(f"bag {bag} {trouble}: {str(exc).splitlines()[0]}") from None
    finally:
        reader.close()


def topic_counts(bag: str | Path) -> dict[str, int]:
    """{topic: messages} from the bag's index (no message is read)."""
    reader = open_reader(bag)
    try:
        out: dict[str, int] = {}
        for c in reader.connections:
            out[c.topic] = out.get(c.topic, 0) + int(c.msgcount)
        return out
    finally:
        reader.close()


# metadata.yaml's custom_data key of what the project's recorder lost (JSON: topic to messages)
LOST_KEY = "vs_recorder.lost"


def recorder_losses(bag: str | Path) -> dict[str, int] | None:
    """{topic: messages the recorder lost} as the project's recorder wrote it into the bag's
    metadata (custom_data LOST_KEY; topics whose count it knew); None for a bag without it
    (another recorder, an older one, a bag closed after a write failed)."""
    import json

    from ruamel.yaml import YAML, YAMLError

    try:
        meta = YAML(typ="safe").load((Path(bag) / "metadata.yaml").read_text())
        raw = (meta["rosbag2_bagfile_information"].get("custom_data") or {})[LOST_KEY]
        return {str(k): int(v) for k, v in json.loads(raw).items()}
    except (OSError, KeyError, TypeError, ValueError, AttributeError, YAMLError):
        return None


def read_series(
    bag: str | Path, wanted: dict[str, str], namespace: str | None = None, bulk: bool = True
) -> dict[str, Series]:
    """{topic: field} -> {topic: Series}; fields like 'position[0]' or 'point.x'. Topics are
    found in whichever namespace the bag recorded them (match_topics). From MCAP files the
    raw messages come from one scan of the records (vs_bags.mcap_scan), PointStamped and
    JointState are decoded in bulk from their raw CDR (vs_bags.cdr), other types message
    by message with rosbags: the same arrays as bulk=False, rosbags for every message."""
    store = typestore()
    with reading(bag) as reader:
        raws: dict[str, list[bytes]] = {t: [] for t in wanted}
        times: dict[str, list[int]] = {t: [] for t in wanted}
        found = match_topics([c.topic for c in reader.connections], list(wanted), namespace)
        key = {v: k for k, v in found.items()}  # the bag's topic -> the wanted name
        conns = [c for c in reader.connections if c.topic in key]
        types = {key[c.topic]: c.msgtype for c in conns}
        if len({(c.topic, c.msgtype) for c in conns}) > len({c.topic for c in conns}):
            raise BagError(f"bag {bag} records one topic with several message types")
        fast = _scanned(reader, {c.topic for c in conns}) if bulk and conns else None
        if fast is not None:
            for topic, (r, ts) in fast.items():
                raws[key[topic]], times[key[topic]] = r, ts
        else:  # (an empty list would make rosbags read every topic)
            for conn, t_ns, raw in reader.messages(connections=conns) if conns else ():
                want = key[conn.topic]
                raws[want].append(raw)
                times[want].append(t_ns)
        for conn in conns:  # a damaged chunk can lose messages silently: count them
            got, expected = len(raws[key[conn.topic]]), conn.msgcount
            if expected and got < expected:
                raise BagError(
                    f"bag {bag} is corrupt: read {got} of {expected} messages on {conn.topic}"
                    " (re-record it, or repair it with `mcap recover`)"
                )
        out = {}
        for topic in wanted:
            out[topic] = _series(
                raws[topic], times[topic], types.get(topic, ""), wanted[topic], store, bulk
            )
    return out


def read_text(bag: str | Path, topic: str) -> list[str]:
    """The data of every std_msgs/String message on `topic` (any namespace), in order; [] when
    the bag does not record it."""
    store = typestore()
    with reading(bag) as reader:
        found = match_topics([c.topic for c in reader.connections], [topic])
        conns = [c for c in reader.connections if c.topic == found.get(topic)]
        if not conns or conns[0].msgtype != "std_msgs/msg/String":
            return []
        out = []
        for conn, _, raw in reader.messages(connections=conns):
            msg: Any = store.deserialize_cdr(raw, conn.msgtype)
            out.append(str(msg.data))
        return out


def _scanned(reader: Reader, topics: set[str]) -> dict[str, tuple[list[bytes], list[int]]] | None:
    """The topics' raw messages by vs_bags.mcap_scan when the bag is MCAP files; None
    (read with rosbags) for SQLite bags, another rosbags layout or a file the scan refuses."""
    storage, root = reader.storage, reader.path
    if not isinstance(storage, DirectoryReader) or not isinstance(root, Path):
        return None  # a single storage file given, not a bag directory
    try:
        paths = [root / f["path"] for f in storage.files]
        mcap = [type(x).__name__ == "McapReader" for x in storage.storages]
    except (AttributeError, KeyError, TypeError):
        return None
    if not paths or not all(mcap) or len(mcap) != len(paths):
        return None
    try:
        return scan(paths, topics)
    except (McapScanError, OSError, ValueError):
        return None


def _series(
    raws: list[bytes], times: list[int], msgtype: str, field: str, store: Typestore, bulk: bool
) -> Series:
    """One topic's messages as a Series sorted by header stamp (stable: ties keep bag order)."""

    def slow(raw: bytes) -> tuple[float, float]:
        msg: Any = store.deserialize_cdr(raw, msgtype)  # rosbags' classes: fields untyped
        st = msg.header.stamp
        return st.sec + st.nanosec * 1e-9, _value(msg, field)

    if bulk:
        stamp, value, _ = decode(raws, msgtype, field, slow)
    else:
        pairs = np.array([slow(r) for r in raws], dtype=float).reshape(-1, 2)
        stamp, value = pairs[:, 0], pairs[:, 1]
    received = np.asarray(times, dtype=np.int64) * 1e-9
    order = np.argsort(stamp, kind="stable")
    return Series(stamp[order], received[order], value[order])
