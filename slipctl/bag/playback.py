"""Replay planning, pure: topic selection, remapping, start offset, rate, QoS choice.

The player node (slipctl.nodes.player) only sleeps until each message's due
time and publishes; the arithmetic lives here.
"""

from __future__ import annotations

from dataclasses import dataclass

import yaml

from slipctl.bag.container.writer import QosProfile
from slipctl.core.errors import DomainError


class PlaybackError(DomainError):
    """A replay setting (remap, rate, offset) is malformed; the message names it."""


def parse_remaps(specs: list[str] | tuple[str, ...]) -> dict[str, str]:
    """``["old:=new", ...]`` -> ``{old: new}``; PlaybackError names a bad spec."""
    out: dict[str, str] = {}
    for s in specs:
        old, sep, new = s.partition(":=")
        if not sep or not old.startswith("/") or not new.startswith("/"):
            raise PlaybackError(f"remap {s!r} is not /old:=/new")
        out[old] = new
    return out


@dataclass(frozen=True)
class Timing:
    """Maps bag log time [ns] to a wall-clock due time [s] (time.monotonic base).

    ``due = wall_start + (log_ns - bag_start_ns - offset_ns) / rate * 1e-9``.
    """

    bag_start_ns: int
    wall_start: float
    rate: float = 1.0
    offset_s: float = 0.0

    def __post_init__(self) -> None:
        if not self.rate > 0.0:
            raise PlaybackError(f"rate {self.rate} must be > 0")
        if self.offset_s < 0.0:
            raise PlaybackError(f"start offset {self.offset_s} s must be >= 0")

    @property
    def first_ns(self) -> int:
        """Log time [ns] of the first message played (earlier ones are skipped)."""
        return self.bag_start_ns + round(self.offset_s * 1e9)

    def due(self, log_ns: float) -> float:
        """Wall time [s] at which the message logged at ``log_ns`` is published."""
        return self.wall_start + (log_ns - self.first_ns) * 1e-9 / self.rate


def offered_qos(text: str) -> list[QosProfile]:
    """Parse ``offered_qos_profiles`` channel metadata (v9 strings or older ints)."""
    if not text or text.strip() in ("", "[]"):
        return []
    try:
        items = yaml.safe_load(text)
    except yaml.YAMLError:
        return []
    if not isinstance(items, list):
        return []
    ints = {"history": ("system_default", "keep_last", "keep_all"),
            "reliability": ("system_default", "reliable", "best_effort"),
            "durability": ("system_default", "transient_local", "volatile"),
            "liveliness": ("system_default", "automatic", "manual_by_node",
                           "manual_by_topic")}
    out = []
    for it in items:
        try:
            vals = {}
            for k, names in ints.items():
                v = it[k]
                vals[k] = names[v] if isinstance(v, int) and 0 <= v < len(names) else str(v)
            if vals["liveliness"] == "manual_by_node":
                vals["liveliness"] = "automatic"
            out.append(QosProfile(
                history=vals["history"], depth=int(it.get("depth", 10)),
                reliability=vals["reliability"], durability=vals["durability"],
                liveliness=vals["liveliness"]))
        except (KeyError, TypeError, ValueError):
            continue
    return out


def replay_qos(profiles: list[QosProfile]) -> tuple[str, str]:
    """(reliability, durability) to offer on replay, as rosbag2 adapts recorded offers.

    All recorded publishers agreeing -> their policies; else (or none) reliable/volatile.
    """
    rel = {p.reliability for p in profiles}
    dur = {p.durability for p in profiles}
    if len(rel) == 1 and len(dur) == 1:
        r, d = rel.pop(), dur.pop()
        return (r if r in ("reliable", "best_effort") else "reliable",
                d if d in ("volatile", "transient_local") else "volatile")
    return "reliable", "volatile"
