"""The periods a recorded ``/diagnostics`` status was not OK (``bag summary``; pure).

A node publishes each of its statuses (``"node: concern"``) about once a second and at
once on a change (:mod:`slipctl.core.health`).  From the samples of a recording, one
``(t [s], name, level, message)`` per status and message, :func:`health_periods` finds
per status name the runs at one level other than OK: WARN, ERROR and STALE.

* A period starts at its first sample and ends at the first sample of the same status
  at another level (the change), so OK samples end a period and are never listed.
* A status not heard from for more than ``max_gap`` [s] ends its period at its last
  sample (the node stopped, or the recording lost it): ``ongoing`` false, ``cut``
  true.
* A period still in force at the status's last sample ends there, ``ongoing`` true.
* The message is the period's first; the number of other messages it had is kept
  (a freshness error says its age, which changes every second).

Samples are taken in time order (sorted here, stable: equal times keep their order).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

from slipctl.core.errors import DomainError
from slipctl.core.health import Level


@dataclass(frozen=True)
class HealthSample:
    """One recorded status: ``t`` [s], ``name`` (``"node: concern"``), ``level`` (0-3,
    :class:`~slipctl.core.health.Level`) and ``message``."""

    t: float
    name: str
    level: int
    message: str


@dataclass(frozen=True)
class HealthPeriod:
    """A status at one level other than OK from ``start`` to ``end`` [s]."""

    name: str
    level: str            # WARN, ERROR or STALE
    start: float
    end: float
    message: str
    other_messages: int = 0
    ongoing: bool = False  # still at this level at the status's last sample
    cut: bool = False      # ended by a gap of more than max_gap in the status

    @property
    def duration(self) -> float:
        """``end - start`` [s]."""
        return self.end - self.start


def _level_name(level: int) -> str:
    try:
        return Level(level).name
    except ValueError:
        return f"level {level}"


def health_periods(samples: Iterable[HealthSample], max_gap: float = 5.0
                   ) -> list[HealthPeriod]:
    """The WARN, ERROR and STALE periods of every status (see the module docstring), in
    order of start time.

    Raises DomainError when ``max_gap`` [s] is not a positive number.
    """
    if not (isinstance(max_gap, int | float) and math.isfinite(max_gap) and max_gap > 0.0):
        raise DomainError(f"max_gap = {max_gap!r} must be a positive number of seconds")
    ordered = sorted((s for s in samples if math.isfinite(s.t)), key=lambda s: s.t)
    out: list[HealthPeriod] = []
    # per status: (first sample of the run, last sample seen, other messages seen)
    running: dict[str, tuple[HealthSample, HealthSample, set[str]]] = {}

    def close(name: str, end: float, ongoing: bool, cut: bool) -> None:
        first, _, others = running.pop(name)
        if first.level != Level.OK:
            out.append(HealthPeriod(name, _level_name(first.level), first.t, end,
                                    first.message, len(others), ongoing, cut))

    for s in ordered:
        run = running.get(s.name)
        if run is not None:
            first, last, others = run
            if s.t - last.t > max_gap:
                close(s.name, last.t, False, True)
            elif s.level != first.level:
                close(s.name, s.t, False, False)
            else:
                if s.message != first.message:
                    others.add(s.message)
                running[s.name] = (first, s, others)
                continue
        running[s.name] = (s, s, set())
    for name in list(running):
        close(name, running[name][1].t, True, False)
    return sorted(out, key=lambda p: (p.start, p.name))
