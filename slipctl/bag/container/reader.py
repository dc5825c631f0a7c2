"""Reading rosbag2 MCAP files, tolerant of truncation and damage (no rclpy).

:class:`BagReader` opens a bag (a file, or a rosbag2 bag directory resolved by
:mod:`slipctl.bag.container.bagpath`), reads its header and summary section (record parsing
in :mod:`slipctl.bag.container.records`), and reads messages by walking the data section
(:mod:`slipctl.bag.container.walk`).  A complete file is described from its summary alone
(fast ``info``); a file without a usable summary (the writer was killed, the
disk filled up, the tail was cut) is scanned to rebuild it.  Damaged chunks are
skipped and reported with what they held; every intact chunk is still read.
Messages are yielded in file order, which for our recorder is receive order.
"""

from __future__ import annotations

import struct
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any, BinaryIO

import yaml

from slipctl.bag.container.bagpath import resolve_bag_path
from slipctl.bag.container.records import (
    FOOTER_LEN,
    MAGIC,
    OP_CHANNEL,
    OP_CHUNK_INDEX,
    OP_FOOTER,
    OP_HEADER,
    OP_METADATA,
    OP_METADATA_INDEX,
    OP_SCHEMA,
    OP_STATISTICS,
    BagError,
    Buf,
    ChannelInfo,
    ChunkIndex,
    RawMessage,
    SchemaInfo,
    parse_channel,
    parse_chunk_index,
    parse_metadata,
    parse_schema,
    records,
)
from slipctl.bag.container.walk import DataSection, Loss, Stats
from slipctl.bag.decoding.decode import Decoded, DecodeError, decoder_for

__all__ = ["BagError", "BagReader", "ChannelInfo", "Loss", "RawMessage", "SchemaInfo",
           "Stats"]


