"""One reader per process for each sensor topic, drained off the executor (docs/safety.md).

A sensor message (/odom, /joint_states) is a period of the controller: every one that is
news must reach the nodes that read it.  A flood of copies of one (a stuck relay: 20,000
a second measured by ``benchmarks.bench_flood``) used to cost, per copy and per node
subscribed (three on /odom and two on /joint_states in the controller's process): one
delivery by the middleware, one executor event (queued without bound: the process's
memory grew by 11-28 MB in 10 s) and one Python callback.

Here a process has one reader per context, topic and type (:class:`SharedReader`, a
KEEP_LAST subscription of :data:`DEPTH` that no executor sees), whatever the number of
nodes that read the topic (:class:`SensorTap`, one per node and topic).  One thread per
context (:class:`SensorHub`) waits on the readers that no doorbell wakes
(:mod:`slipctl.ros.sensor_guard`: a flooded topic's, or one read by plain taps; the GIL
released while it waits), or a node's doorbell takes them (:meth:`SensorHub.catch_up`);
either takes every message as it comes, drops the copies before any decoding
(:class:`~slipctl.ros.intake.CopyFilter`, one per reader: the copies counted) and puts
each message that is news in each tap's queue (bounded: ``depth`` messages; an overflow
drops the oldest, counted).  The nodes' callbacks then run in their executor's thread,
with no DDS hop: one executor task per executor and burst (``create_task``, which both
the EventsExecutor and the SingleThreadedExecutor take from any thread; the
EventsExecutor takes no guard condition) runs the queued messages of all the taps on
that executor in the order they arrived, each message first to the nodes of the
command path, then to a bus's ``later`` nodes (the estimators:
:mod:`slipctl.ros.inprocess`; within a burst, every message to the command path before
any to a later node), so the period's wheel command leaves before the estimate is
computed.  A task runs what was queued when it started, then yields to the events
queued meanwhile (a new task for the rest).  A node not added to an executor yet keeps
its news (up to its depth) until it is.  An exception out of a node's callback is
raised again from a timer of that node (out of a task it would crash the EventsExecutor
of these wheels), so it ends the spin as a callback's does.

Nothing is lost silently: ``copies`` (dropped as copies) and ``overruns`` (a take of the
reader's whole depth at once: the middleware may have replaced older messages unseen)
per reader, ``dropped`` per tap (its queue overflowed), shown on /diagnostics
(:meth:`SensorTaps.health_statuses`).  The hub stops with the last tap, the context's
shutdown or the interpreter's exit.
"""

from __future__ import annotations

import atexit
import contextlib
import itertools
import os
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

from rclpy.context import Context
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter

from slipctl.core.health import Level
from slipctl.ros.intake import CopyFilter, LatestIntake

#: The queue [messages] of a shared reader in the middleware (KEEP_LAST).
DEPTH = 200
#: Messages taken from one reader before the hub waits again (the GIL let go).
BATCH = 64
#: Copies [messages] within :data:`FLOOD_WINDOW` that make a reader's topic flooded.
FLOOD_COPIES = 50
#: The window [s] of the steady clock in which :data:`FLOOD_COPIES` copies flood it.
FLOOD_WINDOW = 0.5
#: Time [s] without a copy after which a flooded topic is quiet again.
QUIET = 2.0

#: Whether a managed node's sensor subscriptions are taps (:func:`enabled`):
#: ``SLIPCTL_SHARED_INTAKE=0`` turns them off (a subscription per node, copies dropped
#: in its callback: :func:`slipctl.ros.intake.drop_copies`).
ENABLED = True

_lock = threading.Lock()
_hubs: dict[int, SensorHub] = {}
_order = itertools.count()


