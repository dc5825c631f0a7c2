"""The simulated driver's command rules, pure: the lockstep answer, its wait and the
command hold (no rclpy, no pybullet; :mod:`sim_bridge.node` wires them).

* :class:`LockstepAnswer`: which wheel command answers the period being stepped.  The
  answer is the first wheel command received after the period's publish that is
  tagged with the period's stamp, or carries no tag (a foreign controller), or was
  refused (then the hold below applies): the bridge steps on at once.  A command
  tagged for another period (late) is ignored; a watchdog stop
  (:data:`slipctl.ros.convert.WATCHDOG`) is applied but is not an answer.
* :func:`wait_for_answer`: spin until the answer came or ``lockstep_timeout`` [s of
  wall time] passed; at the deadline what is already queued is taken before it counts
  as a timeout (a stalled process may hold the answer).
* :class:`DriverCommands`: the three together with the commands' validation
  (length, finiteness, saturation to the joints' limits), as the node uses them.
* :class:`Pacer`: the wall-clock deadlines of ``mode = realtime``; :class:`PeriodWait`
  the period's wait of either mode, with its lockstep timeouts counted.
* :class:`CommandHold`: the last valid wheel command holds until it is
  ``command_timeout`` [s of simulated time] old, then the wheels get 0, as
  ros2_control's forward controllers hold theirs.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from enum import Enum
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipctl.core.control.modes import command_vector
from slipctl.core.errors import DomainError, Problem

#: Callbacks taken at a lockstep deadline before it counts as a timeout.
DRAIN_SPINS = 100


class Offer(Enum):
    """What a wheel command is to the period being stepped."""

    ANSWER = "answer"          # apply it; the period is answered
    APPLY = "apply"            # apply it (a watchdog stop); not an answer
    LATE = "late"              # the answer to another period: ignore it


class LockstepAnswer:
    """Whether the period being stepped is answered (module docstring)."""

    def __init__(self, watchdog_tag: int) -> None:
        self._watchdog = watchdog_tag
        self.stamp: int | None = None       # stamp [ns] of the period being answered
        self.answered = True
        self.late = 0

    def open(self, stamp_ns: int) -> None:
        """A period stamped ``stamp_ns`` [ns] was published: its answer is awaited."""
        self.stamp, self.answered = stamp_ns, False

    def refused(self) -> None:
        """An unreadable wheel command arrived: it answers the period (the hold applies)."""
        self.answered = True

    def offer(self, tag: int | None) -> Offer:
        """What a readable wheel command tagged ``tag`` (None: untagged) is."""
        if tag is not None and tag not in (self._watchdog, self.stamp):
            self.late += 1
            return Offer.LATE
        if tag == self._watchdog:
            return Offer.APPLY
        self.answered = True
        return Offer.ANSWER


def wait_for_answer(answered: Callable[[], bool], spin: Callable[[float], None],
                    timeout: float, clock: Callable[[], float] = time.monotonic,
                    drain: int = DRAIN_SPINS) -> bool:
    """Spin (``spin(timeout_sec)``) until ``answered()`` or ``timeout`` [s of ``clock``]
    passed; whether the answer came (False: a lockstep timeout)."""
    deadline = clock() + timeout
    while not answered():
        remaining = deadline - clock()
        if remaining <= 0.0:
            for _ in range(drain):       # take what is queued before calling it a timeout
                spin(0.0)
                if answered():
                    return True
            return False
        spin(remaining)
    return True


class CommandHold:
    """The last valid wheel command [rad/s] of ``n`` wheels, held for ``timeout`` [s of
    simulated time] (module docstring)."""

    def __init__(self, n: int, timeout: float) -> None:
        if not (math.isfinite(timeout) and timeout > 0.0):
            raise ValueError(f"command timeout {timeout!r} s must be finite and > 0")
        self.timeout = float(timeout)
        self._cmd = np.zeros(n)
        self._zeros = np.zeros(n)
        self._received_at: float | None = None
        self.count = 0
        self.stopped = True

    def take(self, command: ArrayLike, now: float) -> None:
        """A valid wheel command arrived at simulated time ``now`` [s]."""
        self._cmd = np.asarray(command, dtype=float)
        self._received_at = now
        self.count += 1

    def at(self, now: float) -> tuple[NDArray[np.float64], str]:
        """The wheel command in force at ``now`` [s] and, when the wheels stop now (the
        held command just timed out), why (else an empty string)."""
        rx = self._received_at
        if rx is not None and now - rx <= self.timeout + 1e-12:
            self.stopped = False
            return self._cmd, ""
        why = ""
        if not self.stopped:
            age = now - rx if rx is not None else math.inf
            why = (f"wheels stopped: last valid wheel command {age:.3f} s old "
                   f"(command_timeout {self.timeout:g} s)")
        self.stopped = True
        return self._zeros, why


class Pacer:
    """Wall-clock deadlines [s] of realtime periods: one period of wall time after the
    last; a pacer that fell more than a period behind starts again from now."""

    def __init__(self) -> None:
        self._next: float | None = None

    def reset(self) -> None:
        """Start again from the next call's ``now``."""
        self._next = None

    def next(self, wall: float, now: float) -> tuple[float, bool]:
        """The deadline of the period of ``wall`` [s] starting ``now`` [s], and whether it
        was behind and resynchronised."""
        behind = self._next is not None and self._next < now - wall
        if self._next is None or behind:
            self._next = now
        self._next += wall
        return self._next, behind


