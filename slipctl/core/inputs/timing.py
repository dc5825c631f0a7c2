"""Time steps between stamped samples, for the filters of the controller.

Every stateful law (PID, slip filter, rate limiter) advances by the time between
the *stamps* of the samples it is fed, not by the time they arrive: replaying the
same data gives the same result, and a lockstep simulation is deterministic.
:class:`SampleClock` turns a stream of stamps into steps and says what to do with
the odd ones (docs/safety.md):

* the first stamp, or the first after a reset: ``START`` (initialise, no step);
* a repeated stamp: ``REPEAT`` (no new information; hold);
* a stamp behind the last one: ``BACK`` (the source restarted or the clock was
  reset): start again from this stamp, and the caller resets its state;
* a step longer than ``max_gap``: ``GAP`` (the source paused): start again too;
* otherwise ``STEP`` with ``dt > 0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum


class StepKind(Enum):
    """How a new stamp relates to the previous one."""

    START = "start"
    STEP = "step"
    REPEAT = "repeat"
    BACK = "back"
    GAP = "gap"


@dataclass(frozen=True)
class Step:
    """One :meth:`SampleClock.advance`: the kind and, for ``STEP``, ``dt`` [s] (else 0)."""

    kind: StepKind
    dt: float = 0.0

    @property
    def restart(self) -> bool:
        """True when the caller must (re)initialise its state from this sample."""
        return self.kind in (StepKind.START, StepKind.BACK, StepKind.GAP)


class SampleClock:
    """Steps between the stamps [s] of one input stream (see the module docstring).

    Parameters
    ----------
    max_gap : float
        Longest step [s] taken as a step; a longer pause restarts (``GAP``).
    """

    def __init__(self, max_gap: float) -> None:
        if not (math.isfinite(max_gap) and max_gap > 0.0):
            raise ValueError(f"max_gap = {max_gap!r} must be finite and > 0")
        self.max_gap = float(max_gap)
        self._last: float | None = None

    @property
    def last(self) -> float | None:
        """The last stamp taken [s] (None before the first or after a reset)."""
        return self._last

    def reset(self) -> None:
        """Forget the last stamp: the next one is a ``START``."""
        self._last = None

    def advance(self, stamp: float) -> Step:
        """Take ``stamp`` [s] (finite) and say how it relates to the previous one."""
        if not math.isfinite(stamp):
            raise ValueError(f"stamp {stamp!r} is not finite")
        last = self._last
        if last is None:
            self._last = stamp
            return Step(StepKind.START)
        if stamp == last:
            return Step(StepKind.REPEAT)
        self._last = stamp
        if stamp < last:
            return Step(StepKind.BACK)
        dt = stamp - last
        if dt > self.max_gap:
            return Step(StepKind.GAP)
        return Step(StepKind.STEP, dt)