class SensorTap:
    """One node's reading of a shared topic: ``callback(raw)`` in the node's executor
    for each message that is news, from a queue of ``depth``; :meth:`destroy` ends it
    (the reader and the hub with the last tap)."""

    def __init__(self, reader: SharedReader, node: Node, callback: Callable[[bytes], None],
                 depth: int, later: bool) -> None:
        self.reader, self.node, self.callback = reader, node, callback
        self.depth = max(1, int(depth))
        #: (arrival order, bytes) of the news not delivered yet
        self.queue: deque[tuple[int, bytes]] = deque()
        #: the order of delivery of one message: the command path first, later nodes last
        self.rank = (1 if later else 0, next(_order))
        self.delivered = 0
        #: news dropped from a full queue (the node behind by ``depth`` messages)
        self.dropped = 0
        self.live = True

    def put(self, seq: int, raw: bytes) -> None:
        """Queue ``raw`` (the hub's thread, under the lock)."""
        if len(self.queue) >= self.depth:
            self.queue.popleft()
            self.dropped += 1
        self.queue.append((seq, raw))

    def destroy(self) -> None:
        if self.live:
            self.live = False
            self.reader.hub.remove(self)


class SharedReader:
    """The one reader of ``topic`` (resolved) of a hub, and its copy filter."""

    def __init__(self, hub: SensorHub, node: Node, msg_type: Any, topic: str) -> None:
        self.hub, self.msg_type, self.topic = hub, msg_type, topic
        self._intake = LatestIntake(node, msg_type, topic, depth=DEPTH)
        self.sub: Any = self._intake._sub
        self.filter = CopyFilter()
        self.taps: tuple[SensorTap, ...] = ()
        #: messages taken, news queued, and takes of the whole depth at once
        self.taken = 0
        self.news = 0
        self.overruns = 0
        self._unbroken = 0
        #: doorbells (:mod:`slipctl.ros.sensor_guard`) alive, and whether one has rung
        #: since the topic was last flooded: then they wake the executors, and the hub's
        #: thread does not wait on this reader
        self.bells = 0
        self.rung = False
        #: whether copies flood the topic (:data:`FLOOD_COPIES`), and times it did
        self.flooding = False
        self.floods = 0
        self._window = (0.0, 0)
        self._last_copy = 0.0

    @property
    def woken_by_bells(self) -> bool:
        """Whether doorbells wake the executors for this reader (the hub's thread
        does not wait on it)."""
        return self.bells > 0 and self.rung and not self.flooding

    def _judge(self, copies: int, now: float) -> bool:
        """Whether this take changed :attr:`flooding` (``copies`` dropped in it)."""
        if copies:
            self._last_copy = now
            start, n = self._window
            if now - start > FLOOD_WINDOW:
                start, n = now, 0
            self._window = (start, n + copies)
            if not self.flooding and n + copies >= FLOOD_COPIES:
                self.flooding, self.rung = True, False
                self.floods += 1
                return True
        elif self.flooding and now - self._last_copy >= QUIET:
            self.flooding = False
            return True
        return False

    @property
    def copies(self) -> int:
        """Messages dropped as copies of recent ones."""
        return self.filter.copies

    def drain(self, into: list[tuple[int, SharedReader, bytes]]) -> bool:
        """Take up to :data:`BATCH` messages, the news into ``into`` (received [ns],
        reader, bytes); whether more may be waiting."""
        take, kind, n = self.sub.take_message, self.msg_type, 0
        copies = self.filter.copies
        while n < BATCH:
            got = take(kind, True)
            if got is None:
                self._unbroken = 0
                break
            n += 1
            self._unbroken += 1
            if self._unbroken >= DEPTH:
                self.overruns += 1
                self._unbroken = 0
            raw, info = got
            if self.filter.news(raw):
                into.append((int(info.get("received_timestamp", 0)), self, bytes(raw)))
        self.taken += n
        if (n or self.flooding) and self._judge(self.filter.copies - copies,
                                                time.monotonic()):
            self.hub.wake()                    # its wait set changes
        return n >= BATCH

    def destroy(self) -> None:
        self._intake.destroy()


