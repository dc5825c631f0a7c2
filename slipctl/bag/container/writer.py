"""rosbag2-compatible MCAP writing (no rclpy needed).

:class:`BagWriter` writes what ``ros2 bag record -s mcap`` (Jazzy) writes:

* header profile ``ros2``; one schema per message type, encoding ``ros2msg``,
  data = the complete concatenated definition (:mod:`slipctl.bag.decoding.msgdefs`);
* one channel per topic, message encoding ``cdr``, metadata
  ``offered_qos_profiles`` (the YAML text rosbag2's ``serialize_rclcpp_qos_vector``
  emits, version-9 enum strings) and ``topic_type_hash`` (``RIHS01_...``);
* messages with log time (receive time) and publish time [ns];
* zstd-compressed chunks of bounded size; on :meth:`BagWriter.close` a
  ``rosbag2`` metadata record (key ``serialized_metadata``: the bag's
  ``metadata.yaml`` mapping as YAML text), then the summary section (schemas,
  channels, statistics, chunk/metadata indexes, summary offsets);
* optionally (``metadata_yaml=True``) a ``metadata.yaml`` beside the file, so
  the folder is a rosbag2 bag directory.

Crash safety: the writer's stream is unbuffered at the Python level, so every
finished chunk is in the operating system's hands as soon as it is written; a
process killed with SIGKILL loses only the chunk in progress (at most
``chunk_size`` bytes of uncompressed records, or what arrived since the last
:meth:`BagWriter.flush`), plus the summary, which :mod:`slipctl.bag.container.reader`
rebuilds by scanning.
"""

from __future__ import annotations

import os
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any

import yaml
from mcap.writer import CompressionType, Writer

from slipctl.bag.decoding import msgdefs
from slipctl.core.errors import DomainError

ROS_DISTRO = "jazzy"
METADATA_VERSION = 9
LIBRARY = "slipctl"
# RMW_DURATION_INFINITE as rosbag2 writes it
INFINITE = (9223372036, 854775807)

_HISTORY = ("system_default", "keep_last", "keep_all", "unknown")
_RELIABILITY = ("system_default", "reliable", "best_effort", "unknown", "best_available")
_DURABILITY = ("system_default", "transient_local", "volatile", "unknown", "best_available")
_LIVELINESS = ("system_default", "automatic", "manual_by_topic", "unknown", "best_available")


class WriterError(DomainError):
    """A writer setting (QoS, chunk size, compression) is not allowed; the message says why."""


