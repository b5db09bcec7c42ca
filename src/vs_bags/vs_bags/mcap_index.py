"""What a repair keeps of an MCAP file whose writer stopped before closing it.

`scan` walks the file's records (MCAP specification: an opcode byte and a uint64 length each;
chunks hold schemas, channels and messages) up to the summary, or up to the first record cut
off by the end of the file. It keeps every complete record before that cut, and of a truncated
uncompressed chunk the complete records it holds. `layout` then says how to write the file
again: byte ranges of the original, message indexes where a chunk lacks them, and a new data
end, summary (schemas, channels, chunk indexes, statistics, summary offsets) and footer.
"""

from __future__ import annotations

import mmap
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path

from .mcap_scan import MAGIC

OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 1, 2, 3, 4, 5, 6
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_STATISTICS, OP_SUMMARY_OFFSET, OP_DATA_END = 7, 8, 11, 14, 15
OP_ATTACHMENT, OP_ATTACHMENT_INDEX, OP_METADATA, OP_METADATA_INDEX = 9, 10, 12, 13
SUMMARY_OPS = {
    OP_FOOTER, OP_CHUNK_INDEX, OP_ATTACHMENT_INDEX, OP_STATISTICS, OP_METADATA_INDEX,
    OP_SUMMARY_OFFSET,
}  # fmt: skip
FOOTER_SIZE = 9 + 20 + len(MAGIC)  # footer record (summary start, its offsets, crc) and magic
_OP_LEN = struct.Struct("<BQ")
_CHUNK_HEAD = struct.Struct("<QQQI")  # message start, end, uncompressed size, crc
_MSG_HEAD = struct.Struct("<HIQ")  # channel, sequence, log time
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")
NO_TIME = 2**63 - 1  # the start time of no message (rosbags writes it so)

Buffer = bytes | mmap.mmap


class McapDamage(Exception):
    """The file is damaged in a way a truncation does not explain (one line)."""


@dataclass
class Tally:
    """Messages per channel and their log-time span (ns)."""

    counts: dict[int, int] = field(default_factory=dict)
    start: int = NO_TIME
    end: int = 0

    def add(self, channel: int, log_time: int) -> None:
        self.counts[channel] = self.counts.get(channel, 0) + 1
        self.start, self.end = min(self.start, log_time), max(self.end, log_time)

    def merge(self, other: Tally) -> None:
        for cid, n in other.counts.items():
            self.counts[cid] = self.counts.get(cid, 0) + n
        self.start, self.end = min(self.start, other.start), max(self.end, other.end)

    @property
    def total(self) -> int:
        return sum(self.counts.values())


@dataclass
class Channel:
    """A channel record: its body as written, and what the metadata needs of it."""

    body: bytes
    schema_id: int
    topic: str
    encoding: str
    metadata: bytes  # the map<string, string>'s entries, as written


@dataclass
class Plain:
    """Records kept as written (outside chunks): byte range [start, end) of the file."""

    start: int
    end: int
    tally: Tally = field(default_factory=Tally)
    metadata: int = 0  # metadata records in it
    attachments: int = 0


@dataclass
class Chunk:
    """A chunk record: at [start, end) of the file, or rebuilt (`body`) from a truncated one;
    its message indexes at [end, index_end) when they follow it complete."""

    start: int
    end: int
    compression: str
    compressed_size: int
    uncompressed_size: int
    tally: Tally
    body: bytes | None = None
    index: dict[int, int] = field(default_factory=dict)  # channel -> its index's offset
    indexed: dict[int, int] = field(default_factory=dict)  # channel -> messages indexed
    index_end: int = 0

    @property
    def size(self) -> int:
        return 9 + len(self.body) if self.body is not None else self.end - self.start

    def index_complete(self) -> bool:
        """Its message indexes follow it and index each of its messages."""
        counts = {cid: n for cid, n in self.tally.counts.items() if n}
        return self.body is None and bool(self.index) and self.indexed == counts


@dataclass
class Scan:
    """What a file holds up to its summary or its cut."""

    path: Path
    size: int
    header_end: int
    pieces: list[Plain | Chunk] = field(default_factory=list)
    schemas: dict[int, bytes] = field(default_factory=dict)  # id -> record body
    channels: dict[int, Channel] = field(default_factory=dict)
    closed: bool = False  # a valid footer and summary: the file needs no rewrite
    cut: int | None = None  # where an incomplete record starts (the dropped tail)
    dropped_bytes: int = 0
    dropped_records: int = 0
    salvaged: int = 0  # messages kept of a truncated chunk

    def tally(self) -> Tally:
        out = Tally()
        for piece in self.pieces:
            out.merge(piece.tally)
        return out