class SensorHub:
    """The shared readers of one context, the thread that drains them and the
    deliveries to the executors (module docstring)."""

    def __init__(self, context: Context) -> None:
        self.context = context
        self._node = Node(f"_slipctl_intake_{os.getpid()}_{id(self):x}", context=context,
                          use_global_arguments=False, enable_rosout=False,
                          start_parameter_services=False, parameter_overrides=[
                              Parameter("start_type_description_service", value=False)])
        self._readers: dict[tuple[str, Any], SharedReader] = {}
        self._seq = itertools.count()
        self._scheduled: set[int] = set()            # executors with a delivery task
        self._changed = _rclpy.GuardCondition(context.handle)
        self._stop = False
        #: delivery tasks run
        self.tasks = 0
        #: callbacks of the executor's thread in progress (no news handed over inside)
        self.depth = 0
        self._taking = threading.Lock()
        self._thread = threading.Thread(target=self._run, name="slipctl-intake", daemon=True)
        self._thread.start()
        context.on_shutdown(self.stop)

    @staticmethod
    def of(context: Context) -> SensorHub:
        with _lock:
            hub = _hubs.get(id(context))
            if hub is None or hub._stop:
                hub = _hubs[id(context)] = SensorHub(context)
            return hub

    def tap(self, node: Node, msg_type: Any, topic: str, callback: Callable[[bytes], None],
            depth: int, later: bool = False) -> SensorTap:
        name = node.resolve_topic_name(topic)
        with _lock:
            reader = self._readers.get((name, msg_type))
            if reader is None:
                reader = SharedReader(self, self._node, msg_type, name)
                self._readers[(name, msg_type)] = reader
            tap = SensorTap(reader, node, callback, depth, later)
            reader.taps = tuple(sorted((*reader.taps, tap), key=lambda t: t.rank))
        self.wake()
        return tap

    def readers(self) -> list[SharedReader]:
        """The readers with taps."""
        with _lock:
            return list(self._readers.values())

    def remove(self, tap: SensorTap) -> None:
        reader = tap.reader
        with _lock:
            reader.taps = tuple(t for t in reader.taps if t is not tap)
            tap.queue.clear()
            if not reader.taps:
                self._readers.pop((reader.topic, reader.msg_type), None)
            last = not self._readers
        if last:
            self.stop()
        else:
            self.wake()          # the thread lets go of the reader before it is destroyed

    def stop(self) -> None:
        """End the thread, destroy the readers and the hidden node (idempotent)."""
        with _lock:
            if self._stop:
                return
            self._stop = True
            if _hubs.get(id(self.context)) is self:
                del _hubs[id(self.context)]
        self.wake()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout=2.0)
        if self._thread.is_alive():
            return                  # still waiting on them: left to the process's end
        for reader in self._readers.values():
            reader.destroy()
        self._readers.clear()
        self._changed.destroy_when_not_in_use()
        with contextlib.suppress(Exception):      # the context gone first
            self._node.destroy_node()

    def wake(self) -> None:
        """The thread to rebuild its wait set (the readers or their state changed)."""
        with contextlib.suppress(Exception):   # a context shut down: nothing waits
            self._changed.trigger_guard_condition()

    # ----------------------------------------------------------------- the thread
    def _run(self) -> None:
        try:
            self._loop()
        except Exception:  # the context went away under the wait (or its rebuilding)
            if not self._stop and self.context.ok():
                raise

    def _loop(self) -> None:
        waitset: Any = None
        size = -1
        retired: list[SharedReader] = []
        while not self._stop:
            with _lock:
                current = list(self._readers.values())
            readers = [r for r in current if not r.woken_by_bells]
            for r in retired:
                if r not in current:
                    r.destroy()
            retired = current
            if len(readers) != size:
                size = len(readers)
                waitset = _rclpy.WaitSet(size, 1, 0, 0, 0, 0, self.context.handle)
            waitset.clear_entities()
            for r in readers:
                waitset.add_subscription(r.sub)
            waitset.add_guard_condition(self._changed)
            waitset.wait(-1)                   # at once while a reader holds more
            if not self._stop:
                self._take(readers)
        for r in retired:
            r.destroy()

    def _take(self, readers: list[SharedReader], here: Any = None) -> None:
        """Take what ``readers`` hold, the news into the taps' queues; a delivery task
        for each executor but ``here`` that has none scheduled."""
        with self._taking:                  # one taker at a time: the arrival order kept
            news: list[tuple[int, SharedReader, bytes]] = []
            for r in readers:
                r.drain(news)
            if not news:
                return
            news.sort(key=lambda n: n[0])              # in the order of arrival
            wake: dict[int, Any] = {}
            with _lock:
                for _, reader, raw in news:
                    seq = next(self._seq)
                    reader.news += 1
                    for tap in reader.taps:
                        tap.put(seq, raw)
                        ex = tap.node.executor
                        if ex is not None and ex is not here and id(ex) not in self._scheduled:
                            wake[id(ex)] = ex
                self._scheduled.update(wake)
        for key, ex in wake.items():
            try:
                ex.create_task(self._deliver, ex)
            except Exception:                       # shut down: nothing to run it
                with _lock:
                    self._scheduled.discard(key)

    # ------------------------------------------------------- the executor's thread
    def catch_up(self, ex: Any) -> None:
        """Before a node on ``ex`` takes another message (its callback, in ``ex``'s
        thread): the sensor messages waiting in the readers taken now and handed to the
        taps on ``ex`` first.  They arrived first: a node that reacts to them (a path
        follower answering /odom with /cmd_vel) must not be answered before they are
        delivered (in lockstep the compensator then stepped on the previous sample and
        the period went unanswered).  Not inside a callback (:attr:`depth`)."""
        if self.depth or ex is None or self._stop:
            return
        readers = self.readers()
        if readers:
            self._take(readers, here=ex)
        self._hand(ex, None)

    def _deliver(self, ex: Any) -> None:
        """The executor task: the news queued for the taps on ``ex`` when it started."""
        self.tasks += 1
        with _lock:
            last = max((t.queue[-1][0] for r in self._readers.values() for t in r.taps
                        if t.queue and t.node.executor is ex), default=-1)
        if self._hand(ex, last):
            ex.create_task(self._deliver, ex)

    def _hand(self, ex: Any, last: int | None) -> bool:
        """Hand the queued news of the taps on ``ex`` to their callbacks, up to sequence
        ``last`` (None: all): the command path's taps first, each message in arrival
        order, then the later taps' in arrival order (a burst of joint states and
        odometry taken together: the wheel command leaves before an estimator reads
        either); whether a task is to run the rest."""
        with _lock:
            taps = [t for r in self._readers.values() for t in r.taps
                    if t.node.executor is ex]
        self.depth += 1
        try:
            while True:
                with _lock:
                    ready = [t for t in taps if t.live and t.queue
                             and (last is None or t.queue[0][0] <= last)]
                    if not ready:
                        again = last is not None and any(t.queue for t in taps if t.live)
                        if not again:
                            self._scheduled.discard(id(ex))
                        return again
                    tap = min(ready, key=lambda t: (t.rank[0], t.queue[0][0], t.rank[1]))
                    _, raw = tap.queue.popleft()
                tap.delivered += 1
                try:
                    tap.callback(raw)
                except BaseException as exc:          # raised from the node's timer
                    _raise_later(tap.node, exc)
        finally:
            self.depth -= 1

