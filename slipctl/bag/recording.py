"""Recording, the rclpy side of it: the subscription QoS that adapts to the publishers'
offers (rosbag2's rule), the output paths of a recording and the topics it records.

The recorder node (slipctl.nodes.recorder) discovers topics, subscribes raw and
queues for :class:`slipctl.bag.container.queued.QueuedWriter`; the choices live here,
as the player's do in :mod:`slipctl.bag.playback`.
"""

from __future__ import annotations

from datetime import datetime
from pathlib import Path
from typing import Any

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from slipctl.bag.container.writer import INFINITE, QosProfile
from slipctl.core import stamps


def _duration(d: Any) -> tuple[int, int]:
    """An rclpy Duration as the bag's ``(sec [s], nanosec [ns])``; none, zero or beyond
    rosbag2's largest is :data:`INFINITE` (rosbag2 writes an unset duration so)."""
    ns = int(getattr(d, "nanoseconds", 0))
    sec, nanosec = stamps.from_ns(ns)
    if ns <= 0 or ns >= 0x7FFFFFFFFFFFFFFF or sec >= INFINITE[0]:
        return INFINITE
    return sec, nanosec


def offered(qos: QoSProfile) -> QosProfile:
    """An rclpy QoSProfile as the bag's QosProfile (enum names in lower case)."""
    def name(v: Any, default: str) -> str:
        n = getattr(v, "name", str(v)).lower()
        return n if n else default
    rel = name(qos.reliability, "unknown")
    dur = name(qos.durability, "unknown")
    live = name(qos.liveliness, "unknown")
    hist = name(qos.history, "unknown")
    return QosProfile(
        history=hist if hist in ("system_default", "keep_last", "keep_all") else "unknown",
        depth=int(qos.depth),
        reliability=rel if rel in ("system_default", "reliable", "best_effort",
                                   "best_available") else "unknown",
        durability=dur if dur in ("system_default", "transient_local", "volatile",
                                  "best_available") else "unknown",
        deadline=_duration(qos.deadline), lifespan=_duration(qos.lifespan),
        liveliness=live if live in ("system_default", "automatic", "manual_by_topic",
                                    "best_available") else "unknown",
        liveliness_lease_duration=_duration(qos.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(qos.avoid_ros_namespace_conventions))


def adapt_qos(offers: list[QosProfile], depth: int) -> QoSProfile:
    """Subscription QoS compatible with every publisher (rosbag2's rule)."""
    reliable = bool(offers) and all(o.reliability == "reliable" for o in offers)
    transient = bool(offers) and all(o.durability == "transient_local" for o in offers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient
        else DurabilityPolicy.VOLATILE,
        liveliness=LivelinessPolicy.AUTOMATIC)


def default_output() -> str:
    """``bags/run_<YYYYmmdd_HHMMSS>.mcap``."""
    return f"bags/run_{datetime.now():%Y%m%d_%H%M%S}.mcap"


def bag_file(output: str) -> tuple[Path, bool]:
    """(mcap file, directory form?) for an ``output`` setting."""
    p = Path(output or default_output())
    if p.suffix == ".mcap":
        return p, False
    return p / f"{p.name}_0.mcap", True


def existing_bag(path: Path, as_dir: bool) -> Path | None:
    """What recording to ``path`` would replace: the file, or the folder's metadata.yaml."""
    if path.exists():
        return path
    meta = path.parent / "metadata.yaml"
    return meta if as_dir and meta.exists() else None


def records_topic(topic: str, selection: set[str] | frozenset[str]) -> bool:
    """Whether a recording of the topics ``selection`` (empty: all) records ``topic``: a
    selected one, or with no selection any topic but a hidden one (a name part that
    starts with ``_``, as rosbag2 skips them)."""
    if selection:
        return topic in selection
    return not any(part.startswith("_") for part in topic.split("/"))
