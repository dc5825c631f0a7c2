"""A node's :class:`~slipctl.core.health.HealthBoard` on ``/diagnostics``.

``diagnostic_msgs/DiagnosticArray`` on the absolute topic ``/diagnostics`` (where
diagnostic_updater publishes, rqt_robot_monitor and Foxglove's Diagnostics panel
look), from a steady-clock timer every ``tick`` [s]: the board says when (once a
second, at once on a change).  The statuses' ``hardware_id`` is the rover's name.
The publisher keeps the last 10 (KEEP_LAST): a subscriber that stops reading never
holds up the node.  ``refresh`` (optional) is called before each tick, for statuses
that are facts of the moment (a node's lifecycle state) rather than events.  A node on
the controller's in-process bus ticks right after the next wheel command instead
(:meth:`slipctl.ros.inprocess.InProcessBus.after_command`: a tick took 0.13-0.8 ms and
fell into one command path in ten), or at the next timer's turn when no command came.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from slipctl.core.health import HealthBoard, Status

#: The standard topic.
DIAGNOSTICS = "/diagnostics"


def status_message(status: Status, hardware_id: str = "") -> DiagnosticStatus:
    """One status as ``diagnostic_msgs/DiagnosticStatus``."""
    msg = DiagnosticStatus()
    msg.level = bytes([int(status.level)])
    msg.name = status.name
    msg.message = status.message
    msg.hardware_id = hardware_id
    msg.values = [KeyValue(key=k, value=v) for k, v in status.values]
    return msg


class DiagnosticsPublisher:
    """Publishes ``board`` (default: a new one named after ``node``) on /diagnostics."""

    def __init__(self, node: Node, board: HealthBoard | None = None, tick: float = 0.1,
                 hardware_id: str = "", refresh: Callable[[], None] | None = None) -> None:
        self.board = board if board is not None else HealthBoard(node.get_name())
        self.hardware_id = hardware_id
        self._node = node
        self._refresh = refresh
        self._pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)
        self._last = time.monotonic()
        self._due = False                         # a tick waits for the next command
        self._queued = False                      # ... queued on the bus (once at most)
        node.create_timer(tick, self._on_tick, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _on_tick(self) -> None:
        if self._due:                             # no command for a whole turn: now
            self._tick()
            return
        bus = getattr(self._node, "bus", None)
        if bus is not None and (self._queued or bus.after_command(self._deferred)):
            self._queued = self._due = True
            return
        self._tick()                              # no bus (or one without commands)

    def _deferred(self) -> None:
        self._queued = False
        if self._due:
            self._tick()

    def _tick(self) -> None:
        self._due = False
        if self._refresh is not None:
            self._refresh()
        now = time.monotonic()
        due = self.board.tick(now - self._last)
        self._last = now
        if due is None:
            return
        msg = DiagnosticArray()
        msg.header.stamp = self._node.get_clock().now().to_msg()
        msg.status = [status_message(s, self.hardware_id) for s in due]
        self._pub.publish(msg)
