"""Walking an MCAP data section record by record, recovering from damage (no rclpy).

:class:`DataSection` holds what is known of a bag's contents (schemas, channels,
chunk indexes, statistics) and walks its data section:

* a chunk that does not decompress or fails its CRC is skipped and recorded as a
  :class:`Loss` (which chunk, why, how many messages of which topics, their log
  time span: from the summary's chunk index, or from the message indexes that
  follow the chunk); the walk goes on with the next record, so every intact
  chunk after a bad one is still read;
* where no record can start (a damaged record header, a length past the end of
  the file while a chunk follows), the walk resumes at the next chunk: from the
  summary's chunk indexes, else the next offset holding a chunk whose CRC checks;
* an incomplete record at the end of the file (the writer was killed) ends the
  walk and is recorded;
* after a complete read of a bag with a summary, messages the statistics count
  but the file did not give are recorded too.
"""

from __future__ import annotations

import struct
from collections import defaultdict
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from typing import BinaryIO

from slipctl.bag.container.records import (
    DATA_OPCODES,
    OP_CHANNEL,
    OP_CHUNK,
    OP_DATA_END,
    OP_FOOTER,
    OP_MESSAGE,
    OP_MESSAGE_INDEX,
    OP_METADATA,
    OP_SCHEMA,
    BagError,
    ChannelInfo,
    ChunkIndex,
    RawMessage,
    SchemaInfo,
    chunk_payload,
    opname,
    parse_channel,
    parse_chunk,
    parse_message_head,
    parse_message_index,
    parse_metadata,
    parse_schema,
    plausible_chunk,
    records,
)


@dataclass
class Stats:
    """Message statistics of a bag: counts, start/end log times [ns], chunks."""

    message_count: int = 0
    start: int = 0
    end: int = 0
    per_channel: dict[int, int] = field(default_factory=dict)
    chunk_count: int = 0
    compression: set[str] = field(default_factory=set)
    compressed_bytes: int = 0
    uncompressed_bytes: int = 0


@dataclass(frozen=True)
class Loss:
    """Data that could not be read: where, why, and what was in it.

    ``messages`` is None when the count is unknown (nothing indexes the lost
    bytes); ``per_topic`` counts the lost messages by topic where known;
    ``t_from``/``t_to`` bound their log times [ns] where known.
    """

    what: str
    offset: int
    reason: str
    messages: int | None = None
    per_topic: dict[str, int] = field(default_factory=dict)
    t_from: int | None = None
    t_to: int | None = None

    def describe(self) -> str:
        """One line: which part, why, how many messages of which topics, when."""
        if self.messages is None:
            n = "an unknown number of messages lost"
        else:
            n = f"{self.messages} message{'s' if self.messages != 1 else ''} lost"
            if self.per_topic:
                n += " (" + ", ".join(f"{t} {c}" for t, c in sorted(self.per_topic.items())) + ")"
        span = ""
        if self.t_from is not None and self.t_to is not None:
            span = f", log time {self.t_from * 1e-9:.3f} .. {self.t_to * 1e-9:.3f} s"
        where = f" at offset {self.offset}" if self.offset >= 0 else ""
        return f"{self.what}{where}: {self.reason}; {n}{span}"


