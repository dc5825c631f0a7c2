"""MCAP record parsing: opcodes, the byte cursor, and one parser per record kind (no rclpy).

The file layout (MCAP spec, https://mcap.dev/spec): magic, a header record, the
data section (schemas, channels, chunks each followed by its message indexes,
metadata, a data-end record), the summary section (schemas, channels,
statistics, chunk and metadata indexes), the summary-offset records, the footer
and the magic again.  Every record is ``opcode (u8), length (u64), body``; all
integers are little-endian.  This module only turns bytes into records; what a
reader does with them (and with damage) is :mod:`slipctl.bag.container.reader`'s business.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass

from slipctl.core.errors import DomainError

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 1, 2, 3, 4, 5, 6
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_ATTACHMENT, OP_STATISTICS, OP_METADATA = 7, 8, 9, 11, 12
OP_METADATA_INDEX, OP_SUMMARY_OFFSET, OP_DATA_END = 13, 14, 15
#: Opcodes a data section may hold (anything else where a record starts is damage).
DATA_OPCODES = frozenset({OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_MESSAGE_INDEX,
                          OP_ATTACHMENT, 10, OP_METADATA, OP_DATA_END})
FOOTER_LEN = 1 + 8 + 8 + 8 + 4 + len(MAGIC)
#: Chunk compressions this reader can undo.
COMPRESSIONS = ("", "zstd", "lz4")


class BagError(DomainError):
    """A file is not a readable MCAP / rosbag2 bag; the message says why."""


@dataclass(frozen=True)
class SchemaInfo:
    """An MCAP schema: id, type name (``pkg/msg/Type``), encoding, definition text."""

    id: int
    name: str
    encoding: str
    data: str


@dataclass(frozen=True)
class ChannelInfo:
    """An MCAP channel (a topic): id, topic, schema id, message encoding, metadata."""

    id: int
    topic: str
    schema_id: int
    message_encoding: str
    metadata: dict[str, str]


@dataclass(frozen=True)
class RawMessage:
    """One message: channel, times [ns], serialized data."""

    channel: ChannelInfo
    log_time: int
    publish_time: int
    sequence: int
    data: bytes


@dataclass(frozen=True)
class ChunkHeader:
    """A chunk record's fields; ``data`` is the (compressed) records payload."""

    start: int            # first message log time [ns]
    end: int              # last message log time [ns]
    uncompressed_size: int
    crc: int              # CRC-32 of the uncompressed payload, 0: none
    compression: str
    data: bytes


@dataclass(frozen=True)
class ChunkIndex:
    """A chunk index record: where a chunk is and where its message indexes are."""

    start: int            # first message log time [ns]
    end: int              # last message log time [ns]
    offset: int           # file offset of the chunk record
    length: int           # chunk record length including opcode and length [bytes]
    message_index_offsets: dict[int, int]   # channel id -> file offset
    message_index_length: int
    compression: str
    compressed_size: int
    uncompressed_size: int


class Buf:
    """Cursor over record bytes with MCAP primitive readers (BagError past the end)."""

    __slots__ = ("buf", "pos")

    def __init__(self, b: bytes | memoryview) -> None:
        self.buf = b
        self.pos = 0

    def _need(self, n: int) -> None:
        if self.pos + n > len(self.buf):
            raise BagError("record field runs past its record")

    def u16(self) -> int:
        self._need(2)
        (v,) = struct.unpack_from("<H", self.buf, self.pos)
        self.pos += 2
        return int(v)

    def u32(self) -> int:
        self._need(4)
        (v,) = struct.unpack_from("<I", self.buf, self.pos)
        self.pos += 4
        return int(v)

    def u64(self) -> int:
        self._need(8)
        (v,) = struct.unpack_from("<Q", self.buf, self.pos)
        self.pos += 8
        return int(v)

    def raw(self, n: int) -> bytes:
        self._need(n)
        v = bytes(self.buf[self.pos:self.pos + n])
        self.pos += n
        return v

    def string(self) -> str:
        return self.raw(self.u32()).decode("utf-8", "replace")

    def str_map(self) -> dict[str, str]:
        n = self.u32()
        end = self.pos + n
        out = {}
        while self.pos < end:
            k = self.string()
            out[k] = self.string()
        return out


def records(data: bytes | memoryview, start: int = 0, end: int | None = None
            ) -> Iterator[tuple[int, memoryview]]:
    """(opcode, body) of the records in ``data[start:end]``; BagError if one is cut."""
    view = memoryview(data)
    stop = len(view) if end is None else end
    p = start
    while p < stop:
        if p + 9 > stop:
            raise BagError(f"record header cut at {p}")
        op = view[p]
        (n,) = struct.unpack_from("<Q", view, p + 1)
        if p + 9 + n > stop:
            raise BagError(f"{opname(op)} record at {p} is cut ({stop - p - 9} of {n} bytes)")
        yield op, view[p + 9:p + 9 + n]
        p += 9 + n


