"""The in-process shortcut between the nodes of one process (as rclcpp's intra-process
communication, for the raw messages these nodes publish and read).

The ``controller`` runs its nodes in one process, on one executor.  Through DDS alone
each hop of the command path (/odom -> compensator -> /cmd_vel_compensated -> IK ->
wheel_targets -> mux -> wheel command) is a delivery and a turn in the executor's
queue, behind whatever else arrived in the period (the estimator's work most of all:
docs/BENCHMARKS.md, "Controller graph latency").  With an :class:`InProcessBus`:

* A message a node publishes as bytes is handed to the raw subscriptions of the other
  nodes on the bus at once, inside the publishing callback, and then published on the
  standard topic, for outside observers, recorders and a split deployment.
* Each such reader's own DDS copy of a message handed to it is recognised (the same
  bytes, counted per reader) and skipped: every reader takes every message once.
* A publisher may hand its message as values (:class:`Handed`, :func:`handed`): the
  readers that take values (``values=True``: the mux's wheel targets) get them first,
  with nothing encoded or decoded in between; then the bytes are made, handed to the
  other readers and published (the values' readers expect their copies too).
* The deliveries of the ``later`` nodes (the estimators) wait, in their order, until
  every other reader of the topic on the bus has taken the same message (for /odom:
  the compensator, whose callback runs the command path to the wheel command, and the
  IK), then run at once; or after :data:`TURNS` turns through the executor's queue
  (``create_task``: a reader whose copy was lost; a turn is behind the events queued
  then in the EventsExecutor, at once in the SingleThreadedExecutor, which runs its
  tasks first).  The wheel command of the period leaves first, the estimate follows
  (whichever of a message's copies the executor takes first).

The garbage collector's young passes run right after the wheel command leaves, not
inside a command path (``collect_after``, :func:`collect_young`: a pass over the young
objects took 0.1-0.2 ms here and fell into the command path of one period in ten), and
so do the nodes' diagnostics ticks (:meth:`InProcessBus.after_command`).

Only when a node sees a message changes: the same messages, once each, in the same
order.  A node alone in its process, or built outside :meth:`InProcessBus.joining`,
has no bus and works as before.  The bus is for nodes spun by one executor in one
thread (the deliveries are plain calls).  A reader joins only with a raw, reliable
subscription (a best-effort one may miss the copies it would expect: it stays with
DDS); a publisher hands over only bytes, and only while it publishes (a lifecycle
publisher of an inactive node hands nothing over); an inactive reader's callback drops
a message as it drops its DDS copy (:mod:`slipctl.ros.managed`).  Messages from
outside the process (/odom, /joint_states) still come through DDS, one copy per reader:
a copy taken on another reader's behalf could reach a reader out of order when their
histories differ in depth and one overflowed.
"""

from __future__ import annotations

import contextlib
import gc
import os
import time
from collections import OrderedDict, deque
from collections.abc import Callable, Collection, Iterator
from typing import Any

from rclpy.qos import QoSProfile, ReliabilityPolicy

#: Messages handed to one reader whose DDS copies it still expects.  A reliable
#: reader's copy is lost only when its history (KEEP_LAST, 10 deep for the topics
#: handed over here) overflows, so an expectation older than this many is one whose
#: copy was lost.
EXPECTED = 128

#: The turns through the executor's queue a later node's delivery waits at most for the
#: other readers of its topic (a turn, not a time: a task waiting for a time would run
#: again and again, ahead of the events it waits for, in an executor that runs its
#: tasks first).
TURNS = 3
#: Messages each reader remembers having taken (for the deliveries that wait on it).
TOOK = 8

#: The environment variable that turns the controller's bus off (``off``).
SWITCH = "SLIPCTL_INPROCESS"

_joining: list[InProcessBus] = []


#: The least time between two full collector passes run after a command [s]
#: (:func:`collect_young`).
FULL_EVERY = 30.0


