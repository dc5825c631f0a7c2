"""Bag inspection: ``info``, ``echo``, ``export`` (no rclpy).

Everything here works from the recorded topics alone (the driver interface of
docs/architecture.md), so a bag from real hardware is inspected exactly like one
from the simulator.  The run analyses live beside it and are re-exported here:
:func:`~slipctl.bag.analysis.signals.load_run` (the signals),
:func:`~slipctl.bag.analysis.summary.summary` (the paper's metrics) and
:func:`~slipctl.bag.analysis.summary.format_summary`.
"""

from __future__ import annotations

import csv
import datetime as _dt
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from slipctl.bag.analysis.signals import SLIP_TOPICS, Run, Series, load_run
from slipctl.bag.analysis.summary import format_summary, summary
from slipctl.bag.container.reader import BagError, BagReader
from slipctl.bag.decoding.decode import DecodeError, flatten

__all__ = ["SLIP_TOPICS", "Export", "Run", "Series", "echo", "export_csv", "format_info",
           "format_summary", "info", "load_run", "summary", "topic_filename"]


# ------------------------------------------------------------------ info
def info(reader: BagReader) -> dict[str, Any]:
    """What ``ros2 bag info`` shows, as a dict (times in ns and s, sizes in bytes)."""
    s = reader.stats
    meta = reader.rosbag2_metadata() or {}
    topics = []
    for ch in sorted(reader.channels.values(), key=lambda c: c.topic):
        topics.append({"topic": ch.topic, "type": reader.type_of(ch),
                       "count": s.per_channel.get(ch.id, 0),
                       "serialization_format": ch.message_encoding,
                       "offered_qos_profiles": ch.metadata.get("offered_qos_profiles", "")})
    duration = (s.end - s.start) if s.message_count else 0
    return {
        "file": str(reader.path), "size_bytes": reader.size, "profile": reader.profile,
        "library": reader.library, "storage_identifier": "mcap",
        "ros_distro": meta.get("ros_distro", ""),
        "message_count": s.message_count, "duration_s": duration * 1e-9,
        "start_ns": s.start, "end_ns": s.end,
        "chunk_count": s.chunk_count, "compression": sorted(c or "none" for c in s.compression),
        "compressed_bytes": s.compressed_bytes, "uncompressed_bytes": s.uncompressed_bytes,
        "has_summary": reader.has_summary,
        "rosbag2_metadata_record": bool(meta),
        "topics": topics,
        "schemas": [{"id": sc.id, "name": sc.name, "encoding": sc.encoding,
                     "bytes": len(sc.data)} for sc in reader.schemas.values()],
        "problems": list(reader.problems),
    }


def _stamp(ns: int) -> str:
    t = _dt.datetime.fromtimestamp(ns * 1e-9, tz=_dt.UTC)
    return f"{t:%b %d %Y %H:%M:%S}.{ns % 1_000_000_000:09d} ({ns * 1e-9:.9f})"


