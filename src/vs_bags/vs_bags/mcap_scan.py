"""The raw messages of chosen topics of an MCAP file in one pass over its records.

rosbags' reader builds a tuple per message through several generator layers (about 4 us a
message); a long recording holds millions. This scan walks the data section's records with
`struct.unpack_from` (MCAP specification: records are an opcode byte and a uint64 length;
chunks hold records, compressed or not), keeps the data of the chosen channels and skips the
rest by their lengths. Messages come out in the order rosbags gives them: by log time, ties in
file order. Anything unexpected raises McapScanError and the caller reads with rosbags.
"""

from __future__ import annotations

import mmap
import struct
from pathlib import Path

import numpy as np

MAGIC = b"\x89MCAP0\r\n"
OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_DATA_END = 0x04, 0x05, 0x06, 0x0F
_OP_LEN = struct.Struct("<BQ")
_MSG = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
_CHUNK = struct.Struct("<QQQI")  # start, end, uncompressed size, uncompressed crc
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")


class McapScanError(Exception):
    """The file is not a plain MCAP file this scan reads: read it with rosbags instead."""


def _string(buf: bytes | mmap.mmap, pos: int) -> tuple[str, int]:
    (n,) = _U32.unpack_from(buf, pos)
    return bytes(buf[pos + 4 : pos + 4 + n]).decode(), pos + 4 + n


def _decompress(data: bytes, compression: str, size: int, crc: int) -> bytes:
    if compression == "":
        return data
    try:  # rosbags' own chunk decoder (lz4, zstd), with its size and checksum checks
        from rosbags.rosbag2.storage_mcap import decompress
    except ImportError as exc:  # another rosbags: its reader will do
        raise McapScanError(f"no decoder for {compression} chunks") from exc
    try:
        return decompress(data, compression, size, crc)
    except Exception as exc:  # rosbags' ReaderError and the decoders' errors
        raise McapScanError(str(exc)) from None


class _Scan:
    def __init__(self, topics: set[str]) -> None:
        self.topics = topics
        self.channels: dict[int, str] = {}
        self.data: dict[str, list[bytes]] = {t: [] for t in topics}
        self.times: dict[str, list[int]] = {t: [] for t in topics}

    def records(self, buf: bytes | mmap.mmap, pos: int, end: int, top: bool) -> None:
        keep = self.channels
        while pos < end:
            op, length = _OP_LEN.unpack_from(buf, pos)
            body, pos = pos + 9, pos + 9 + length
            if pos > end:
                raise McapScanError("a record runs past its end (truncated file?)")
            if op == OP_MESSAGE:
                cid, _, log_time, _ = _MSG.unpack_from(buf, body)
                topic = keep.get(cid)
                if topic is not None:
                    self.data[topic].append(bytes(buf[body + 22 : pos]))
                    self.times[topic].append(log_time)
            elif op == OP_CHANNEL:
                (cid,) = _U16.unpack_from(buf, body)
                topic, _ = _string(buf, body + 4)
                if topic in self.topics:
                    keep[cid] = topic
            elif op == OP_CHUNK:
                if not top:
                    raise McapScanError("a chunk inside a chunk")
                _, _, size, crc = _CHUNK.unpack_from(buf, body)
                compression, at = _string(buf, body + 28)
                (n,) = _U64.unpack_from(buf, at)
                inner = _decompress(bytes(buf[at + 8 : at + 8 + n]), compression, size, crc)
                self.records(inner, 0, len(inner), top=False)
            elif op == OP_DATA_END and top:
                return


def scan(paths: list[Path], topics: set[str]) -> dict[str, tuple[list[bytes], list[int]]]:
    """{topic: (raw CDR of each message, log times ns)} for `topics` in the MCAP files
    `paths` (one bag's, in order), in rosbags' order."""
    s = _Scan(topics)
    for path in paths:
        _scan_file(path, s)
    out = {}
    for topic in topics:
        times = np.asarray(s.times[topic], dtype=np.int64)
        order = np.argsort(times, kind="stable")
        raws = s.data[topic]
        out[topic] = ([raws[i] for i in order], times[order].tolist())
    return out


def _scan_file(path: Path, s: _Scan) -> None:
    s.channels = {}  # channel ids are per file
    with open(path, "rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as mm:
        if mm[: len(MAGIC)] != MAGIC:
            raise McapScanError(f"{path.name} is not an MCAP file")
        end = len(mm) - len(MAGIC) if mm[-len(MAGIC) :] == MAGIC else len(mm)
        try:
            s.records(mm, len(MAGIC), end, top=True)
        except struct.error as exc:
            raise McapScanError(f"a record cannot be read: {exc}") from None
