"""The Foxglove ``parameters`` capability, served by the nodes' own parameter services.

A Foxglove parameter ``/NODE.NAME`` is the ROS parameter ``NAME`` of node ``/NODE``
(the naming of the official foxglove_bridge).  :class:`ParameterBroker` keeps a copy
of the parameters of the named nodes: loaded through rcl_interfaces ListParameters and
GetParameters when a node appears, and kept current by /parameter_events, so changes
made elsewhere (a params file reload, another tool) reach the subscribed clients.  A
set is sent to the node's SetParameters service, so the node's own validation decides
(ranges, choices, read-only, type); a refusal is answered with the value the node
kept and a status message carrying the node's reason.

Threads: the SDK calls :meth:`ParameterBroker.get` and :meth:`ParameterBroker.set`
from its own threads.  ``get`` reads the copy under a lock; ``set`` queues the request,
wakes the ROS executor and waits (at most ``timeout`` seconds); every ROS call happens
in :meth:`ParameterBroker.process`, on the executor's thread.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable, Collection, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import foxglove
from rcl_interfaces.msg import ParameterEvent, ParameterType, ParameterValue
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient

#: Longest wait [s] for a node to answer a set.
SET_TIMEOUT = 2.0
#: Longest wait [s] for a node to list or get its parameters before asking again.
LOAD_TIMEOUT = 5.0

_ROS_TYPE = {
    ParameterType.PARAMETER_BOOL: Parameter.Type.BOOL,
    ParameterType.PARAMETER_INTEGER: Parameter.Type.INTEGER,
    ParameterType.PARAMETER_DOUBLE: Parameter.Type.DOUBLE,
    ParameterType.PARAMETER_STRING: Parameter.Type.STRING,
    ParameterType.PARAMETER_BYTE_ARRAY: Parameter.Type.BYTE_ARRAY,
    ParameterType.PARAMETER_BOOL_ARRAY: Parameter.Type.BOOL_ARRAY,
    ParameterType.PARAMETER_INTEGER_ARRAY: Parameter.Type.INTEGER_ARRAY,
    ParameterType.PARAMETER_DOUBLE_ARRAY: Parameter.Type.DOUBLE_ARRAY,
    ParameterType.PARAMETER_STRING_ARRAY: Parameter.Type.STRING_ARRAY,
}


def full_name(node: str, name: str) -> str:
    """Foxglove name of parameter ``name`` of node ``node``: ``/node.name``."""
    return f"/{node.strip('/')}.{name}"


def split_name(full: str) -> tuple[str, str] | None:
    """``/node.name`` -> (``node``, ``name``); None when it is not of that form (node
    names hold no dot, parameter names may)."""
    node, dot, name = full.lstrip("/").partition(".")
    return (node, name) if dot and node and name else None


def to_foxglove(full: str, value: ParameterValue) -> foxglove.Parameter:
    """A ROS parameter value as a Foxglove parameter (doubles keep their type hint)."""
    t = value.type
    if t == ParameterType.PARAMETER_NOT_SET:
        return foxglove.Parameter(full)
    native: Any = parameter_value_to_python(value)
    if t == ParameterType.PARAMETER_DOUBLE:
        return foxglove.Parameter(full, value=float(native),
                                  type=foxglove.ParameterType.Float64)
    if t == ParameterType.PARAMETER_DOUBLE_ARRAY:
        return foxglove.Parameter(full, value=[float(v) for v in native],
                                  type=foxglove.ParameterType.Float64Array)
    if t == ParameterType.PARAMETER_BYTE_ARRAY:
        return foxglove.Parameter(full, value=bytes(b[0] if isinstance(b, bytes) else b
                                                    for b in native),
                                  type=foxglove.ParameterType.ByteArray)
    if t in (ParameterType.PARAMETER_BOOL_ARRAY, ParameterType.PARAMETER_INTEGER_ARRAY,
             ParameterType.PARAMETER_STRING_ARRAY):
        return foxglove.Parameter(full, value=list(native))
    return foxglove.Parameter(full, value=native)


def to_ros(name: str, value: Any, current: ParameterValue | None) -> Parameter:
    """A value sent by a client as a ROS parameter of the type the node holds (JSON
    cannot tell 1.0 from 1: a whole number for a double parameter is made a float,
    a whole float for an integer one an int); the node checks the rest.

    Raises ValueError for a value of no ROS parameter type.
    """
    t = None if current is None else _ROS_TYPE.get(current.type)
    if t == Parameter.Type.DOUBLE and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    elif t == Parameter.Type.INTEGER and isinstance(value, float) and value.is_integer():
        value = int(value)
    elif t == Parameter.Type.DOUBLE_ARRAY and isinstance(value, list):
        value = [float(v) if isinstance(v, int) and not isinstance(v, bool) else v
                 for v in value]
    try:
        return Parameter(name, value=value)
    except TypeError as exc:
        raise ValueError(f"{value!r} is no ROS parameter value: {exc}") from None


@dataclass
class _Set:
    """A client's set request, answered on the executor's thread."""

    params: list[tuple[str, Any]]                 # (full name, native value)
    done: threading.Event = field(default_factory=threading.Event)
    futures: list[tuple[list[str], Any]] = field(default_factory=list)
    reasons: list[str] = field(default_factory=list)
    deadline: float = 0.0
    answer: dict[str, foxglove.Parameter] = field(default_factory=dict)
    abandoned: bool = False          # the SDK thread stopped waiting


@dataclass
class _Remote:
    client: AsyncParameterClient
    listing: Any = None
    getting: Any = None
    names: list[str] = field(default_factory=list)
    loaded: bool = False
    asked: float = 0.0               # monotonic time of the pending request [s]


class ParameterBroker:
    """The parameters of ``nodes`` for the Foxglove clients; see the module docstring.

    Parameters
    ----------
    node : the bridge node (owns the parameter clients and the event subscription).
    nodes : names of the nodes whose parameters are offered.
    publish : sends changed values to the subscribed clients (executor thread).
    status : sends an error status line to the clients (executor thread).
    wake : makes the executor call :meth:`process` soon (any thread).
    timeout : longest wait for a node's answer to a set [s].
    """

    def __init__(self, node: Node, nodes: Iterable[str],
                 publish: Callable[[list[foxglove.Parameter]], None],
                 status: Callable[[str], None], wake: Callable[[], None],
                 timeout: float = SET_TIMEOUT) -> None:
        self._node = node
        self.nodes = tuple(n.strip("/") for n in nodes if n.strip("/"))
        self._publish, self._status, self._wake = publish, status, wake
        self.timeout = timeout
        self._lock = threading.Lock()
        self._values: dict[str, ParameterValue] = {}
        self._remotes: dict[str, _Remote] = {}
        self._queue: deque[_Set] = deque()
        self._pending: list[_Set] = []
        node.create_subscription(ParameterEvent, "/parameter_events", self.on_event, 100)

    # ------------------------------------------------------------- SDK threads
    def get(self, names: Sequence[str]) -> list[foxglove.Parameter]:
        """The named parameters (all when ``names`` is empty) that are known."""
        with self._lock:
            items = list(self._values.items()) if not names else \
                [(n, self._values[n]) for n in names if n in self._values]
        return [to_foxglove(n, v) for n, v in items]

    def set(self, params: Sequence[foxglove.Parameter]) -> list[foxglove.Parameter]:
        """Ask the nodes to take ``params``; returns what they hold afterwards (the
        new values, or the old ones where refused).  Waits at most ``timeout``."""
        req = _Set([(p.name, p.get_value()) for p in params])
        req.deadline = time.monotonic() + self.timeout
        self._queue.append(req)
        self._wake()
        if not req.done.wait(self.timeout + 0.5):
            req.abandoned = True            # a late answer is published instead
            return self.get([n for n, _ in req.params])
        return list(req.answer.values())     # the SDK sends it to the subscribers too

    @property
    def busy(self) -> bool:
        """Whether requests wait for an answer (the executor should call again soon)."""
        return bool(self._queue or self._pending)

    # ---------------------------------------------------------- executor thread
    def discover(self, present: Collection[str]) -> None:
        """Load the parameters of named nodes that appeared in the graph (``present``:
        node names without namespace), forget those of nodes that left."""
        for name in self.nodes:
            remote = self._remotes.get(name)
            if name not in present:
                if remote is not None and remote.loaded:
                    self._forget(name)
                    remote.loaded = False
                continue
            if remote is None:
                self._remotes[name] = _Remote(AsyncParameterClient(self._node, name))

    def _forget(self, node: str) -> None:
        prefix = full_name(node, "")
        with self._lock:
            for n in [n for n in self._values if n.startswith(prefix)]:
                del self._values[n]

    def process(self) -> None:
        """Advance loading, send queued sets, answer those the nodes replied to."""
        for name, r in self._remotes.items():
            self._load(name, r)
        while self._queue:
            self._send(self._queue.popleft())
        now = time.monotonic()
        for req in list(self._pending):
            if all(f.done() for _, f in req.futures) or now > req.deadline:
                self._pending.remove(req)
                self._answer(req)

    def _load(self, name: str, r: _Remote) -> None:
        if r.loaded:
            return
        if (r.listing is not None or r.getting is not None) and \
                time.monotonic() - r.asked > LOAD_TIMEOUT:
            r.listing = r.getting = None        # the node went away: start again
        if r.listing is None and r.getting is None:
            if r.client.services_are_ready():
                r.listing = r.client.list_parameters()
                r.asked = time.monotonic()
            return
        if r.listing is not None and r.listing.done():
            res = r.listing.result()
            r.names = list(res.result.names) if res is not None else []
            r.listing = None
            r.getting = r.client.get_parameters(r.names)
            r.asked = time.monotonic()
        elif r.getting is not None and r.getting.done():
            res = r.getting.result()
            r.getting = None
            values = list(res.values) if res is not None else []
            if len(values) != len(r.names):
                return                          # asked again on the next call
            r.loaded = True
            with self._lock:
                for n, v in zip(r.names, values, strict=True):
                    self._values[full_name(name, n)] = v
            self._publish([to_foxglove(full_name(name, n), v)
                           for n, v in zip(r.names, values, strict=True)])

    def _send(self, req: _Set) -> None:
        by_node: dict[str, list[Parameter]] = {}
        names: dict[str, list[str]] = {}
        for full, value in req.params:
            parts = split_name(full)
            if parts is None or parts[0] not in self.nodes:
                req.reasons.append(f"{full}: not a parameter of "
                                   f"{', '.join('/' + n for n in self.nodes) or 'any node'}"
                                   " (names are /NODE.PARAMETER)")
                continue
            node, pname = parts
            remote = self._remotes.get(node)
            if remote is None or not remote.loaded:
                req.reasons.append(f"{full}: node /{node} is not running")
                continue
            with self._lock:
                current = self._values.get(full)
            try:
                by_node.setdefault(node, []).append(to_ros(pname, value, current))
            except ValueError as exc:
                req.reasons.append(f"{full}: {exc}")
                continue
            names.setdefault(node, []).append(full)
        for node, ps in by_node.items():
            req.futures.append((names[node], self._remotes[node].client.set_parameters(ps)))
        self._pending.append(req)
        if not req.futures:
            self.process()

    def _answer(self, req: _Set) -> None:
        """What the nodes now hold: the new value where taken, the old one (if known)
        where refused; the refusals as status lines."""
        values = dict(req.params)
        with self._lock:
            req.answer = {n: to_foxglove(n, self._values[n]) for n in values
                          if n in self._values}
        for names, fut in req.futures:
            if not fut.done():
                req.reasons.append(f"{', '.join(names)}: no answer within "
                                   f"{self.timeout:g} s")
                continue
            results = list(fut.result().results)
            changed = []
            for full, res in zip(names, results, strict=False):
                if not res.successful:
                    req.reasons.append(f"{full} = {values[full]!r} refused: {res.reason}")
                    continue
                _, pname = split_name(full) or ("", "")
                with self._lock:
                    current = self._values.get(full)
                msg = to_ros(pname, values[full], current).get_parameter_value()
                with self._lock:
                    self._values[full] = msg
                req.answer[full] = to_foxglove(full, msg)
                changed.append(req.answer[full])
            if changed and req.abandoned:
                self._publish(changed)
        for reason in req.reasons:
            self._status(reason)
        req.done.set()

    def on_event(self, msg: ParameterEvent) -> None:
        """/parameter_events: keep the copy of a named node's parameters current."""
        node = msg.node.strip("/")
        remote = self._remotes.get(node)
        if node not in self.nodes or remote is None or not remote.loaded:
            return
        changed = []
        with self._lock:
            for p in [*msg.new_parameters, *msg.changed_parameters]:
                full = full_name(node, p.name)
                old = self._values.get(full)
                self._values[full] = p.value
                if old is None or old != p.value:
                    changed.append(to_foxglove(full, p.value))
            for p in msg.deleted_parameters:
                self._values.pop(full_name(node, p.name), None)
        if changed:
            self._publish(changed)
