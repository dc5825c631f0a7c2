"""Health of a node as ``/diagnostics`` reports it (issue 28, item 2), without ROS.

ROS tools (rqt_robot_monitor, Foxglove's Diagnostics panel, diagnostic_aggregator)
read ``diagnostic_msgs/DiagnosticArray``: per node and concern one
``DiagnosticStatus`` with a level (OK, WARN, ERROR, STALE), a message and key/value
strings, named ``"node: concern"`` and published about once a second and at once on a
change, as ``diagnostic_updater`` does.  This module is that bookkeeping:

* :class:`Status`: one concern's status; its values are text (never a non-finite
  number: :func:`value_text`).
* :class:`HealthBoard`: the statuses of one node.  A node sets each concern when it
  knows something (``set``) and advances the board by the time passed (``tick(dt)``),
  which answers what to publish: every status, once per ``period``, and at once (at
  most every ``min_gap``) when a level or a message changed.  A concern not set for
  ``stale_after`` becomes STALE, saying for how long.
* the concerns' rules, facts in and (level, message) out, the message saying what to
  do: :func:`freshness`, :func:`stop_reasons`, :func:`saturation`.

Times are seconds [s] of a clock that does not stop (the node's steady clock).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import IntEnum

from slipctl.core.validation import ParameterError


class Level(IntEnum):
    """``diagnostic_msgs/DiagnosticStatus`` levels (the message's byte values)."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


def value_text(value: object) -> str:
    """A status value as text: numbers to 6 significant digits, a non-finite number as
    ``not finite`` (a diagnostic message never carries one as a number), booleans as
    ``true``/``false``."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f"{value:.6g}" if math.isfinite(value) else "not finite"
    return str(value)


@dataclass(frozen=True)
class Status:
    """One concern of one node: ``name`` (``"node: concern"``), ``level``, ``message``
    (what is wrong and what to do) and ``values`` ((key, text) pairs)."""

    name: str
    level: Level
    message: str
    values: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError(f"status name {self.name!r} must be a non-empty string")
        if not isinstance(self.message, str) or not self.message:
            raise ParameterError(f"status {self.name}: message {self.message!r} must be a "
                                 "non-empty string")
        if not isinstance(self.level, Level):
            raise ParameterError(f"status {self.name}: level {self.level!r} is not a Level")


@dataclass
class _Entry:
    status: Status
    age: float = 0.0           # [s] since it was last set


class HealthBoard:
    """The statuses of node ``node`` (see the module docstring).

    Parameters
    ----------
    node : the node's name (the first part of every status name).
    period : [s] between two full publications (diagnostic_updater's 1 s).
    min_gap : [s] at least between two publications on change.
    stale_after : [s] without a ``set`` after which a concern is STALE.
    """

    def __init__(self, node: str, period: float = 1.0, min_gap: float = 0.1,
                 stale_after: float = 5.0) -> None:
        for key, value in (("period", period), ("min_gap", min_gap),
                           ("stale_after", stale_after)):
            if not (math.isfinite(value) and value > 0.0):
                raise ParameterError(f"HealthBoard {key} = {value!r} must be a positive "
                                     "number of seconds")
        self.node = node
        self.period, self.min_gap, self.stale_after = period, min_gap, stale_after
        self._entries: dict[str, _Entry] = {}
        self._since_publish = math.inf        # [s]: the first tick publishes
        self._changed = False

    def set(self, concern: str, level: Level, message: str, **values: object) -> None:
        """Set a concern's status; a new level or message is published at once (at the
        next :meth:`tick` at least ``min_gap`` after the last publication)."""
        status = Status(f"{self.node}: {concern}", level, message,
                        tuple((k, value_text(v)) for k, v in values.items()))
        old = self._entries.get(concern)
        if old is None or (old.status.level, old.status.message) != (level, message):
            self._changed = True
        self._entries[concern] = _Entry(status)

    def retain(self, keep: Callable[[str], bool]) -> None:
        """Drop the statuses whose name ``keep(name)`` refuses (a node's concerns gone
        with what made them); a drop is a change (published)."""
        gone = [c for c, e in self._entries.items() if not keep(e.status.name)]
        for concern in gone:
            del self._entries[concern]
        self._changed = self._changed or bool(gone)

    def statuses(self) -> tuple[Status, ...]:
        """Every concern's status now (STALE where not set for ``stale_after``)."""
        out = []
        for entry in self._entries.values():
            s = entry.status
            if entry.age > self.stale_after and s.level is not Level.STALE:
                s = Status(s.name, Level.STALE, f"no update for {entry.age:.1f} s: is the "
                           "node's loop running? (last: " + s.message + ")", s.values)
            out.append(s)
        return tuple(out)

    @property
    def level(self) -> Level:
        """The worst level of the node's concerns (OK when it has none)."""
        return max((s.level for s in self.statuses()), default=Level.OK)

    def tick(self, dt: float) -> tuple[Status, ...] | None:
        """Advance by ``dt`` [s]; the statuses to publish now, or None."""
        if not (math.isfinite(dt) and dt >= 0.0):
            return None                                      # a bad step is no time
        self._since_publish += dt
        for entry in self._entries.values():
            before = entry.age
            entry.age += dt
            if before <= self.stale_after < entry.age:
                self._changed = True                         # going stale is a change
        # (a tolerance for the sum of the steps: ten ticks of 0.1 s are a period)
        since = self._since_publish + 1e-9
        due = since >= self.period or (self._changed and since >= self.min_gap)
        if not due or not self._entries:
            return None
        self._since_publish, self._changed = 0.0, False
        return self.statuses()


def freshness(what: str, age: float | None, timeout: float) -> tuple[Level, str]:
    """An input's freshness: ``age`` [s] of its newest sample on the steady clock (None:
    none yet) against ``timeout`` [s], the stop rule's."""
    if age is None:
        return Level.WARN, f"no {what} yet: is its publisher running and the topic remapped?"
    if not math.isfinite(age) or age > timeout:
        shown = value_text(age)
        return Level.ERROR, (f"{what} is {shown} s old (timeout {timeout:g} s): the wheels "
                             "are stopped; check its publisher")
    return Level.OK, f"{what} fresh ({age:.3f} s old)"


def stop_reasons(reasons: Sequence[str]) -> tuple[Level, str]:
    """The stop reasons in force (none: commanding).  An e-stop or a standstill command
    is the operator's choice (WARN); anything else stops a rover that was asked to move
    (ERROR)."""
    if not reasons:
        return Level.OK, "commanding"
    chosen = all(r in ("estop", "standstill") for r in reasons)
    return (Level.WARN if chosen else Level.ERROR), ("wheels stopped: " + ", ".join(reasons))


def saturation(what: str, fraction: float, limit_name: str) -> tuple[Level, str]:
    """How much of the last period ``what`` sat at its limit (``fraction`` [-] in
    [0, 1]); the message names the parameter to change."""
    if not math.isfinite(fraction):
        return Level.WARN, f"{what} saturation unknown (not finite)"
    if fraction <= 0.0:
        return Level.OK, f"{what} within its limit"
    return Level.WARN, (f"{what} at its limit {100.0 * min(fraction, 1.0):.0f} % of the "
                        f"time: command less, or raise {limit_name} if the rover can")