class DataSection:
    """The contents of an open MCAP file and the walk over its data section.

    Parameters
    ----------
    f : the open file (binary, seekable).
    size : its size [bytes].
    data_start : offset of the first record after the header.
    """

    def __init__(self, f: BinaryIO, size: int, data_start: int) -> None:
        self.file = f
        self.size = size
        self.data_start = data_start
        self.schemas: dict[int, SchemaInfo] = {}
        self.channels: dict[int, ChannelInfo] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.chunk_indexes: list[ChunkIndex] = []
        self.stats = Stats()
        self.has_summary = False
        self.losses: list[Loss] = []
        self.notes: list[str] = []
        self._lost_at: set[int] = set()
        self._by_offset: dict[int, ChunkIndex] = {}

    # ------------------------------------------------------------ losses
    def lose(self, loss: Loss) -> None:
        """Record a loss (once per offset)."""
        if loss.offset in self._lost_at:
            return
        self._lost_at.add(loss.offset)
        self.losses.append(loss)

    def _index_of(self, offset: int) -> ChunkIndex | None:
        if len(self._by_offset) != len(self.chunk_indexes):
            self._by_offset = {c.offset: c for c in self.chunk_indexes}
        return self._by_offset.get(offset)

    def _chunk_name(self, offset: int) -> str:
        for k, ci in enumerate(self.chunk_indexes):
            if ci.offset == offset:
                return f"chunk {k + 1} of {len(self.chunk_indexes)}"
        return "chunk"

    def _index_counts(self, offsets: Iterable[int]) -> tuple[dict[int, int], int, int] | None:
        """Per-channel counts and log time span from message index records at ``offsets``."""
        per: dict[int, int] = {}
        lo: int | None = None
        hi: int | None = None
        try:
            for off in offsets:
                self.file.seek(off)
                head = self.file.read(9)
                if len(head) < 9 or head[0] != OP_MESSAGE_INDEX:
                    return None
                (n,) = struct.unpack_from("<Q", head, 1)
                if off + 9 + n > self.size:
                    return None
                cid, times = parse_message_index(self.file.read(n))
                per[cid] = per.get(cid, 0) + len(times)
                if times:
                    lo = min(times) if lo is None else min(lo, *times)
                    hi = max(times) if hi is None else max(hi, *times)
        except (BagError, struct.error):
            return None
        return per, lo or 0, hi or 0

    def _following_indexes(self, pos: int) -> list[int]:
        """Offsets of the message index records that directly follow offset ``pos``."""
        out = []
        while pos + 9 <= self.size:
            self.file.seek(pos)
            head = self.file.read(9)
            if len(head) < 9 or head[0] != OP_MESSAGE_INDEX:
                break
            (n,) = struct.unpack_from("<Q", head, 1)
            out.append(pos)
            pos += 9 + n
        return out

    def _chunk_loss(self, offset: int, end: int, reason: str) -> Loss:
        """The loss of the chunk record at ``offset`` (its record ending at ``end``)."""
        ci = self._index_of(offset)
        idx = (list(ci.message_index_offsets.values()) if ci is not None
               else self._following_indexes(end))
        counted = self._index_counts(idx) if idx else None
        name = self._chunk_name(offset)
        if counted is None:
            return Loss(name, offset, reason, t_from=ci.start if ci else None,
                        t_to=ci.end if ci else None)
        per, lo, hi = counted
        topics = {self.channels[c].topic if c in self.channels else f"channel {c}": n
                  for c, n in per.items()}
        return Loss(name, offset, reason, sum(per.values()), topics,
                    ci.start if ci else lo, ci.end if ci else hi)

    # ------------------------------------------------------------ resynchronising
    def _resync(self, pos: int, reason: str) -> int | None:
        """Offset of the next readable chunk after damage at ``pos`` (None: none left)."""
        if self.chunk_indexes:
            later = [c.offset for c in self.chunk_indexes if c.offset > pos]
            nxt = later[0] if later else None
            inside = [c for c in self.chunk_indexes
                      if pos <= c.offset < (nxt if nxt is not None else self.size)]
            for c in inside:  # chunks whose record starts in the unreadable stretch
                self.lose(self._chunk_loss(c.offset, c.offset + c.length, reason))
            if not inside:
                self.lose(Loss("record", pos, reason + " (between chunks)", 0))
            return nxt
        nxt = self._search_chunk(pos + 1)
        why = reason + (f"; bytes {pos} .. {nxt} skipped" if nxt
                        else "; the rest of the file skipped")
        idx = self._indexes_before(pos, nxt) if nxt is not None else []
        counted = self._index_counts(idx) if idx else None
        if counted is None:
            self.lose(Loss("data", pos, why))
        else:
            per, lo, hi = counted
            topics = {self.channels[c].topic if c in self.channels else f"channel {c}": n
                      for c, n in per.items()}
            self.lose(Loss("data", pos, why, sum(per.values()), topics, lo, hi))
        return nxt

    def _indexes_before(self, start: int, stop: int) -> list[int]:
        """The run of message index records ending exactly at ``stop``, searched from
        ``start`` (the indexes of a chunk whose own record is unreadable)."""
        self.file.seek(start)
        buf = self.file.read(stop - start)
        k = buf.find(b"\x07")
        while k >= 0:
            run = self._following_indexes(start + k)
            if run:
                self.file.seek(run[-1] + 1)
                (n,) = struct.unpack_from("<Q", self.file.read(8))
                if run[-1] + 9 + n == stop:
                    return run
            k = buf.find(b"\x07", k + 1)
        return []

    def _record_starts(self, pos: int) -> bool:
        """Whether a plausible record (or the end of the file) starts at ``pos``."""
        if pos >= self.size:
            return pos == self.size
        self.file.seek(pos)
        head = self.file.read(9)
        if len(head) < 9:
            return False
        (n,) = struct.unpack_from("<Q", head, 1)
        return (head[0] in DATA_OPCODES or head[0] == OP_FOOTER) and pos + 9 + n <= self.size

    def _search_chunk(self, start: int) -> int | None:
        """The first offset >= ``start`` holding a complete chunk whose CRC checks."""
        block = 1 << 20
        pos = start
        while pos < self.size:
            self.file.seek(pos)
            buf = self.file.read(block + 64)
            k = buf.find(b"\x06")
            while 0 <= k < block:
                cand = pos + k
                if plausible_chunk(buf[k:k + 49], self.size - cand) and self._chunk_ok(cand):
                    return cand
                k = buf.find(b"\x06", k + 1)
            pos += block
        return None

    def _chunk_ok(self, offset: int) -> bool:
        self.file.seek(offset + 1)
        (n,) = struct.unpack_from("<Q", self.file.read(8))
        try:
            chunk_payload(parse_chunk(self.file.read(n)))
        except (BagError, struct.error):
            return False
        return True

    # ------------------------------------------------------------ walking
    def walk(self, mode: str, wanted: set[int] | None = None) -> Iterator[RawMessage]:
        """Walk the data section.

        ``count`` rebuilds the schemas, channels, metadata and statistics (a file
        without summary); ``verify`` checks every chunk (decompression, CRC);
        ``read`` yields the messages (of the ``wanted`` channel ids, None: all).
        """
        f = self.file
        pos = self.data_start
        per: dict[int, int] = defaultdict(int)
        got: dict[int, int] = defaultdict(int)
        s = Stats()
        truncated = False
        while True:
            f.seek(pos)
            head = f.read(9)
            if len(head) == 0:
                if mode == "count":
                    self.notes.append("the file ends without a data-end record")
                break
            if len(head) < 9:
                self.lose(Loss("file end", pos, "truncated record header"))
                truncated = True
                break
            op = head[0]
            (n,) = struct.unpack_from("<Q", head, 1)
            if op in (OP_FOOTER, OP_DATA_END):
                break
            past_end = pos + 9 + n > self.size
            if op not in DATA_OPCODES or (past_end and (
                    self.has_summary or self._search_chunk(pos + 1) is not None)):
                why = (f"{opname(op)} record claims {n} bytes, past the end of the file"
                       if op in DATA_OPCODES else
                       f"no valid record here ({opname(op)}, length {n})")
                nxt = self._resync(pos, why)
                if nxt is None:
                    break
                pos = nxt
                continue
            if past_end:
                truncated = True
                what = "the last chunk" if op == OP_CHUNK else f"a {opname(op)} record"
                self.lose(Loss(what, pos, f"the file ends inside it ({self.size - pos - 9} "
                                          f"of {n} bytes present)"))
                break
            end = pos + 9 + n
            if op not in (OP_CHUNK, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_METADATA):
                pos = end
                continue
            if op == OP_CHUNK and wanted is not None and mode == "read":
                ci = self._index_of(pos)
                if ci is not None and ci.message_index_offsets and not (
                        wanted & ci.message_index_offsets.keys()):
                    pos = end  # the index says none of the wanted topics is in it
                    continue
            body = f.read(n)
            if op == OP_CHUNK:
                try:
                    chunk = parse_chunk(body)
                    inner = chunk_payload(chunk)
                except (BagError, struct.error) as exc:
                    ci = self._index_of(pos)
                    if ci is not None:
                        end = ci.offset + ci.length  # the index knows the true length
                    self.lose(self._chunk_loss(pos, end, str(exc)))
                    if not self._record_starts(end):
                        nxt = self._resync(end, f"no valid record after the damaged chunk "
                                                f"at offset {pos}")
                        if nxt is None:
                            break
                        end = nxt
                    pos = end
                    continue
                if mode == "count":
                    s.chunk_count += 1
                    s.compression.add(chunk.compression)
                    s.compressed_bytes += len(chunk.data)
                    s.uncompressed_bytes += chunk.uncompressed_size
                if mode != "verify":
                    try:
                        for iop, ibody in records(inner):
                            m = self._handle(iop, ibody, mode, per, s, wanted)
                            if m is not None:
                                got[m.channel.id] += 1
                                yield m
                    except (BagError, struct.error) as exc:
                        self.lose(Loss(self._chunk_name(pos), pos,
                                       f"records inside the chunk are damaged ({exc}); "
                                       "its later messages are lost"))
            elif mode != "verify":
                try:
                    m = self._handle(op, body, mode, per, s, wanted)
                except (BagError, struct.error) as exc:
                    self.lose(Loss(opname(op), pos, f"damaged record ({exc})",
                                   1 if op == OP_MESSAGE else 0))
                    m = None
                if m is not None:
                    got[m.channel.id] += 1
                    yield m
            pos = end
        if mode == "count":
            s.per_channel = dict(per)
            s.message_count = sum(per.values())
            self.stats = s
        elif mode == "read" and self.has_summary and not truncated:
            self._check_counts(got, wanted)

    def _check_counts(self, got: dict[int, int], wanted: set[int] | None) -> None:
        """After a full read: messages the summary counts but the file did not give."""
        lost: dict[str, int] = defaultdict(int)
        for loss in self.losses:
            for topic, n in loss.per_topic.items():
                lost[topic] += n
        missing = {}
        for cid, n in self.stats.per_channel.items():
            ch = self.channels.get(cid)
            if ch is None or (wanted is not None and cid not in wanted):
                continue
            short = n - got.get(cid, 0) - lost.get(ch.topic, 0)
            if short > 0:
                missing[ch.topic] = short
        if missing:
            self.lose(Loss("data section", -1, "the summary counts more messages than the "
                           "file holds", sum(missing.values()), missing))

    def _handle(self, op: int, body: bytes | memoryview, mode: str,
                per: dict[int, int], s: Stats, wanted: set[int] | None
                ) -> RawMessage | None:
        if op == OP_MESSAGE:
            cid, seq, lt, pt = parse_message_head(body)
            if mode == "count":
                per[cid] += 1
                if s.message_count == 0 or lt < s.start:
                    s.start = lt
                s.message_count += 1
                s.end = max(s.end, lt)
                return None
            if wanted is not None and cid not in wanted:
                return None
            ch = self.channels.get(cid)
            if ch is None:
                return None
            return RawMessage(ch, lt, pt, seq, bytes(body[22:]))
        if mode != "count":
            return None
        if op == OP_SCHEMA:
            sch = parse_schema(body)
            self.schemas[sch.id] = sch
        elif op == OP_CHANNEL:
            ch = parse_channel(body)
            self.channels.setdefault(ch.id, ch)
        elif op == OP_METADATA:
            key, value = parse_metadata(body)
            self.metadata[key] = value
        return None
