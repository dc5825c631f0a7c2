"""Inputs that a runaway publisher cannot turn into a backlog (docs/safety.md).

The EventsExecutor queues one event per message and subscription, without bound, and
runs them in arrival order: a publisher in a tight loop (measured: 20,000 /cmd_vel a
second) queued events faster than the controller's process could run them, so the
odometry and the wheel targets waited behind seconds of /cmd_vel (wheel commands fell
from 100 to 4-9 a second, gaps of 1.3-7 s) and the queue grew by 100 MB in 22 s
(docs/BENCHMARKS.md, "A runaway publisher against the controller").

* :class:`LatestIntake`: a command read once per period, not once per message.  Its
  subscription (KEEP_LAST, depth 1) is not the node's: no executor sees it, so a message
  costs no event and no callback; the period's work takes the newest message, and a
  flood overwrites the one slot in the middleware.
* :class:`CopyFilter`: the sensor streams stay event-driven (their messages are the
  periods), but an exact copy of an older recent message (a stuck relay repeating
  one) is dropped before any decoding, not taken for a stamp that went back, and a
  repeat of the newest is taken at most once per :data:`MIN_INTERVAL`.
"""

from __future__ import annotations

import functools
import time
from collections import OrderedDict
from collections.abc import Callable
from typing import Any

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.type_support import check_is_valid_msg_type

#: Messages a :class:`CopyFilter` remembers.
RECENT = 32
#: Shortest interval [s] between two takes of one repeated newest message.
MIN_INTERVAL = 0.005


class LatestIntake:
    """The newest message of ``topic`` since the last :meth:`take`, as bytes.

    A KEEP_LAST subscription of ``depth`` (1: the middleware keeps the newest message
    only) made on ``node`` but not registered with it, so no executor dispatches it:
    nothing runs per message.  ``callback(message)`` is what :meth:`poll` runs.
    ``reliable``: the QoS of the node's other subscriptions (it matches reliable
    publishers only; best effort would match both).
    """

    def __init__(self, node: Node, msg_type: Any, topic: str,
                 callback: Callable[[bytes], object] | None = None, depth: int = 1,
                 reliable: bool = True) -> None:
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                         reliability=ReliabilityPolicy.RELIABLE if reliable
                         else ReliabilityPolicy.BEST_EFFORT)
        self._type, self.topic, self._callback = msg_type, topic, callback
        check_is_valid_msg_type(msg_type)          # loads the type support
        with node.handle:
            self._sub: Any = _rclpy.Subscription(node.handle, msg_type, topic,
                                                 qos.get_c_qos_profile())
        #: Messages taken, and the older ones of each take that the newest replaced.
        self.taken = 0
        self.skipped = 0

    def take(self, max_age: float | None = None) -> bytes | None:
        """The newest message not taken yet (None: none since the last take, or the
        newest arrived more than ``max_age`` [s] of the system clock ago, when it is
        not news: a command nobody asked for during a pause).

        Takes every message the middleware holds (at most ``depth``), so none is
        left for the next period.
        """
        if self._sub is None:
            return None
        newest: Any = None
        n = 0
        while (got := self._sub.take_message(self._type, True)) is not None:
            newest, n = got, n + 1
        if newest is None:
            return None
        self.taken += 1
        self.skipped += n - 1
        raw, info = newest
        received = info.get("received_timestamp", 0) if isinstance(info, dict) else 0
        if max_age is not None and received > 0 and (
                time.time_ns() - received) * 1e-9 > max_age:
            return None
        return bytes(raw)

    def poll(self, max_age: float | None = None) -> bool:
        """The callback for the newest message :meth:`take` gives (``max_age`` [s]);
        whether there was one."""
        raw = self.take(max_age)
        if raw is not None and self._callback is not None:
            self._callback(raw)
        return raw is not None

    def destroy(self) -> None:
        """Destroy the subscription (:meth:`take` then returns None)."""
        if self._sub is not None:
            self._sub.destroy_when_not_in_use()
            self._sub = None


class CopyFilter:
    """Tells a repeated message (bytes) from news.

    * A copy of the newest message taken is news again once ``min_interval`` [s] of the
      steady clock has passed since it was taken: a paused simulator that repeats its
      last sample every period is still answered each period (docs/safety.md, a
      standing clock), a tight loop repeating it is thinned to one per interval.
    * A copy of an older one of the last ``recent`` messages (a stale message
      repeated) is never news; each copy keeps it among the recent ones, so a flood of
      it stays dropped however long it lasts.

    :meth:`news` costs a hash of the bytes and a look-up: a flood is dropped before any
    decoding.  ``copies`` counts the dropped messages.
    """

    def __init__(self, recent: int = RECENT, min_interval: float = MIN_INTERVAL) -> None:
        self._seen: OrderedDict[bytes, None] = OrderedDict()
        self._recent, self._min_interval = recent, min_interval
        self._newest: bytes | None = None
        self._newest_t = 0.0
        self.copies = 0

    def news(self, msg: Any) -> bool:
        """Whether ``msg`` is news (then remembered). A decoded message (not bytes) is
        always news."""
        if not isinstance(msg, bytes | bytearray | memoryview):
            return True
        key, now = bytes(msg), time.monotonic()
        if key == self._newest:
            if now - self._newest_t >= self._min_interval:
                self._newest_t = now
                return True
        elif key not in self._seen:
            self._seen[key] = None
            if len(self._seen) > self._recent:
                self._seen.popitem(last=False)
            self._newest, self._newest_t = key, now
            return True
        self._seen.move_to_end(key)
        self.copies += 1
        return False


def drop_copies(callback: Callable[[Any], object], recent: int = RECENT,
                min_interval: float = MIN_INTERVAL) -> Callable[[Any], None]:
    """``callback`` for the messages a :class:`CopyFilter` of its own calls news."""
    copies = CopyFilter(recent, min_interval)

    @functools.wraps(callback)
    def news_only(msg: Any) -> None:
        if copies.news(msg):
            callback(msg)

    return news_only
