"""A node's reading of a sensor topic woken by a doorbell while the topic is quiet, by
the hub's thread while copies flood it (docs/safety.md).

The process's shared reader of a topic (:mod:`slipctl.ros.shared_intake`) is the one
source of its messages: a flood of copies (a stuck relay: 20,000 a second) costs no
executor event and no callback per copy, and the news reaches each node once, in
arrival order, the command path first.  Woken by the hub's thread, though, every
message crosses two threads: the hub's, woken by the middleware, and the executor's,
woken by the hub, and a wake from another thread costs 0.1-0.2 ms here, on the path
from /odom to the wheel command (docs/BENCHMARKS.md, "The flood guard's doorbell").

So a :class:`GuardedSensor` gives its node, besides its tap of the shared reader, a
doorbell: a subscription of the node's own (KEEP_LAST 1, raw bytes never decoded)
whose executor event only says "a message came".  Its callback takes what the shared
reader holds and hands it to the taps on its executor at once
(:meth:`~slipctl.ros.shared_intake.SensorHub.catch_up`): one wake, the executor's.
Once a doorbell has rung, the hub's thread stops waiting on that reader.  While copies
flood the topic (:data:`~slipctl.ros.shared_intake.FLOOD_COPIES` within
:data:`~slipctl.ros.shared_intake.FLOOD_WINDOW`) each doorbell is destroyed at its next
ring (an event per copy is what the shared reader avoids) and the hub's thread waits on
the reader again; once no copy came for :data:`~slipctl.ros.shared_intake.QUIET`, the
next delivery makes the doorbell again, and its first ring hands the waking back.  The
messages are the shared reader's throughout: none lost or doubled by a switch.  Each
engagement is counted (``engaged``) and shown on /diagnostics while it lasts.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.node import Node

from slipctl.ros.shared_intake import SensorHub, SensorTap, SharedReader


class GuardedSensor:
    """``callback(raw)`` in ``node``'s executor for each message of ``topic`` that is
    news (module docstring); ``subscribe(ring)`` makes the doorbell (returns it),
    ``unsubscribe(bell)`` destroys it."""

    def __init__(self, node: Node, msg_type: Any, topic: str,
                 callback: Callable[[bytes], None], depth: int, later: bool,
                 subscribe: Callable[[Callable[[Any], None]], Any],
                 unsubscribe: Callable[[Any], object]) -> None:
        self.node, self.callback = node, callback
        self._subscribe, self._unsubscribe = subscribe, unsubscribe
        self.hub = SensorHub.of(node.context)
        self.tap: SensorTap = self.hub.tap(node, msg_type, topic, self._deliver, depth,
                                           later)
        self.reader: SharedReader = self.tap.reader
        #: doorbells destroyed for a flood
        self.engaged = 0
        self.bell: Any = None
        self._ring_bell()

    @property
    def guarded(self) -> bool:
        """Whether the guard is engaged (the hub's thread wakes the node)."""
        return self.bell is None

    # ------------------------------------------------------------------- the paths
    def _ring_bell(self) -> None:
        self.bell = self._subscribe(self._ring)
        self.reader.bells += 1

    def _ring(self, _raw: Any) -> None:
        """The doorbell: the shared reader's messages to the taps on this executor."""
        reader = self.reader
        if self.bell is None:                  # a late event of a destroyed doorbell
            return
        if not reader.flooding and not reader.rung:
            reader.rung = True
            self.hub.wake()                    # its thread lets go of the reader
        self.hub.catch_up(self.node.executor)
        if reader.flooding and self.bell is not None:   # (a callback may have ended it)
            self.engaged += 1
            self._drop_bell()

    def _deliver(self, raw: bytes) -> None:
        """The tap's delivery (in the node's executor thread)."""
        self.callback(raw)
        if self.bell is None and not self.reader.flooding and self.tap.live:
            self._ring_bell()                  # quiet again: wake by doorbell

    def _drop_bell(self) -> None:
        bell, self.bell = self.bell, None
        self.reader.bells -= 1
        if self.reader.bells <= 0:
            self.reader.rung = False
            self.hub.wake()                    # its thread waits on the reader again
        self._unsubscribe(bell)

    def destroy(self) -> None:
        """The doorbell and the tap ended (idempotent)."""
        if self.bell is not None:
            self._drop_bell()
        self.tap.destroy()