def _string(buf: Buffer, pos: int) -> tuple[str, int]:
    (n,) = _U32.unpack_from(buf, pos)
    return bytes(buf[pos + 4 : pos + 4 + n]).decode(), pos + 4 + n


def _channel(body: bytes) -> tuple[int, Channel]:
    cid, schema_id = struct.unpack_from("<HH", body, 0)
    topic, at = _string(body, 4)
    encoding, at = _string(body, at)
    (n,) = _U32.unpack_from(body, at)
    return cid, Channel(body, schema_id, topic, encoding, body[at + 4 : at + 4 + n])


def _decompress(data: bytes, compression: str, size: int, crc: int) -> bytes:
    if compression == "":
        if crc and zlib.crc32(data) != crc:
            raise McapDamage("a chunk's checksum does not match its records")
        return data
    from rosbags.rosbag2.storage_mcap import decompress

    try:
        return decompress(data, compression, size, crc)
    except Exception as exc:  # rosbags' ReaderError and the decoders' errors
        raise McapDamage(f"a {compression} chunk cannot be decoded: {exc}") from None


def inner_records(scan: Scan, data: bytes, tally: Tally, partial: bool) -> int:
    """Register the schemas and channels of a chunk's records and tally its messages; the
    bytes of complete records (all of them unless `partial`, a truncated chunk's)."""
    pos = 0
    while pos < len(data):
        if pos + 9 > len(data):
            break
        op, length = _OP_LEN.unpack_from(data, pos)
        end = pos + 9 + length
        if end > len(data):
            break
        body = data[pos + 9 : end]
        try:
            if op == OP_SCHEMA:
                scan.schemas[_U16.unpack_from(body)[0]] = body
            elif op == OP_CHANNEL:
                cid, channel = _channel(body)
                scan.channels[cid] = channel
            elif op == OP_MESSAGE:
                cid, _, log_time = _MSG_HEAD.unpack_from(body)
                tally.add(cid, log_time)
        except (struct.error, UnicodeDecodeError):
            if partial:
                break
            raise McapDamage(f"a record in a chunk cannot be read (opcode {op})") from None
        pos = end
    if pos < len(data) and not partial:
        raise McapDamage("a chunk's last record runs past the chunk")
    return pos


def _chunk(scan: Scan, buf: Buffer, start: int, end: int) -> Chunk:
    body = start + 9
    _, _, usize, crc = _CHUNK_HEAD.unpack_from(buf, body)
    compression, at = _string(buf, body + 28)
    (n,) = _U64.unpack_from(buf, at)
    if at + 8 + n != end:
        raise McapDamage(f"the chunk at byte {start} has inconsistent lengths")
    data = _decompress(bytes(buf[at + 8 : at + 8 + n]), compression, usize, crc)
    tally = Tally()
    inner_records(scan, data, tally, partial=False)
    return Chunk(start, end, compression, n, usize, tally)


def _salvage(scan: Scan, buf: Buffer, start: int) -> Chunk | None:
    """The complete records of the truncated uncompressed chunk at `start`, as a new chunk;
    None when nothing is complete or the chunk is compressed."""
    body = start + 9
    try:
        compression, at = _string(buf, body + 28)
        _U64.unpack_from(buf, at)
    except (struct.error, UnicodeDecodeError):
        return None
    if compression != "":
        return None
    data = bytes(buf[at + 8 : scan.size])
    tally = Tally()
    kept = inner_records(scan, data, tally, partial=True)
    if kept == 0:
        return None
    records = data[:kept]
    head = _CHUNK_HEAD.pack(tally.start if tally.total else 0, tally.end, kept, zlib.crc32(records))
    new = head + _U32.pack(0) + _U64.pack(kept) + records
    scan.salvaged = tally.total
    scan.dropped_bytes -= kept
    scan.dropped_records = 1 if kept < len(data) else 0
    return Chunk(start, start, "", kept, kept, tally, body=new)


def _footer_summary_start(buf: Buffer, size: int, data_start: int) -> int | None:
    """The summary's offset (0: none) if the file ends with a valid footer, else None."""
    if size < data_start + FOOTER_SIZE or buf[size - len(MAGIC) : size] != MAGIC:
        return None
    at = size - FOOTER_SIZE
    op, length = _OP_LEN.unpack_from(buf, at)
    if op != OP_FOOTER or length != 20:
        return None
    (summary,) = _U64.unpack_from(buf, at + 9)
    if summary and not data_start <= summary <= at:
        return None
    return int(summary)


