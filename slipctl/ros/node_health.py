"""What a managed node says on ``/diagnostics`` (issue 28 item 2): :class:`NodeHealth`.

The glue between a :class:`~slipctl.ros.managed.ManagedNode` and its
:class:`~slipctl.core.health.HealthBoard` (published by
:class:`~slipctl.ros.diagnostics.DiagnosticsPublisher`), so that the nodes' own code
reports nothing by hand.  Every status is ``"NODE: concern"``:

* ``input TOPIC``: the freshness of each subscription configure made
  (:func:`slipctl.core.health.freshness` against the node's ``input_timeout``, on the
  clock rules of :class:`slipctl.ros.freshness.Freshness`); an input the node does not
  stop on (:data:`OPTIONAL`) is WARN when missing, not ERROR.
* ``problems``: the inputs refused and the outputs not made in the last period, from
  the node's :class:`~slipctl.ros.logs.ProblemLog` (counted there, logged throttled).
* ``stop reasons`` (the mux): the stop in force, from its
  :class:`~slipctl.ros.logs.StopLog`.
* ``rover``: the rover in force and where it came from; a change a WARN for
  :data:`CHANGE_WARN` seconds (:mod:`slipctl.ros.rover_source`).
* ``clock``: the clock source (system, or simulated ``/clock`` and whether it moves).
* any core object the node holds with a ``health_statuses()`` method (the mux's
  command path: saturation) and the node's own ``health_statuses()`` (the slip
  estimator: the estimate's trust, torque): ``(concern, level, message, values)``.

A status is set when its level changes (published at once) and otherwise once a
period (its message may carry a number that changes every time: an age), so the
board publishes once a second and at once on a change, never at the tick rate.
Values are text (:func:`slipctl.core.health.value_text`): a non-finite number is
``not finite``, never a number.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np
from rclpy.node import Node

from slipctl.core.control.slip_rules import SlipStatus
from slipctl.core.health import HealthBoard, Level, freshness
from slipctl.core.inputs.joints import JointHistory
from slipctl.core.rover.driven import DrivenRover
from slipctl.ros import topics
from slipctl.ros.freshness import Freshness
from slipctl.ros.logs import ros_seconds
from slipctl.ros.timeouts import INPUT_TIMEOUT

#: A status one node reports: (concern, level, message, values).
Report = tuple[str, Level, str, dict[str, Any]]

#: Inputs a node runs without (a stale one is WARN): node -> topics.  The mux reads
#: /cmd_vel for a standstill only and the slip only under SLIP_FF (then it stops on
#: it: ``stop reasons`` says so).
OPTIONAL = {"wheel_command_mux": frozenset({topics.CMD_VEL, topics.SLIP, topics.CLOCK}),
            "inverse_kinematics": frozenset({topics.SLIP_ANGLE})}

#: [s] a change of the rover in force stays a WARN.
CHANGE_WARN = 30.0


class NodeHealth:
    """The concerns of ``node`` (see the module docstring) on ``board``."""

    def __init__(self, node: Node, board: HealthBoard) -> None:
        self._node, self.board = node, board
        self.sim_time = bool(node.get_parameter("use_sim_time").value)
        self.inputs: dict[str, Freshness] = {}
        self.problem_logs: list[Any] = []           # the node's ProblemLogs
        self.stop_log: Any = None                   # the mux's StopLog
        self.sent: dict[str, int] = {}              # publications per topic, this period
        self.rover: tuple[str, str] | None = None   # (name, source)
        self._rover_changed: tuple[float, str] | None = None
        self._levels: dict[str, Level] = {}
        self._last_full = -float("inf")
        self._problems_seen = 0
        self._problems_period = 0                   # the count at the last full refresh
        self._clock_seen: tuple[float, float] | None = None   # (steady, ROS) [s]

    # ------------------------------------------------------------ what is tracked
    def track(self, topic: str, callback: Callable[[Any], None],
              gate: Callable[[], bool]) -> Callable[[Any], None]:
        """``callback`` with the arrival of ``topic`` marked (always) and run only while
        ``gate()`` (the node active)."""
        fresh = self.inputs.setdefault(topic, Freshness(self._node, self.sim_time))

        def take(msg: Any) -> None:
            fresh.mark()
            if gate():
                callback(msg)
        return take

    def count(self, publisher: Any) -> Any:
        """``publisher`` with its publications counted per period."""
        topic, publish = publisher.topic_name, publisher.publish
        self.sent.setdefault(topic, 0)

        def counted(msg: Any) -> None:
            self.sent[topic] += 1
            publish(msg)
        publisher.publish = counted
        return publisher

    def forget(self) -> None:
        """Configure's entities are gone (cleanup, a refused configure): their statuses
        too, but the lifecycle's."""
        self.inputs.clear()
        self.problem_logs.clear()
        self.stop_log = None
        self.sent.clear()
        self.rover = None
        keep = f"{self.board.node}: lifecycle"
        self.board.retain(lambda name: name == keep)
        self._levels = {k: v for k, v in self._levels.items() if k == "lifecycle"}

    def rover_changed(self, old: str, new: str, source: str) -> None:
        """The rover in force changed from ``old`` to ``new`` (a WARN for a while)."""
        self.rover = (new, source)
        self._rover_changed = (time.monotonic(), old)
        self._levels.pop("rover", None)                   # set at the next refresh

    # ------------------------------------------------------------------ the refresh
    def _put(self, concern: str, level: Level, message: str, full: bool,
             **values: Any) -> None:
        if full or self._levels.get(concern) is not level:
            self._levels[concern] = level
            self.board.set(concern, level, message, **values)

    def refresh(self, sources: Iterable[Any]) -> None:
        """Set every concern (a level change at once, the rest once a period);
        ``sources``: the objects whose ``health_statuses()`` are asked."""
        now = time.monotonic()
        full = now - self._last_full >= self.board.period - 1e-3
        if full:
            self._last_full = now
        self._inputs(full)
        self._problems(full)
        self._stops(full)
        self._rover(now, full)
        self._clock(now, full)
        if full:                           # the sources' shares are over one period
            for source in sources:
                for concern, level, message, values in source.health_statuses():
                    self._put(concern, level, message, full, **values)
            self.sent = dict.fromkeys(self.sent, 0)
            self._problems_period = self._problems_seen

    def _inputs(self, full: bool) -> None:
        node = self._node
        timeout = (float(node.get_parameter("input_timeout").value)
                   if node.has_parameter("input_timeout") else INPUT_TIMEOUT)
        optional = OPTIONAL.get(node.get_name(), frozenset())
        for topic, fresh in self.inputs.items():
            arrival = fresh.arrival()
            stale = fresh.stale(timeout)
            age = arrival.ros if self.sim_time else arrival.steady
            level, message = freshness(topic, age, timeout)
            if stale and level is Level.OK:           # the clock rules judge, not the age
                level, message = Level.ERROR, f"{topic}: {stale}; check its publisher"
            if level is Level.ERROR and topic in optional:
                level = Level.WARN
                message += " (this node runs on without it)"
            self._put(f"input {topic}", level, message, full, age_s=age if age is not None
                      else "none yet", timeout_s=timeout)

    def problems_in_period(self) -> int:
        """Warnings and errors of the node's logs since the last full refresh."""
        return sum(log.problems for log in self.problem_logs) - self._problems_period

    def _problems(self, full: bool) -> None:
        total = sum(log.problems for log in self.problem_logs)
        if not full and total == self._problems_seen:
            return
        new, self._problems_seen = total - self._problems_seen, total
        latest = [log.latest for log in self.problem_logs if log.latest is not None]
        if new <= 0:
            self._put("problems", Level.OK, "no input refused, every output made", full)
        else:
            self._put("problems", Level.WARN, f"{new} inputs refused or outputs not made "
                      f"since the last report, the latest: {latest[-1] if latest else '?'}; "
                      "the node's log has them all", full, count=new)

    def _stops(self, full: bool) -> None:
        log = self.stop_log
        if log is None:
            return
        if not log.stopped:
            self._put("stop reasons", Level.OK, "commanding", full)
        elif log.why is None:
            self._put("stop reasons", Level.WARN, "wheels at zero: no wheel targets yet "
                      "(is the inverse kinematics running?)", full)
        elif log.commanded:
            self._put("stop reasons", Level.WARN, f"wheels stopped: {log.why} (commanded: "
                      "release the e-stop or command a speed to drive)", full)
        else:
            self._put("stop reasons", Level.ERROR, f"wheels stopped: {log.why}; see this "
                      "node's input statuses", full)

    def _rover(self, now: float, full: bool) -> None:
        if self.rover is None:
            return
        name, source = self.rover
        changed = self._rover_changed
        if changed is not None and now - changed[0] < CHANGE_WARN:
            self._put("rover", Level.WARN, f"rover changed from {changed[1]} to {name} "
                      f"({source}) {now - changed[0]:.0f} s ago: check that it is this "
                      "robot's", full, rover=name, source=source, previous=changed[1])
        else:
            self._put("rover", Level.OK, f"{name} ({source})", full, rover=name,
                      source=source)

    def _clock(self, now: float, full: bool) -> None:
        if not self.sim_time:
            self._put("clock", Level.OK, "system clock (timeouts on the steady clock)",
                      full, use_sim_time=False)
            return
        ros = ros_seconds(self._node)
        seen = self._clock_seen
        if seen is None or ros != seen[1]:
            self._clock_seen = seen = (now, ros)
        paused = now - seen[0]
        if ros <= 0.0:
            level, text = Level.WARN, ("simulated clock: no /clock yet; start the "
                                       "simulator (or set use_sim_time false)")
        elif paused > 1.0:
            level, text = Level.WARN, (f"simulated clock: paused for {paused:.0f} s; is "
                                       "the simulator running?")
        else:
            level, text = Level.OK, "simulated clock (/clock) running"
        self._put("clock", level, text, full, use_sim_time=True, ros_time_s=ros)