def _size(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    return f"{n} B"


def format_info(d: dict[str, Any]) -> str:
    """``ros2 bag info``-like text of :func:`info`'s dict."""
    ratio = (d["uncompressed_bytes"] / d["compressed_bytes"]) if d["compressed_bytes"] else 0
    lines = [
        f"Files:             {d['file']}",
        f"Bag size:          {_size(d['size_bytes'])}",
        f"Storage id:        mcap (profile {d['profile'] or '-'}, written by "
        f"{d['library'] or '?'})",
        f"ROS Distro:        {d['ros_distro'] or '-'}",
        f"Duration:          {d['duration_s']:.9f}s",
        f"Start:             {_stamp(d['start_ns'])}",
        f"End:               {_stamp(d['end_ns'])}",
        f"Messages:          {d['message_count']}",
        f"Chunks:            {d['chunk_count']} ({', '.join(d['compression']) or '-'}, "
        f"{_size(d['uncompressed_bytes'])} -> {_size(d['compressed_bytes'])}"
        + (f", ratio {ratio:.1f}" if ratio else "") + ")",
        f"Summary:           {'yes' if d['has_summary'] else 'no (rebuilt by scanning)'}",
    ]
    width = max((len(t["topic"]) for t in d["topics"]), default=0)
    twidth = max((len(t["type"]) for t in d["topics"]), default=0)
    for i, t in enumerate(d["topics"]):
        lead = "Topic information: " if i == 0 else " " * 19
        lines.append(f"{lead}Topic: {t['topic']:<{width}} | Type: {t['type']:<{twidth}} | "
                     f"Count: {t['count']} | Serialization Format: {t['serialization_format']}")
    if not d["topics"]:
        lines.append("Topic information: (none)")
    for i, sc in enumerate(d["schemas"]):
        lead = "Schemas:           " if i == 0 else " " * 19
        lines.append(f"{lead}{sc['name']} ({sc['encoding']}, {sc['bytes']} B)")
    for p in d["problems"]:
        lines.append(f"Problem:           {p}")
    return "\n".join(lines)


# ------------------------------------------------------------------ echo
def _plain(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, list):
        return [_plain(v) for v in obj]
    return obj


def echo(reader: BagReader, topic: str, limit: int | None = None) -> Iterator[str]:
    """YAML documents of the decoded messages of ``topic`` (file order).

    Undecodable messages are skipped and recorded in ``reader.undecodable``.
    Raises BagError if the bag has no such topic, DecodeError if it has no schema.
    """
    if topic not in reader.topics():
        raise BagError(f"topic {topic!r} is not in the bag (topics: "
                       + ", ".join(sorted(reader.topics())) + ")")
    for n, (raw, msg) in enumerate(reader.decoded([topic])):
        if limit is not None and n >= limit:
            return
        head = f"# {topic}  log_time {raw.log_time * 1e-9:.9f}  publish_time " \
               f"{raw.publish_time * 1e-9:.9f}\n"
        yield head + yaml.safe_dump(_plain(msg), sort_keys=False, default_flow_style=None,
                                    width=100).rstrip("\n") + "\n---"


# ---------------------------------------------------------------- export
def topic_filename(topic: str) -> str:
    """File stem for a topic: ``/sim/wheel_wrench/wheel_1`` -> ``sim__wheel_wrench__wheel_1``."""
    return topic.strip("/").replace("/", "__") or "root"


@dataclass
class Export:
    """What :func:`export_csv` wrote and what it could not.

    ``written``: topic -> (CSV path, rows); ``no_schema``: topic -> (reason, messages)
    for topics without a usable definition (nothing exported); undecodable single
    messages are in the reader's ``undecodable``.
    """

    written: dict[str, tuple[Path, int]] = field(default_factory=dict)
    no_schema: dict[str, tuple[str, int]] = field(default_factory=dict)


def export_csv(reader: BagReader, outdir: str | Path,
               topics: list[str] | None = None) -> Export:
    """One CSV per topic: ``log_time_ns, publish_time_ns`` then the flattened numeric fields.

    Columns are the union over the topic's messages in first-seen order (empty
    where a message lacks one).  A message that does not decode is skipped and
    recorded (``reader.undecodable``, with its log time); the rest of its topic is
    exported.  A topic without a usable schema is listed in ``no_schema``; if it
    was asked for by name, DecodeError is raised instead.
    """
    out = Path(outdir)
    chans = reader.topics()
    chosen = sorted(chans) if topics is None else topics
    for t in chosen:
        if t not in chans:
            raise BagError(f"topic {t!r} is not in the bag (topics: "
                           + ", ".join(sorted(chans)) + ")")
    res = Export()
    decoders = {}
    for t in chosen:
        try:
            decoders[t] = reader.decoder(chans[t])
        except DecodeError as exc:
            if topics is not None:
                raise
            res.no_schema[t] = (str(exc), reader.stats.per_channel.get(chans[t].id, 0))
    out.mkdir(parents=True, exist_ok=True)
    rows: dict[str, list[dict[str, float]]] = {t: [] for t in decoders}
    times: dict[str, list[tuple[int, int]]] = {t: [] for t in decoders}
    cols: dict[str, dict[str, None]] = {t: {} for t in decoders}
    for raw in reader.messages(list(decoders)):
        t = raw.channel.topic
        try:
            flat = flatten(decoders[t](raw.data))
        except DecodeError:
            reader.undecodable.setdefault(t, []).append(raw.log_time)
            continue
        rows[t].append(flat)
        times[t].append((raw.log_time, raw.publish_time))
        for k in flat:
            cols[t].setdefault(k, None)
    for t in decoders:
        path = out / f"{topic_filename(t)}.csv"
        keys = list(cols[t])
        with path.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["log_time_ns", "publish_time_ns", *keys])
            for (lt, pt), flat in zip(times[t], rows[t], strict=True):
                w.writerow([lt, pt, *(repr(flat[k]) if k in flat else "" for k in keys)])
        res.written[t] = (path, len(rows[t]))
    return res