def _raise_later(node: Node, exc: BaseException) -> None:
    """Raise ``exc`` from a one-shot timer of ``node`` (a callback's exception ends the
    spin; out of an executor task it would crash the EventsExecutor)."""
    holder: list[Any] = []

    def fire() -> None:
        holder[0].cancel()
        node.destroy_timer(holder[0])
        raise exc

    holder.append(Node.create_timer(node, 0.0, fire))


class SensorTaps:
    """A node's taps, their counts on /diagnostics (``sensor intake``)."""

    def __init__(self) -> None:
        #: the node's taps, or guarded sensors (each with its ``tap``)
        self.taps: list[Any] = []
        self._seen: dict[str, tuple[int, int]] = {}

    def health_statuses(self) -> list[tuple[str, Level, str, dict[str, Any]]]:
        """One status per topic: WARN while copies were dropped or the queue overflowed
        since the last call (a period of the board), else OK; the flood guard's state
        (:mod:`slipctl.ros.sensor_guard`) said."""
        out = []
        for entry in self.taps:
            tap: SensorTap = getattr(entry, "tap", entry)     # a guarded sensor's tap
            r = tap.reader
            topic, copies, dropped = r.topic, r.copies, tap.dropped + r.overruns
            c0, d0 = self._seen.get(topic, (0, 0))
            self._seen[topic] = (copies, dropped)
            guarded = bool(getattr(entry, "guarded", True))
            how = ("the flood guard engaged: the shared reader drained off the executor"
                   if guarded else "woken by a doorbell")
            if dropped > d0:
                level, text = Level.WARN, (
                    f"{topic}: {dropped - d0} messages dropped unread (the node fell "
                    f"{tap.depth} behind: a publisher faster than the node); find it")
            elif copies > c0:
                level, text = Level.WARN, (
                    f"{topic}: {copies - c0} exact copies of recent messages dropped (a "
                    f"stuck relay or a runaway publisher repeats them; {how}); find it")
            else:
                level, text = Level.OK, f"{topic}: every message taken ({how})"
            out.append((f"sensor intake {topic}", level, text,
                        {"copies_dropped": copies, "queue_dropped": dropped,
                         "delivered": tap.delivered, "guarded": guarded,
                         "guard_engaged": int(getattr(entry, "engaged", 0))}))
        return out