def collect_young(early: float = 0.5, full: bool = False) -> int | None:
    """The collector's young pass that would come next, run now when it is due or near
    (``early``: the share of generation 0's threshold counted: at half, no automatic
    pass falls inside the next command path, whose allocations are far fewer):
    generation 1 when its count passed its threshold, else generation 0; generation 2
    (the full pass) only with ``full`` and its own count past its threshold.  Returns
    the generation collected (None: none).  These passes keep the automatic collector
    from ever running, so the full pass, which frees the cycles that reached the old
    generation, is the caller's to allow (:class:`InProcessBus`: at most once every
    :data:`FULL_EVERY` seconds; the heap built at start-up is frozen,
    :func:`slipctl.ros.entry.settled_heap`, so it walks only what was made since; one
    run before the freeze, while the later nodes were still being imported, took
    74 ms).  The automatic collector stays on."""
    counts, limits = gc.get_count(), gc.get_threshold()
    if not gc.isenabled() or limits[0] == 0 or counts[0] < early * limits[0]:
        return None
    generation = 1 if counts[1] >= limits[1] else 0
    if generation == 1 and full and counts[2] >= limits[2]:
        generation = 2
    gc.collect(generation)
    return generation


def joined() -> InProcessBus | None:
    """The bus of the nodes being built now (:meth:`InProcessBus.joining`), or None."""
    return _joining[-1] if _joining else None


def shared_qos(qos: Any) -> bool:
    """Whether a subscription of ``qos`` (a depth or a QoSProfile) may join a bus:
    reliable (a best-effort reader may miss the DDS copies it would be expecting)."""
    return not isinstance(qos, QoSProfile) or qos.reliability == ReliabilityPolicy.RELIABLE


class Reader:
    """One raw subscription on the bus: ``callback`` (the node's, gate included) and
    the copies it expects."""

    __slots__ = ("_bus", "callback", "expected", "later", "msg_type", "node", "took",
                 "topic", "values")

    def __init__(self, bus: InProcessBus, node: str, msg_type: Any,
                 callback: Callable[[Any], object], later: bool,
                 values: bool = False) -> None:
        self._bus, self.node, self.msg_type = bus, node, msg_type
        self.callback, self.later, self.values = callback, later, values
        self.topic = ""
        self.expected: OrderedDict[bytes, int] = OrderedDict()
        self.took: deque[bytes] = deque(maxlen=TOOK)

    def expect(self, msg: bytes) -> None:
        """``msg`` was handed over: its DDS copy is to be skipped."""
        self.expected[msg] = self.expected.get(msg, 0) + 1
        self.expected.move_to_end(msg)
        if len(self.expected) > EXPECTED:
            self.expected.popitem(last=False)

    def on_dds(self, msg: Any) -> None:
        """The subscription's callback for rclpy: a DDS delivery."""
        self._bus.arrived(self, msg)


class Handed:
    """A message handed over as ``values`` (what the readers that take values get: the
    decoded form of its bytes), with ``encode()`` its bytes (made after those readers
    ran: for the other readers and the topic)."""

    __slots__ = ("encode", "values")

    def __init__(self, values: Any, encode: Callable[[], bytes]) -> None:
        self.values, self.encode = values, encode


def handed(publisher: Any, values: Any, encode: Callable[[], bytes]) -> Any:
    """What to give ``publisher.publish``: a :class:`Handed` when the publisher is on a
    bus (:meth:`InProcessBus.share`), else the bytes ``encode()`` (a node alone)."""
    return Handed(values, encode) if getattr(publisher, "hands_values", False) else encode()


class _Held:
    """A later node's delivery waiting for the other readers of its topic."""

    __slots__ = ("done", "msg", "reader", "turns", "waiting")

    def __init__(self, reader: Reader, msg: bytes, waiting: list[Reader]) -> None:
        self.reader, self.msg, self.waiting = reader, msg, waiting
        self.turns, self.done = 0, False