def _plain(scan: Scan, start: int, end: int) -> Plain:
    last = scan.pieces[-1] if scan.pieces else None
    if isinstance(last, Plain) and last.end == start:
        last.end = end
        return last
    piece = Plain(start, end)
    scan.pieces.append(piece)
    return piece


def _record(scan: Scan, buf: Buffer, op: int, start: int, end: int) -> None:
    """Take in the complete top-level record at [start, end)."""
    body = start + 9
    last = scan.pieces[-1] if scan.pieces else None
    if op == OP_CHUNK:
        scan.pieces.append(_chunk(scan, buf, start, end))
    elif op == OP_MESSAGE_INDEX:  # kept with its chunk when it follows it
        if isinstance(last, Chunk) and start == (last.index_end or last.end):
            cid, n = struct.unpack_from("<HI", buf, body)
            last.index[cid] = start
            last.indexed[cid] = n // 16
            last.index_end = end
    elif op in SUMMARY_OPS:
        pass  # a stale summary's: rebuilt
    elif op == OP_SCHEMA:
        _plain(scan, start, end)
        scan.schemas[_U16.unpack_from(buf, body)[0]] = bytes(buf[body:end])
    elif op == OP_CHANNEL:
        _plain(scan, start, end)
        cid, channel = _channel(bytes(buf[body:end]))
        scan.channels[cid] = channel
    else:  # messages, metadata, attachments outside chunks: kept as written
        piece = _plain(scan, start, end)
        if op == OP_MESSAGE:
            cid, _, log_time = _MSG_HEAD.unpack_from(buf, body)
            piece.tally.add(cid, log_time)
        piece.metadata += op == OP_METADATA
        piece.attachments += op == OP_ATTACHMENT


def scan(path: Path, salvage: bool = True) -> Scan:
    """What `path` holds (McapDamage: not an MCAP file, or damaged before its end)."""
    with open(path, "rb") as f:
        size = f.seek(0, 2)
        if size == 0:
            raise McapDamage(f"{path.name} is empty: nothing was recorded (delete the bag)")
        with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as buf:
            return _scan(path, buf, size, salvage)


def _scan(path: Path, buf: Buffer, size: int, salvage: bool) -> Scan:
    if buf[: len(MAGIC)] != MAGIC:
        raise McapDamage(f"{path.name} is not an MCAP file")
    pos = len(MAGIC)
    op, length = _OP_LEN.unpack_from(buf, pos) if size >= pos + 9 else (0, 0)
    if op != OP_HEADER or pos + 9 + length > size:
        raise McapDamage(f"{path.name} holds no complete MCAP header")
    out = Scan(path, size, pos + 9 + length)
    pos = out.header_end
    summary = _footer_summary_start(buf, size, pos)
    stop = (summary or size - FOOTER_SIZE) if summary is not None else size
    while pos < stop:
        if pos + 9 > stop:
            break
        op, length = _OP_LEN.unpack_from(buf, pos)
        end = pos + 9 + length
        if end > stop:
            break
        if op == OP_DATA_END:
            out.closed = summary is not None
            if not out.closed:  # closed but its footer is lost: the summary is rebuilt
                out.cut, out.dropped_bytes = pos, size - pos
            return out
        try:
            _record(out, buf, op, pos, end)
        except (struct.error, UnicodeDecodeError):
            raise McapDamage(f"the record at byte {pos} cannot be read (opcode {op})") from None
        pos = end
    if summary is not None and pos == stop:
        out.closed = True  # a footer, no data end record: as written
        return out
    out.cut, out.dropped_bytes, out.dropped_records = pos, size - pos, int(pos < size)
    if salvage and pos + 9 <= size and _OP_LEN.unpack_from(buf, pos)[0] == OP_CHUNK:
        chunk = _salvage(out, buf, pos)
        if chunk is not None:
            out.pieces.append(chunk)
    return out


def _record_bytes(op: int, body: bytes) -> bytes:
    return _OP_LEN.pack(op, len(body)) + body


def _map(pairs: dict[int, int]) -> bytes:
    entries = b"".join(struct.pack("<HQ", k, v) for k, v in pairs.items())
    return _U32.pack(len(entries)) + entries