def tap_sensor(node: Node, msg_type: Any, topic: str, callback: Callable[[bytes], None],
               depth: int, later: bool = False) -> SensorTap:
    """``node``'s share of the process's one reader of ``topic``: ``callback(raw)`` in
    ``node``'s executor for each message that is news (copies dropped, ``depth``
    messages queued for the node; ``later``: after the other taps of each message);
    :meth:`SensorTap.destroy` ends it."""
    return SensorHub.of(node.context).tap(node, msg_type, topic, callback, depth, later)


def after_news(node: Node, callback: Callable[[Any], object]) -> Callable[[Any], None]:
    """``callback`` of another subscription of ``node``: the sensor news that arrived
    before it handed to the taps first (:meth:`SensorHub.catch_up`), and no news handed
    to a node while the callback runs (the in-process bus runs other nodes' callbacks
    inside it)."""
    def news_first(msg: Any) -> None:
        hub = _hubs.get(id(node.context))
        if hub is None:
            callback(msg)
            return
        if not hub.depth:
            hub.catch_up(node.executor)
        hub.depth += 1
        try:
            callback(msg)
        finally:
            hub.depth -= 1
    return news_first


def mode() -> str:
    """How a managed node reads a sensor topic here: ``"guard"`` (the default: a tap
    woken by a doorbell while the topic is quiet, by the hub's thread during a flood:
    :mod:`slipctl.ros.sensor_guard`), ``"always"`` (a tap woken by the hub's thread
    only) or ``"off"`` (a subscription of its own, copies dropped in its callback).  The
    environment's ``SLIPCTL_SHARED_INTAKE`` chooses (``always``; ``0``/``off``/``false``;
    anything else the default); unset, :data:`ENABLED` false means ``"off"``."""
    env = os.environ.get("SLIPCTL_SHARED_INTAKE")
    if env is None:
        return "guard" if ENABLED else "off"
    value = env.strip().lower()
    if value in ("", "0", "false", "off"):
        return "off"
    return "always" if value == "always" else "guard"


def enabled() -> bool:
    """Whether the process's shared readers are used here at all (:func:`mode`)."""
    return mode() != "off"


def hubs() -> list[SensorHub]:
    """The hubs running (one per context with taps)."""
    with _lock:
        return list(_hubs.values())


@atexit.register
def _stop_all() -> None:
    for hub in hubs():
        hub.stop()