class PeriodWait:
    """How a period waits for its commands, in wall time: ``lockstep`` spins until the
    period's answer (:attr:`answer`) or ``lockstep_timeout`` [s] (:func:`wait_for_answer`),
    ``realtime`` spins until the period's wall-clock deadline at ``rate_factor`` times
    real time (:class:`Pacer`).  Counts the lockstep timeouts (:attr:`timeouts`); what
    went wrong comes back as a Problem.

    Parameters
    ----------
    answer : the lockstep answer the driver's wheel commands feed.
    mode : ``lockstep`` or ``realtime`` (any case).
    lockstep_timeout : the longest wait for an answer [s of wall time].
    rate_factor : realtime: the simulation runs this many times faster than the wall [-].
    clock : the wall clock [s] (tests may pass their own).
    """

    def __init__(self, answer: LockstepAnswer, mode: str, lockstep_timeout: float,
                 rate_factor: float, clock: Callable[[], float] = time.monotonic) -> None:
        self.answer = answer
        self._pacer = Pacer()
        self._clock = clock
        self.timeouts = 0
        self.mode, self.lockstep_timeout, self.rate_factor = "", 0.0, 0.0
        self.configure(mode, lockstep_timeout, rate_factor)

    def configure(self, mode: str, lockstep_timeout: float, rate_factor: float) -> None:
        """New settings; a new mode or rate factor starts the realtime pacing again."""
        mode, rate_factor = str(mode).lower(), float(rate_factor)
        if (mode, rate_factor) != (self.mode, self.rate_factor):
            self._pacer.reset()
        self.mode, self.rate_factor = mode, rate_factor
        self.lockstep_timeout = float(lockstep_timeout)

    def wait(self, period: float, spin: Callable[[float], None], sim_time: float
             ) -> Problem | None:
        """Wait for the commands of the period of ``period`` [s sim] published at
        ``sim_time`` [s], spinning ``spin(timeout_sec)``; what went wrong, if anything."""
        if self.mode == "lockstep":
            timeout = self.lockstep_timeout
            if wait_for_answer(lambda: self.answer.answered, spin, timeout, self._clock):
                return None
            self.timeouts += 1
            return Problem("lockstep-timeout", f"lockstep: no wheel command within "
                           f"{timeout:g} s (wall) at sim time {sim_time:.3f} s; stepping on "
                           "with the held command")
        deadline, behind = self._pacer.next(period / self.rate_factor, self._clock())
        while (remaining := deadline - self._clock()) > 0.0:
            spin(remaining)
        return (Problem("realtime", "realtime: behind the wall clock; resynchronised")
                if behind else None)


_HOLDING = "holding the last valid command until it times out"


