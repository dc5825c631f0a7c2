"""The base of slipctl's domain errors.

Every error raised because an *input* breaks a domain rule (a parameter out of
range, a malformed message, a degenerate geometry, a damaged bag) subclasses
:class:`DomainError`, itself a ValueError, and carries the bad value in its
message.  Nodes and commands catch :class:`DomainError` (and its subclasses), never
bare ValueError, so a programming error still surfaces as a traceback.
"""

from __future__ import annotations

from dataclasses import dataclass


class DomainError(ValueError):
    """An input that breaks a domain rule; the message names it and its value."""


LEVELS = ("info", "warn", "error")


@dataclass(frozen=True)
class Problem:
    """One reason for a throttled log line, returned by a core object (never logged in
    the core): ``key`` the kind of problem (the throttling key), ``text`` the line,
    ``level`` one of :data:`LEVELS`.  The node hands it to its
    :class:`slipctl.ros.logs.ProblemLog` (:meth:`~slipctl.ros.logs.ProblemLog.report`).
    """

    key: str
    text: str
    level: str = "warn"

    def __post_init__(self) -> None:
        if self.level not in LEVELS:
            raise DomainError(f"problem level {self.level!r} is not one of {LEVELS}")