class InProcessBus:
    """The shortcut between the nodes built in :meth:`joining` (module docstring).

    ``later``: names of the nodes whose inputs wait for the command path;
    ``collect_after``: the topics (the wheel command) after whose publication the
    collector's young pass runs when due (:func:`collect_young`).
    :attr:`executor` (set by :func:`slipctl.ros.entry.run_nodes`): where their
    deliveries are queued (None: they run after the others, at once).
    """

    def __init__(self, later: Collection[str] = (), collect_after: Collection[str] = ()
                 ) -> None:
        self.later = frozenset(later)
        self.executor: Any = None
        self.collect_after = frozenset(collect_after)
        self._after: list[Callable[[], object]] = []
        self._full_at = time.monotonic()       # the last full pass [s, steady]
        self._topics: dict[str, list[Reader]] = {}
        self._failure: BaseException | None = None
        self._held: deque[_Held] = deque()
        #: Deliveries handed over in process, and DDS copies skipped as already taken.
        self.handed = 0
        self.skipped = 0

    @classmethod
    def for_controller(cls, later: Collection[str], collect_after: Collection[str] = ()
                       ) -> InProcessBus | None:
        """A bus for the controller's nodes, or None when :data:`SWITCH` says ``off``."""
        return (None if os.environ.get(SWITCH, "").lower() == "off"
                else cls(later, collect_after))

    @contextlib.contextmanager
    def joining(self) -> Iterator[InProcessBus]:
        """The managed nodes built in the body join this bus."""
        _joining.append(self)
        try:
            yield self
        finally:
            _joining.remove(self)

    # ------------------------------------------------------------- readers
    def reader(self, node: str, msg_type: Any, callback: Callable[[Any], object],
               values: bool = False) -> Reader:
        """A reader for ``node``'s raw subscription of ``msg_type`` running ``callback``
        (``values``: on a :class:`Handed` message's values, not its bytes; a later node
        gets bytes): give rclpy its :meth:`Reader.on_dds`, then :meth:`attach` it."""
        return Reader(self, node, msg_type, callback, node in self.later,
                      values and node not in self.later)

    def attach(self, reader: Reader, topic: str) -> None:
        """``reader`` reads ``topic`` (the subscription's resolved name)."""
        reader.topic = topic
        self._topics.setdefault(topic, []).append(reader)

    def detach(self, reader: Reader) -> None:
        """``reader``'s subscription is gone."""
        readers = self._topics.get(reader.topic, [])
        if reader in readers:
            readers.remove(reader)
        self._held = deque(item for item in self._held if item.reader is not reader)
        for item in self._held:                # released by the next delivery or turn
            if reader in item.waiting:
                item.waiting.remove(reader)

    def readers(self, topic: str) -> list[Reader]:
        """The readers of ``topic`` on the bus (in the order they joined)."""
        return list(self._topics.get(topic, ()))

    # ------------------------------------------------------------- publishers
    def share(self, publisher: Any) -> Any:
        """``publisher`` with what it publishes as bytes handed to the readers of its
        topic first, then published (the readers of later nodes queued after)."""
        topic, msg_type, publish = publisher.topic_name, publisher.msg_type, publisher.publish

        def shared(msg: Any) -> None:
            readers = self._topics.get(topic)
            if (not readers or not isinstance(msg, bytes | Handed)
                    or not getattr(publisher, "is_activated", True)):
                publish(msg.encode() if isinstance(msg, Handed) else msg)   # an inactive
                return                                      # one warns and drops it
            first: list[Reader] = []
            if isinstance(msg, Handed):
                first = [r for r in readers if r.values and r.msg_type is msg_type]
                try:
                    for r in first:
                        self.handed += 1
                        r.callback(msg.values)
                finally:
                    msg = msg.encode()
                    for r in first:
                        r.expect(msg)
                        r.took.append(msg)
            later: list[Reader] = []
            try:
                later = self._hand([r for r in readers if r not in first], msg_type, msg)
            finally:
                publish(msg)
            self._queue(later, msg)

        publisher.publish = shared
        publisher.hands_values = True
        if topic in self.collect_after:

            def then_collect(msg: Any) -> None:
                shared(msg)
                after, self._after = self._after, []
                for work in after:
                    work()
                now = time.monotonic()
                if collect_young(full=now - self._full_at >= FULL_EVERY) == 2:
                    self._full_at = now
            publisher.publish = then_collect
        return publisher

    def after_command(self, work: Callable[[], object]) -> bool:
        """Run ``work`` once, right after the next publication on a ``collect_after``
        topic (the wheel command: housekeeping out of the command path); False (nothing
        queued) when the bus has no such topic."""
        if not self.collect_after:
            return False
        self._after.append(work)
        return True

    # ------------------------------------------------------------- deliveries
    def arrived(self, reader: Reader, msg: Any) -> None:
        """A DDS copy for ``reader``: skipped if it was handed over already, queued for
        a later node, else taken now."""
        self.raise_failure()
        count = reader.expected.get(msg) if isinstance(msg, bytes) else None
        if count is not None:
            if count > 1:
                reader.expected[msg] = count - 1
            else:
                del reader.expected[msg]
            self.skipped += 1
        elif reader.later and self.executor is not None and isinstance(msg, bytes):
            self._hold(reader, msg)
        else:
            reader.callback(msg)
            if isinstance(msg, bytes) and not reader.later:
                self._took(reader, msg)

    def _hold(self, reader: Reader, msg: bytes) -> None:
        """A later node's delivery: held until the other readers of the topic took it."""
        waiting = [r for r in self._topics.get(reader.topic, ()) if not r.later
                   and r.msg_type is reader.msg_type and msg not in r.took]
        item = _Held(reader, msg, waiting)
        self._held.append(item)
        while len(self._held) > EXPECTED:              # copies lost: the oldest goes on
            self._held[0].waiting.clear()
            self._release()
        self._release()
        if not item.done:
            self.executor.create_task(self._expire, item)

    def _took(self, reader: Reader, msg: bytes) -> None:
        """``reader`` (not later) took ``msg``: the held deliveries waiting for it go on."""
        reader.took.append(msg)
        if self._held:
            for item in self._held:
                if reader in item.waiting and item.msg == msg:
                    item.waiting.remove(reader)
            self._release()

    def _release(self) -> None:
        """Run the held deliveries, oldest first, up to the first that still waits."""
        while self._held and not self._held[0].waiting:
            item = self._held.popleft()
            item.done = True
            self.run_later(item.reader, item.msg)

    def _expire(self, item: _Held) -> None:
        """The executor's turn for a held delivery: after :data:`TURNS` it and those
        before it go on without the readers still awaited."""
        if item.done:
            return
        item.turns += 1
        if item.turns < TURNS:
            self.executor.create_task(self._expire, item)
            return
        for held in self._held:
            held.waiting.clear()
            if held is item:
                break
        self._release()

    def _hand(self, readers: list[Reader], msg_type: Any, msg: bytes) -> list[Reader]:
        """``msg`` to the readers of ``msg_type``: each expects its DDS copy; the later
        ones are returned, the others run now, in the order they joined."""
        takers = [r for r in readers if r.msg_type is msg_type]
        for r in takers:
            r.expect(msg)
            if not r.later:
                r.took.append(msg)
        later = []
        for r in takers:
            if r.later:
                later.append(r)
            else:
                self.handed += 1
                r.callback(msg)
        return later

    def _queue(self, later: list[Reader], msg: bytes) -> None:
        for r in later:
            self.handed += 1
            if self.executor is None:
                r.callback(msg)
            else:
                self.executor.create_task(self.run_later, r, msg)

    def run_later(self, reader: Reader, msg: bytes) -> None:
        """A later node's delivery (released, or the executor's task).  An exception
        out of a task is not a callback's (the EventsExecutor of these wheels crashes
        on it): it is kept, and raised by the next delivery."""
        try:
            reader.callback(msg)
        except BaseException as exc:            # re-raised: raise_failure
            if self._failure is None:
                self._failure = exc

    def raise_failure(self) -> None:
        """Raise what a queued delivery raised (once)."""
        failure, self._failure = self._failure, None
        if failure is not None:
            raise failure
