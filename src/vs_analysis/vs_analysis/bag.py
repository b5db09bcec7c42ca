"""Read a rosbag2 bag (MCAP or SQLite, written by any recorder) into time series.

Each topic becomes stamps (header stamps, s), receive times (log times, s) and the fields asked
for. Bad bags give BagError with one line saying what to do.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore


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
    obj = msg
    for part in field.split("."):
        if part.endswith("]"):
            name, idx = part[:-1].split("[")
            seq = getattr(obj, name)
            obj = seq[int(idx)] if len(seq) > int(idx) else float("nan")
        else:
            obj = getattr(obj, part)
    return float(obj)  # type: ignore[arg-type]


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


def read_series(
    bag: str | Path, wanted: dict[str, str], namespace: str | None = None
) -> dict[str, Series]:
    """{topic: field} -> {topic: Series}; fields like 'position[0]' or 'point.x'. Topics are
    found in whichever namespace the bag recorded them (match_topics)."""
    path = Path(bag)
    if not path.exists():
        raise BagError(f"no bag at {bag}")
    store = get_typestore(Stores.ROS2_JAZZY)
    try:
        reader = Reader(path)
        reader.open()
    except Exception as exc:  # rosbags raises several types for broken bags
        raise BagError(
            f"cannot open bag {bag}: {str(exc).splitlines()[0]} "
            "(is it complete? a bag killed with SIGKILL may lack its index)"
        ) from None
    try:
        rows: dict[str, list[tuple[float, float, float]]] = {t: [] for t in wanted}
        found = match_topics([c.topic for c in reader.connections], list(wanted), namespace)
        key = {v: k for k, v in found.items()}  # the bag's topic -> the wanted name
        conns = [c for c in reader.connections if c.topic in key]
        # (an empty list would make rosbags read every topic)
        for conn, t_ns, raw in reader.messages(connections=conns) if conns else ():
            msg = store.deserialize_cdr(raw, conn.msgtype)
            st = msg.header.stamp
            want = key[conn.topic]
            rows[want].append((st.sec + st.nanosec * 1e-9, t_ns * 1e-9, _value(msg, wanted[want])))
        for conn in conns:  # a damaged chunk can lose messages silently: count them
            got, expected = len(rows[key[conn.topic]]), conn.msgcount
            if expected and got < expected:
                raise BagError(
                    f"bag {bag} is corrupt: read {got} of {expected} messages on {conn.topic}"
                    " (re-record it, or repair it with `mcap recover`)"
                )
    except BagError:
        raise
    except Exception as exc:
        raise BagError(f"bag {bag} is corrupt or truncated: {str(exc).splitlines()[0]}") from None
    finally:
        reader.close()
    out = {}
    for topic, r in rows.items():
        a = np.array(r, dtype=float).reshape(-1, 3)
        order = np.argsort(a[:, 0], kind="stable")
        out[topic] = Series(a[order, 0], a[order, 1], a[order, 2])
    return out
