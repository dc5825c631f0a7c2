"""A bag's ``/diagnostics``: the WARN, ERROR and STALE periods of its statuses (no rclpy).

``diagnostic_msgs/DiagnosticArray`` messages as the nodes publish them
(:mod:`slipctl.ros.diagnostics`), or any other publisher's (diagnostic_updater's,
a driver's): one sample per status, timed by the array's header stamp (the node's
clock: simulated time in a simulated run, as the other topics' stamps), by the
receive time where the stamp is zero.  The periods are
:func:`slipctl.core.offline.health_periods.health_periods`'s.
"""

from __future__ import annotations

from typing import Any

from slipctl.bag.container.reader import BagReader
from slipctl.core import stamps
from slipctl.core.offline.health_periods import HealthPeriod, HealthSample, health_periods

#: The standard topic.
DIAGNOSTICS = "/diagnostics"


def health_samples(reader: BagReader, topic: str = DIAGNOSTICS) -> list[HealthSample]:
    """Every status of every ``topic`` message, in file order."""
    if topic not in reader.topics():
        return []
    out = []
    for raw, msg in reader.decoded([topic]):
        stamp = msg["header"]["stamp"]
        ns = stamps.to_ns(stamp["sec"], stamp["nanosec"])
        t = stamps.seconds(ns) if ns > 0 else raw.log_time * 1e-9
        for status in msg["status"]:
            level = status["level"]
            level = level[0] if isinstance(level, bytes | bytearray) else int(level)
            out.append(HealthSample(t, str(status["name"]), level, str(status["message"])))
    return out


def health_report(reader: BagReader, topic: str = DIAGNOSTICS) -> dict[str, Any] | None:
    """``bag summary``'s ``diagnostics`` entry: the topic, how many statuses it had
    and the periods (dicts of :class:`HealthPeriod`'s fields); None without the topic."""
    if topic not in reader.topics():
        return None
    samples = health_samples(reader, topic)
    periods = health_periods(samples)
    return {"topic": topic, "statuses": len({s.name for s in samples}),
            "periods": [_as_dict(p) for p in periods]}


def _as_dict(p: HealthPeriod) -> dict[str, Any]:
    return {"name": p.name, "level": p.level, "start_s": p.start, "end_s": p.end,
            "message": p.message, "other_messages": p.other_messages,
            "ongoing": p.ongoing, "cut": p.cut}


def health_lines(report: dict[str, Any] | None) -> list[str]:
    """``bag summary``'s text lines of :func:`health_report` (none without the topic)."""
    if report is None:
        return []
    periods = report["periods"]
    head = (f"diagnostics:         {report['topic']}: {report['statuses']} statuses, "
            + (f"{len(periods)} WARN/ERROR/STALE periods" if periods else "all OK"))
    lines = [head]
    for p in periods:
        end = ("to the end" if p["ongoing"] else "then no update" if p["cut"] else "")
        more = f" (+{p['other_messages']} other messages)" if p["other_messages"] else ""
        lines.append(f"  {p['start_s']:9.3f} .. {p['end_s']:9.3f} s  {p['level']:<5} "
                     f"{p['name']}: {p['message']}{more}" + (f" [{end}]" if end else ""))
    return lines