class BagReader:
    """An open MCAP bag.

    Parameters
    ----------
    path : an ``.mcap`` file, or a rosbag2 bag directory (its ``metadata.yaml``
        names the file; a single ``*.mcap`` inside is used otherwise).

    Raises
    ------
    BagError
        The file is missing, empty, not MCAP, or its header is unreadable.

    Attributes
    ----------
    problems : what could not be read, one line each (empty for a sound ros2 bag).
    losses : the lost parts of the data section found so far (see :class:`Loss`).
    undecodable : topic -> log times [ns] of messages :meth:`decoded` could not decode.
    has_summary : the summary section was read (False: rebuilt by scanning).
    """

    def __init__(self, path: str | Path) -> None:
        self.path = resolve_bag_path(Path(path))
        self.size = self.path.stat().st_size
        self._problems: list[str] = []
        self.undecodable: dict[str, list[int]] = {}
        self._decoders: dict[int, Any] = {}
        self._file: BinaryIO = self.path.open("rb")
        try:
            self._open()
        except BaseException:
            self._file.close()
            raise

    # ------------------------------------------------------------ contents
    @property
    def schemas(self) -> dict[int, SchemaInfo]:
        """Schema id -> schema."""
        return self._data.schemas

    @property
    def channels(self) -> dict[int, ChannelInfo]:
        """Channel id -> channel."""
        return self._data.channels

    @property
    def metadata(self) -> dict[str, dict[str, str]]:
        """Metadata records: name -> key-value map."""
        return self._data.metadata

    @property
    def chunk_indexes(self) -> list[ChunkIndex]:
        """The summary's chunk indexes, in file order (empty without a summary)."""
        return self._data.chunk_indexes

    @property
    def stats(self) -> Stats:
        """Message statistics (from the summary, or rebuilt by scanning)."""
        return self._data.stats

    @property
    def has_summary(self) -> bool:
        """The summary section was read (False: rebuilt by scanning)."""
        return self._data.has_summary

    @property
    def losses(self) -> list[Loss]:
        """The lost parts of the data section found so far."""
        return list(self._data.losses)

    @property
    def problems(self) -> list[str]:
        """What could not be read, one line each (empty for a sound ros2 bag)."""
        return (self._problems + self._data.notes
                + [loss.describe() for loss in self._data.losses])

    # ------------------------------------------------------------ opening
    def _open(self) -> None:
        f = self._file
        head = f.read(len(MAGIC))
        if len(head) == 0:
            raise BagError(f"{self.path}: the file is empty")
        if head != MAGIC:
            raise BagError(f"{self.path}: not an MCAP file (bad magic {head[:8]!r})")
        rec = f.read(9)
        if len(rec) < 9 or rec[0] != OP_HEADER:
            raise BagError(f"{self.path}: MCAP header record missing or truncated")
        (n,) = struct.unpack_from("<Q", rec, 1)
        body = f.read(n)
        if len(body) < n:
            raise BagError(f"{self.path}: MCAP header record truncated")
        b = Buf(body)
        self.profile = b.string()
        self.library = b.string()
        self.data_start = f.tell()
        self._data = DataSection(f, self.size, self.data_start)
        if self.profile != "ros2":
            self._problems.append(
                f"profile is {self.profile!r}, not 'ros2' (not a rosbag2 bag; "
                "topics without ros2msg schemas cannot be decoded)")
        if not self._read_summary():
            for _ in self._data.walk("count"):
                pass

    def _read_summary(self) -> bool:
        if self.size < self.data_start + FOOTER_LEN:
            self._problems.append("no footer: the file ends before the summary "
                                 "(truncated or still being written); contents rebuilt "
                                 "by scanning")
            return False
        f = self._file
        f.seek(self.size - FOOTER_LEN)
        tail = f.read(FOOTER_LEN)
        if tail[-8:] != MAGIC or tail[0] != OP_FOOTER:
            self._problems.append("no valid footer: the file is truncated or its end is "
                                 "damaged; contents rebuilt by scanning")
            return False
        summary_start, _offsets, _crc = struct.unpack_from("<QQI", tail, 9)
        if summary_start == 0:
            return False  # a writer without summary: scan, not a problem
        if not self.data_start <= summary_start <= self.size - FOOTER_LEN:
            self._problems.append(f"summary offset {summary_start} is outside the file; "
                                 "contents rebuilt by scanning")
            return False
        f.seek(summary_start)
        data = f.read(self.size - FOOTER_LEN - summary_start)
        stats_seen = False
        try:
            for op, body in records(data):
                if op == OP_SCHEMA:
                    sch = parse_schema(body)
                    self._data.schemas[sch.id] = sch
                elif op == OP_CHANNEL:
                    ch = parse_channel(body)
                    self.channels.setdefault(ch.id, ch)
                elif op == OP_STATISTICS:
                    stats_seen = True
                    self._read_statistics(Buf(body))
                elif op == OP_CHUNK_INDEX:
                    ci = parse_chunk_index(body)
                    self.chunk_indexes.append(ci)
                    self.stats.compression.add(ci.compression)
                    self.stats.compressed_bytes += ci.compressed_size
                    self.stats.uncompressed_bytes += ci.uncompressed_size
                elif op == OP_METADATA_INDEX:
                    b = Buf(body)
                    off, length = b.u64(), b.u64()
                    self._read_metadata_at(off, length, b.string())
        except (BagError, struct.error) as exc:
            self._problems.append(f"summary section damaged ({exc}); rebuilt by scanning")
            self._forget_summary()
            return False
        if not stats_seen or not self.channels:
            self._forget_summary()
            return False
        self.chunk_indexes.sort(key=lambda c: c.offset)
        self._data.has_summary = True
        return True

    def _forget_summary(self) -> None:
        self._data = DataSection(self._file, self.size, self.data_start)

    def _read_statistics(self, b: Buf) -> None:
        s = self.stats
        s.message_count = b.u64()
        b.pos += 2 + 4 + 4 + 4
        s.chunk_count = b.u32()
        s.start, s.end = b.u64(), b.u64()
        n = b.u32()
        end = b.pos + n
        while b.pos < end:
            cid = b.u16()
            s.per_channel[cid] = b.u64()

    def _read_metadata_at(self, off: int, length: int, name: str) -> None:
        f = self._file
        f.seek(off)
        rec = f.read(length)
        try:
            for op, body in records(rec):
                if op == OP_METADATA:
                    key, value = parse_metadata(body)
                    self._data.metadata[key] = value
        except BagError:
            pass
        if name not in self.metadata:
            self._problems.append(f"metadata record {name!r} unreadable")

    # ------------------------------------------------------------ queries
    def topics(self) -> dict[str, ChannelInfo]:
        """Topic name -> channel."""
        return {c.topic: c for c in self.channels.values()}

    def type_of(self, channel: ChannelInfo) -> str:
        """The message type name of a channel (``pkg/msg/Type``, or ``?``)."""
        sch = self.schemas.get(channel.schema_id)
        return sch.name if sch else "?"

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[RawMessage]:
        """Messages in file order, optionally only those of ``topics``.

        Unreadable parts are skipped and recorded in :attr:`losses` / :attr:`problems`.
        """
        wanted = None
        if topics is not None:
            names = set(topics)
            wanted = {c.id for c in self.channels.values() if c.topic in names}
        yield from self._data.walk("read", wanted)

    def verify(self) -> list[Loss]:
        """Check every chunk (decompression and CRC) without decoding; returns the losses."""
        for _ in self._data.walk("verify"):
            pass
        return self.losses

    def decoder(self, channel: ChannelInfo) -> Any:
        """The decoding function of a channel's messages (bytes -> dict).

        Raises DecodeError if the channel has no ros2msg schema.
        """
        dec = self._decoders.get(channel.id)
        if dec is None:
            sch = self.schemas.get(channel.schema_id)
            if sch is None or sch.encoding != "ros2msg" or channel.message_encoding != "cdr":
                raise DecodeError(f"topic {channel.topic}: no ros2msg schema / cdr encoding, "
                                  "cannot decode")
            dec = decoder_for(sch.name, sch.data)
            self._decoders[channel.id] = dec
        return dec

    def decoded(self, topics: Iterable[str] | None = None
                ) -> Iterator[tuple[RawMessage, Decoded]]:
        """(raw, decoded) pairs in file order.

        A message whose bytes do not decode is skipped and its log time recorded in
        :attr:`undecodable`; a topic without a usable schema raises DecodeError.
        """
        for m in self.messages(topics):
            dec = self.decoder(m.channel)
            try:
                yield m, dec(m.data)
            except DecodeError:
                self.undecodable.setdefault(m.channel.topic, []).append(m.log_time)

    def undecodable_lines(self) -> list[str]:
        """One line per topic with undecodable messages: count and log times [s]."""
        out = []
        for topic, times in sorted(self.undecodable.items()):
            shown = ", ".join(f"{t * 1e-9:.9f}" for t in times[:5])
            more = f" and {len(times) - 5} more" if len(times) > 5 else ""
            out.append(f"{topic}: {len(times)} undecodable message"
                       f"{'s' if len(times) != 1 else ''} skipped (log time {shown}{more} s)")
        return out

    def rosbag2_metadata(self) -> dict[str, Any] | None:
        """The ``rosbag2`` metadata record's ``serialized_metadata`` parsed, if present."""
        rec = self.metadata.get("rosbag2", {}).get("serialized_metadata")
        if not rec:
            return None
        try:
            out = yaml.safe_load(rec)
        except yaml.YAMLError:
            return None
        return out if isinstance(out, dict) else None

    def close(self) -> None:
        """Close the file."""
        self._file.close()

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