def estimator_statuses(health: NodeHealth, rover: DrivenRover, joints: JointHistory,
                       slip_topic: str, rules: SlipStatus | None = None) -> list[Report]:
    """The slip estimator's own concerns, once a period: the estimate's trust (the share
    of the period's estimates among estimates and samples that gave none, with the
    latest reason), the wheels' torque against their effort limits (the driver's
    joint efforts, the newest sample) and, with ``rules``, the offline rules' verdict
    on the estimates and the clock offset
    (:class:`slipctl.core.control.slip_rules.SlipStatus`)."""
    made = health.sent.get(slip_topic, 0)
    excluded = health.problems_in_period()
    latest = next((log.latest for log in reversed(health.problem_logs)
                   if log.latest is not None), None)
    share = made / (made + excluded) if made + excluded else float("nan")
    values = {"estimates": made, "excluded": excluded, "share": share}
    if made == 0:
        trust = (Level.WARN, "no slip estimate in the last period: "
                 + (f"{latest}" if latest else "no odometry and joint samples") +
                 "; the mux's SLIP_FF stops without it")
    elif share < 0.9:
        trust = (Level.WARN, f"{100.0 * share:.0f} % of the samples gave an estimate, the "
                 f"latest reason: {latest}; check the joint names and the stamps")
    else:
        trust = (Level.OK, "estimating")
    efforts = np.abs(np.asarray(joints.pick(rover.wheel_joints, "effort").values, dtype=float))
    limits = np.asarray(rover.effort_limits or (math.inf,) * rover.n_wheels, dtype=float)
    if not np.any(np.isfinite(efforts)):
        torque = (Level.OK, "wheel torque: the driver sends no joint efforts", math.nan)
    else:
        use = float(np.nanmax(np.where(np.isfinite(limits), efforts / limits, 0.0)))
        torque = ((Level.WARN, f"wheel torque at {100.0 * use:.0f} % of its effort limit: "
                   "the wheels may stall; command less or lighten the load", use)
                  if use >= 0.99 else (Level.OK, "wheel torque within its limit", use))
    out: list[Report] = [("slip estimate", *trust, values),
                         ("saturation torque", torque[0], torque[1],
                          {"share_of_limit": torque[2]})]
    if rules is not None:
        out.append(("slip trust", *rules.level(), rules.to_dict()))
    return out