def message_indexes(records: bytes, at: int) -> tuple[bytes, dict[int, int]]:
    """The message index records of a chunk's records (one per channel, by log time), and
    each one's offset in the file when they are written at byte `at`."""
    entries: dict[int, list[tuple[int, int]]] = {}
    pos = 0
    while pos < len(records):
        op, length = _OP_LEN.unpack_from(records, pos)
        if op == OP_MESSAGE:
            cid, _, log_time = _MSG_HEAD.unpack_from(records, pos + 9)
            entries.setdefault(cid, []).append((log_time, pos))
        pos += 9 + length
    out, offsets = bytearray(), {}
    for cid, pairs in entries.items():
        pairs.sort(key=lambda p: p[0])
        body = b"".join(_U64.pack(t) + _U64.pack(o) for t, o in pairs)
        offsets[cid] = at + len(out)
        out += _record_bytes(OP_MESSAGE_INDEX, struct.pack("<HI", cid, len(body)) + body)
    return bytes(out), offsets


def _chunk_records(scan: Scan, chunk: Chunk) -> bytes:
    """A chunk's records, decompressed (from the file, or its rebuilt body)."""
    if chunk.body is not None:
        return chunk.body[_CHUNK_HEAD.size + 4 + 8 :]
    with open(scan.path, "rb") as f:
        f.seek(chunk.start + 9)
        raw = f.read(chunk.end - chunk.start - 9)
    _, _, usize, crc = _CHUNK_HEAD.unpack_from(raw, 0)
    at = _CHUNK_HEAD.size + 4 + len(chunk.compression.encode())
    return _decompress(raw[at + 8 :], chunk.compression, usize, crc)


Piece = tuple[int, int] | bytes  # a byte range of the original file, or new bytes


def layout(scan: Scan) -> list[Piece]:
    """The repaired file: ranges of the original and new bytes, in order (adjacent ranges
    merged), ending with a data end record, the summary and the footer."""
    out: list[Piece] = [(0, scan.header_end)]
    pos = scan.header_end
    chunk_indexes, metadata, attachments = [], 0, 0

    def put(piece: Piece) -> None:
        nonlocal pos
        last = out[-1]
        if isinstance(piece, tuple) and isinstance(last, tuple) and last[1] == piece[0]:
            out[-1] = (last[0], piece[1])
        else:
            out.append(piece)
        pos += piece[1] - piece[0] if isinstance(piece, tuple) else len(piece)

    for piece in scan.pieces:
        if isinstance(piece, Plain):
            put((piece.start, piece.end))
            metadata, attachments = metadata + piece.metadata, attachments + piece.attachments
            continue
        chunk_at = pos
        if piece.body is not None:
            put(_record_bytes(OP_CHUNK, piece.body))
        else:
            put((piece.start, piece.end))
        if piece.index_complete():
            offsets = {cid: pos + (o - piece.end) for cid, o in piece.index.items()}
            put((piece.end, piece.index_end))
            index_size = piece.index_end - piece.end
        else:
            blob, offsets = message_indexes(_chunk_records(scan, piece), pos)
            put(blob)
            index_size = len(blob)
        t = piece.tally
        chunk_indexes.append(
            struct.pack("<QQQQ", t.start if t.total else 0, t.end, chunk_at, piece.size)
            + _map(offsets)
            + _U64.pack(index_size)
            + _U32.pack(len(piece.compression.encode()))
            + piece.compression.encode()
            + _U64.pack(piece.compressed_size)
            + _U64.pack(piece.uncompressed_size)
        )
    put(_summary(scan, pos, chunk_indexes, metadata, attachments))
    return out


def _summary(
    scan: Scan, pos: int, chunk_indexes: list[bytes], metadata: int, attachments: int
) -> bytes:
    """Data end, summary and footer, written at byte `pos`."""
    out = bytearray(_record_bytes(OP_DATA_END, _U32.pack(0)))
    summary_start = pos + len(out)
    groups = []
    t = scan.tally()
    stats = (
        struct.pack("<QHIIII", t.total, len(scan.schemas), len(scan.channels), attachments,
                    metadata, len(chunk_indexes))
        + struct.pack("<QQ", t.start if t.total else 0, t.end)
        + _map(dict(sorted(t.counts.items())))
    )  # fmt: skip
    for op, bodies in (
        (OP_SCHEMA, [scan.schemas[k] for k in sorted(scan.schemas)]),
        (OP_CHANNEL, [scan.channels[k].body for k in sorted(scan.channels)]),
        (OP_CHUNK_INDEX, chunk_indexes),
        (OP_STATISTICS, [stats]),
    ):
        if bodies:
            start = pos + len(out)
            out += b"".join(_record_bytes(op, b) for b in bodies)
            groups.append((op, start, pos + len(out) - start))
    offsets_start = pos + len(out)
    for op, start, length in groups:
        out += _record_bytes(OP_SUMMARY_OFFSET, struct.pack("<BQQ", op, start, length))
    out += _record_bytes(OP_FOOTER, struct.pack("<QQI", summary_start, offsets_start, 0))
    return bytes(out + MAGIC)
