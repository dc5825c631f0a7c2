"""Throttled logging per kind of problem, and the clocks a node judges inputs on.

rclpy's ``throttle_duration_sec`` throttles per call site, so one helper that logs
every dropped message would let the first problem hide all others for the throttle
period.  :class:`ProblemLog` throttles per kind of problem (the caller's key and the
text with its numbers blanked out, so "quaternion ... length 1e+300" and "stamp ...
ahead of the clock" are two kinds) and says how many were suppressed, so nothing is
dropped without a word.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable

from rclpy.node import Node

from slipctl.core.errors import Problem

#: Seconds between two log lines of the same kind of problem.
THROTTLE = 2.0
_NUMBERS = re.compile(r"[-+]?(?:\d[\d.]*(?:e[-+]?\d+)?|nan|inf)")


class ProblemLog:
    """Per-key throttled warnings and errors of one node, with suppressed counts.

    Parameters
    ----------
    node : the node whose logger is used.
    period : seconds between two lines of the same key (steady clock).
    clock : the steady clock [s] (tests may pass their own).
    """

    def __init__(self, node: Node, period: float = THROTTLE,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self._logger = node.get_logger()
        self._period = period
        self._clock = clock
        self._last: dict[str, float] = {}
        self._held: dict[str, int] = {}
        self.counts: dict[str, int] = {}
        #: warnings and errors (logged or held), and the latest one's text: the node's
        #: ``problems`` on /diagnostics (slipctl.ros.node_health)
        self.problems: int = 0
        self.latest: str | None = None
        health = getattr(node, "health", None)       # a managed node's /diagnostics
        if health is not None:
            health.problem_logs.append(self)

    def _due(self, key: str, text: str) -> str | None:
        """The line to log for ``key`` now, or None while throttled.

        (Each severity logs from its own line below: rclpy refuses one call site
        that logs at two severities.)
        """
        key = f"{key}|{_NUMBERS.sub('#', text)[:120]}"
        self.counts[key] = self.counts.get(key, 0) + 1
        now = self._clock()
        last = self._last.get(key)
        if last is not None and now - last < self._period:
            self._held[key] = self._held.get(key, 0) + 1
            return None
        held = self._held.pop(key, 0)
        self._last[key] = now
        return text + (f" ({held} more like this in the last {now - last:.1f} s)"
                       if held and last is not None else "")

    def warn(self, key: str, text: str) -> bool:
        """Log a warning of kind ``key`` unless one was logged within the period."""
        self.problems, self.latest = self.problems + 1, text
        line = self._due(key, text)
        if line is not None:
            self._logger.warning(line)
        return line is not None

    def error(self, key: str, text: str) -> bool:
        """Log an error of kind ``key`` unless one was logged within the period."""
        self.problems, self.latest = self.problems + 1, text
        line = self._due(key, text)
        if line is not None:
            self._logger.error(line)
        return line is not None

    def info(self, key: str, text: str) -> bool:
        """Log an info line of kind ``key`` unless one was logged within the period."""
        line = self._due(key, text)
        if line is not None:
            self._logger.info(line)
        return line is not None


    def report(self, problem: Problem | None) -> bool:
        """Log a core object's :class:`~slipctl.core.errors.Problem` at its level
        (None: nothing); whether a line was logged."""
        if problem is None:
            return False
        log = {"info": self.info, "warn": self.warn, "error": self.error}[problem.level]
        return log(problem.key, problem.text)


class StopLog:
    """The wheel command mux's stop lines: the first stop after motion logged at once
    (information when commanded, a warning when a fault), the stops that hold the wheels
    at zero afterwards throttled per kind (numbers blanked) every ``period`` [s]."""

    def __init__(self, node: Node, period: float = 10.0) -> None:
        self._logger = node.get_logger()
        self._held = ProblemLog(node, period=period)
        self.stopped = True
        self.why: str | None = None                  # the stop in force (None: none yet)
        self.commanded = False
        health = getattr(node, "health", None)       # a managed node's /diagnostics
        if health is not None:
            health.stop_log = self

    def stop(self, why: str, commanded: bool) -> None:
        """The wheels were stopped for ``why`` (``commanded``: an e-stop, a standstill)."""
        self.why, self.commanded = why, commanded
        if not self.stopped:
            # one call site per severity: rclpy refuses to change a call site's severity
            if commanded:
                self._logger.info(f"wheels stopped: {why}")
            else:
                self._logger.warning(f"wheels stopped: {why}")
        else:
            self._held.info(re.sub(r"[-+\d.]+", "#", why), f"wheels held at zero: {why}")
        self.stopped = True


def ros_seconds(node: Node) -> float:
    """The node's ROS clock [s] (simulation time under ``use_sim_time``).

    Read from the clock's handle, as ``Clock.now`` does, without building the
    ``Time`` object (the nodes read the clock a dozen times a period).
    """
    handle = node.get_clock().handle
    with handle:
        return handle.get_now().nanoseconds * 1e-9