@dataclass(frozen=True)
class QosProfile:
    """A publisher's offered QoS, as rosbag2 stores it (enum names in lower case).

    Durations are ``(sec, nsec)``; ``INFINITE`` means unset.
    """

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline: tuple[int, int] = INFINITE
    lifespan: tuple[int, int] = INFINITE
    liveliness: str = "automatic"
    liveliness_lease_duration: tuple[int, int] = INFINITE
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        for name, allowed in (("history", _HISTORY), ("reliability", _RELIABILITY),
                              ("durability", _DURABILITY), ("liveliness", _LIVELINESS)):
            if getattr(self, name) not in allowed:
                raise WriterError(f"QoS {name} {getattr(self, name)!r} is not one of "
                                 + ", ".join(allowed))
        if self.depth < 0:
            raise WriterError(f"QoS depth {self.depth} must be >= 0")

    def to_dict(self) -> dict[str, Any]:
        """The mapping rosbag2 writes for one profile (key order as rosbag2's)."""
        def t(v: tuple[int, int]) -> dict[str, int]:
            return {"sec": int(v[0]), "nsec": int(v[1])}
        return {
            "history": self.history, "depth": int(self.depth),
            "reliability": self.reliability, "durability": self.durability,
            "deadline": t(self.deadline), "lifespan": t(self.lifespan),
            "liveliness": self.liveliness,
            "liveliness_lease_duration": t(self.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": bool(self.avoid_ros_namespace_conventions),
        }


def qos_yaml(profiles: list[QosProfile] | tuple[QosProfile, ...]) -> str:
    """``offered_qos_profiles`` channel metadata text (a YAML sequence, no trailing newline)."""
    if not profiles:
        return "[]"
    lines: list[str] = []
    for p in profiles:
        first = True
        for key, value in p.to_dict().items():
            lead = "- " if first else "  "
            first = False
            if isinstance(value, dict):
                lines.append(f"{lead}{key}:")
                lines.extend(f"    {k}: {v}" for k, v in value.items())
            elif isinstance(value, bool):
                lines.append(f"{lead}{key}: {'true' if value else 'false'}")
            else:
                lines.append(f"{lead}{key}: {value}")
    return "\n".join(lines)


class _Sink:
    """Unbuffered file stream (write, tell, flush, close) for mcap's Writer."""

    def __init__(self, path: Path) -> None:
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self._pos = 0

    def write(self, data: bytes | bytearray | memoryview) -> int:
        view = memoryview(data)
        while view.nbytes:
            n = os.write(self._fd, view)
            view = view[n:]
            self._pos += n
        return len(data)

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        """Nothing is buffered here; the data is already in the OS page cache."""

    def fsync(self) -> None:
        os.fsync(self._fd)

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


@dataclass
class _Topic:
    name: str
    type_name: str
    channel_id: int
    qos: tuple[QosProfile, ...]
    type_hash: str
    count: int = 0


@dataclass
class _Stats:
    start: int | None = None
    end: int = 0
    count: int = 0
    per_topic: dict[str, int] = field(default_factory=lambda: defaultdict(int))


class BagWriter:
    """Write a rosbag2-compatible MCAP file.

    Parameters
    ----------
    path : the ``.mcap`` file; its folder is created.
    chunk_size : uncompressed chunk size bound [bytes] (default 1 MiB).
    compression : ``"zstd"`` (default) or ``"none"`` (case-insensitive).
    metadata_yaml : also write ``metadata.yaml`` beside the file on close.
    """

    def __init__(self, path: str | Path, *, chunk_size: int = 1 << 20,
                 compression: str = "zstd", metadata_yaml: bool = False) -> None:
        if chunk_size < 1024:
            raise WriterError(f"chunk_size {chunk_size} B must be >= 1024 B")
        compression = str(compression).lower()
        comp = {"zstd": CompressionType.ZSTD, "none": CompressionType.NONE}.get(compression)
        if comp is None:
            raise WriterError(f"compression {compression!r} is not one of: zstd, none")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.compression = compression
        self.chunk_size = chunk_size
        self.metadata_yaml = metadata_yaml
        self._sink = _Sink(self.path)
        self._writer = Writer(self._sink, chunk_size=chunk_size,  # type: ignore[arg-type]
                              compression=comp)
        self._writer.start(profile="ros2", library=LIBRARY)
        self._schemas: dict[str, int] = {}
        self._topics: dict[str, _Topic] = {}
        self._stats = _Stats()
        self._closed = False

    # ---------------------------------------------------------------- topics
    def add_topic(self, topic: str, type_name: str,
                  qos: list[QosProfile] | tuple[QosProfile, ...] = (),
                  definition: str | None = None) -> int:
        """Register ``topic`` of ``type_name`` (``pkg/msg/Type``); returns its channel id.

        The schema is the installed complete definition unless ``definition`` is given;
        a type without an installed definition gets an empty schema of encoding
        ``unknown`` (as rosbag2 does), its messages are still recorded.
        Registering a topic again returns the existing id.
        """
        if topic in self._topics:
            return self._topics[topic].channel_id
        type_name = msgdefs.normalize_type(type_name)
        schema_id = self._schemas.get(type_name)
        if schema_id is None:
            encoding = "ros2msg"
            if definition is None:
                try:
                    definition = msgdefs.full_definition(type_name)
                except msgdefs.MessageDefinitionError:
                    definition, encoding = "", "unknown"
            schema_id = self._writer.register_schema(type_name, encoding, definition.encode())
            self._schemas[type_name] = schema_id
        thash = msgdefs.type_hash(type_name)
        channel_id = self._writer.register_channel(
            topic, "cdr", schema_id,
            {"offered_qos_profiles": qos_yaml(list(qos)), "topic_type_hash": thash})
        self._topics[topic] = _Topic(topic, type_name, channel_id, tuple(qos), thash)
        return channel_id

    @property
    def topics(self) -> dict[str, str]:
        """Registered topics -> type names."""
        return {t.name: t.type_name for t in self._topics.values()}

    def counts(self) -> dict[str, int]:
        """Messages written so far per topic."""
        return {t.name: t.count for t in self._topics.values()}

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return self._stats.count

    # -------------------------------------------------------------- messages
    def write(self, topic: str, data: bytes, log_time: int,
              publish_time: int | None = None) -> None:
        """Append one serialized (CDR) message; times in [ns] (publish defaults to log)."""
        t = self._topics.get(topic)
        if t is None:
            raise KeyError(f"topic {topic!r} was not added to the bag")
        self._writer.add_message(t.channel_id, log_time, data,
                                 log_time if publish_time is None else publish_time)
        t.count += 1
        s = self._stats
        s.count += 1
        if s.start is None or log_time < s.start:
            s.start = log_time
        s.end = max(s.end, log_time)

    def flush(self) -> None:
        """Finish the chunk in progress and hand it to the OS (survives SIGKILL after this)."""
        self._writer.flush()

    # --------------------------------------------------------------- closing
    def metadata(self) -> dict[str, Any]:
        """The ``rosbag2_bagfile_information`` mapping (rosbag2 metadata version 9)."""
        s = self._stats
        start = s.start if s.start is not None else 0
        duration = max(0, s.end - start)
        name = self.path.name
        return {
            "version": METADATA_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": s.count,
            "topics_with_message_count": [
                {"topic_metadata": {
                    "name": t.name, "type": t.type_name, "serialization_format": "cdr",
                    "offered_qos_profiles": [q.to_dict() for q in t.qos],
                    "type_description_hash": t.type_hash},
                 "message_count": t.count}
                for t in self._topics.values()],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [name],
            "files": [{"path": name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": s.count}],
            "custom_data": None,
            "ros_distro": ROS_DISTRO,
        }

    def close(self) -> None:
        """Write the metadata record and the summary, close the file (idempotent)."""
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.flush()
            meta = self.metadata()
            self._writer.add_metadata("rosbag2", {
                "serialized_metadata": yaml.safe_dump(meta, sort_keys=False).rstrip("\n")})
            self._writer.finish()
        finally:
            self._sink.close()
        if self.metadata_yaml:
            text = yaml.safe_dump({"rosbag2_bagfile_information": meta}, sort_keys=False)
            (self.path.parent / "metadata.yaml").write_text(text)

    def abort(self) -> None:
        """Close the file as it is, writing nothing more (after a write failed).

        What was written before stays readable (:mod:`slipctl.bag.container.reader` rebuilds
        the missing summary by scanning).
        """
        self._closed = True
        self._sink.close()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