class DriverCommands:
    """The simulated driver's two command inputs, by the module's rules.

    Parameters
    ----------
    n_wheels, n_steering : int
        Command lengths.
    omega_max, steering_limit : float
        The joints' limits [rad/s, rad]: commands are saturated to them.
    command_timeout : float
        The hold of a wheel command [s of simulated time] (:class:`CommandHold`).
    watchdog_tag : int
        The tag of a watchdog stop.
    decode : callable
        ``decode(msg)`` -> ``(tag or None, values)``; raises a DomainError for a message
        it cannot read.
    clock : callable
        The simulated time [s] a wheel command arrives at.
    """

    def __init__(self, n_wheels: int, n_steering: int, omega_max: float,
                 steering_limit: float, command_timeout: float, watchdog_tag: int,
                 decode: Callable[[Any], tuple[int | None, Any]],
                 clock: Callable[[], float]) -> None:
        self.n_wheels, self.n_steering = n_wheels, n_steering
        self.omega_max, self.steering_limit = float(omega_max), float(steering_limit)
        self.answer = LockstepAnswer(watchdog_tag)
        self.hold = CommandHold(n_wheels, command_timeout)
        self._decode, self._clock = decode, clock
        self.steering = np.zeros(n_steering)
        self.rejected = 0
        self._applied = np.zeros(n_wheels)        # what the world holds (from zero)
        self._applied_steer = np.zeros(n_steering)

    def _refused(self, what: str, exc: DomainError, holding: str) -> Problem:
        self.rejected += 1
        return Problem(f"refused-{what}", f"{what} command refused: {exc}; {holding}")

    def wheels(self, msg: Any) -> Problem | None:
        """A wheel command message (now, by the clock); why it was not taken."""
        try:
            tag, values = self._decode(msg)
        except DomainError as exc:           # unreadable: refused, and so an answer
            self.answer.refused()
            return self._refused("wheel", exc, _HOLDING)
        if self.answer.offer(tag) is Offer.LATE:
            return Problem("late", f"wheel command for another period (stamp {tag} ns, "
                           f"now {self.answer.stamp} ns) ignored")
        try:
            cmd = command_vector(values, self.n_wheels, "wheel velocity command",
                                 self.omega_max)
        except DomainError as exc:           # the held command applies until it times out
            return self._refused("wheel", exc, _HOLDING)
        self.hold.take(cmd, self._clock())
        return None

    def steer(self, msg: Any) -> Problem | None:
        """A steering command message (the last valid one holds); why it was refused."""
        try:
            self.steering = command_vector(self._decode(msg)[1], self.n_steering,
                                           "steering command", self.steering_limit)
        except DomainError as exc:
            return self._refused("steering", exc, f"holding {self.steering.tolist()!r}")
        return None

    def counters(self, **more: int) -> dict[str, int]:
        """Valid ``wheel_commands`` taken, ``rejected`` commands and ``late`` ones (for
        another period), with the counters ``more`` of the caller."""
        return {**more, "wheel_commands": self.hold.count, "rejected": self.rejected,
                "late": self.answer.late}

    @property
    def applied(self) -> NDArray[np.float64]:
        """The wheel targets last handed to the world [rad/s] (copy)."""
        return self._applied.copy()

    def changes(self, now: float) -> tuple[NDArray[np.float64] | None,
                                           NDArray[np.float64] | None, str]:
        """What to hand to the world at ``now`` [s] (it re-validates and re-sends a target
        to pybullet: only on a change): the wheel and steering targets where they
        changed (None: unchanged), and why the wheels stop now
        (:meth:`CommandHold.at`; empty: they do not)."""
        omega, why = self.hold.at(now)
        wheels = steer = None
        if not np.array_equal(omega, self._applied):
            wheels = self._applied = np.array(omega, dtype=float)
        if not np.array_equal(self.steering, self._applied_steer):
            steer = self._applied_steer = np.array(self.steering, dtype=float)
        return wheels, steer, why


def run_summary(sim: float, wall: float, timeouts: int, rejected: int) -> str:
    """The line a run ends with: ``sim`` [s] simulated in ``wall`` [s], the lockstep
    timeouts and the rejected commands."""
    return (f"{sim:.2f} s simulated in {wall:.2f} s of wall time (real-time factor "
            f"{sim / max(wall, 1e-9):.1f}x), {timeouts} lockstep timeouts, {rejected} "
            "rejected commands")