def opname(op: int) -> str:
    """Readable name of an opcode (``chunk``, ``message-index``, ...)."""
    return {1: "header", 2: "footer", 3: "schema", 4: "channel", 5: "message", 6: "chunk",
            7: "message-index", 8: "chunk-index", 9: "attachment", 10: "attachment-index",
            11: "statistics", 12: "metadata", 13: "metadata-index", 14: "summary-offset",
            15: "data-end"}.get(op, f"opcode-0x{op:02x}")


def decompress(compression: str, data: bytes, size: int) -> bytes:
    """The uncompressed chunk payload (``size`` bytes expected); BagError if it fails."""
    if compression == "":
        return data
    try:
        if compression == "zstd":
            import zstandard

            return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        if compression == "lz4":
            try:
                import lz4.frame  # type: ignore[import-not-found,unused-ignore]
            except ImportError:
                raise BagError("chunk compression lz4 needs the 'lz4' package") from None
            return bytes(lz4.frame.decompress(data))
    except BagError:
        raise
    except Exception as exc:  # the codecs raise their own error types on bad data
        raise BagError(f"chunk does not decompress ({exc})") from None
    raise BagError(f"unknown chunk compression {compression!r}")


def parse_schema(body: bytes | memoryview) -> SchemaInfo:
    """A schema record."""
    b = Buf(body)
    sid = b.u16()
    name, enc = b.string(), b.string()
    data = b.raw(b.u32()).decode("utf-8", "replace")
    return SchemaInfo(sid, name, enc, data)


def parse_channel(body: bytes | memoryview) -> ChannelInfo:
    """A channel record."""
    b = Buf(body)
    cid = b.u16()
    sid = b.u16()
    topic, enc = b.string(), b.string()
    return ChannelInfo(cid, topic, sid, enc, b.str_map())


def parse_chunk(body: bytes | memoryview) -> ChunkHeader:
    """A chunk record (the payload still compressed)."""
    b = Buf(body)
    t0, t1, usize = b.u64(), b.u64(), b.u64()
    crc = b.u32()
    comp = b.string()
    data = b.raw(b.u64())
    return ChunkHeader(t0, t1, usize, crc, comp, data)


def chunk_payload(chunk: ChunkHeader) -> bytes:
    """Decompress a chunk and check its CRC; BagError says what is wrong."""
    inner = decompress(chunk.compression, chunk.data, chunk.uncompressed_size)
    if len(inner) != chunk.uncompressed_size:
        raise BagError(f"chunk decompresses to {len(inner)} bytes, not "
                       f"{chunk.uncompressed_size}")
    if chunk.crc and zlib.crc32(inner) != chunk.crc:
        raise BagError("chunk CRC mismatch")
    return inner


def parse_chunk_index(body: bytes | memoryview) -> ChunkIndex:
    """A chunk index record (summary section)."""
    b = Buf(body)
    t0, t1, off, length = b.u64(), b.u64(), b.u64(), b.u64()
    n = b.u32()
    end = b.pos + n
    offsets = {}
    while b.pos < end:
        cid = b.u16()
        offsets[cid] = b.u64()
    mi_len = b.u64()
    comp = b.string()
    return ChunkIndex(t0, t1, off, length, offsets, mi_len, comp, b.u64(), b.u64())


def parse_message_index(body: bytes | memoryview) -> tuple[int, list[int]]:
    """A message index record: (channel id, log times [ns] of that channel's messages)."""
    b = Buf(body)
    cid = b.u16()
    n = b.u32()
    if n % 16:
        raise BagError(f"message index of channel {cid}: {n} bytes is not whole entries")
    end = b.pos + n
    times = []
    while b.pos < end:
        times.append(b.u64())
        b.pos += 8
    return cid, times


def parse_message_head(body: bytes | memoryview) -> tuple[int, int, int, int]:
    """(channel id, sequence, log time, publish time) of a message record."""
    if len(body) < 22:
        raise BagError(f"message record of {len(body)} bytes is shorter than its header")
    cid, seq, lt, pt = struct.unpack_from("<HIQQ", body, 0)
    return int(cid), int(seq), int(lt), int(pt)


def parse_metadata(body: bytes | memoryview) -> tuple[str, dict[str, str]]:
    """A metadata record: (name, key-value map)."""
    b = Buf(body)
    return b.string(), b.str_map()


def plausible_chunk(head: bytes, remaining: int) -> bool:
    """Whether ``head`` (the first bytes of a candidate record, >= 49) can start a chunk.

    Used to find the next chunk after damage: opcode 6, a length that fits the
    file, a sane uncompressed size and a known compression name.
    """
    if len(head) < 49 or head[0] != OP_CHUNK:
        return False
    (n,) = struct.unpack_from("<Q", head, 1)
    if not 40 <= n <= remaining - 9:
        return False
    (usize,) = struct.unpack_from("<Q", head, 25)
    (clen,) = struct.unpack_from("<I", head, 37)
    if usize > 1 << 34 or clen > 8:
        return False
    comp = head[41:41 + clen]
    return comp.decode("ascii", "replace") in COMPRESSIONS
