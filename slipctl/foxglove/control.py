"""Client publishing (``slipctl view --allow-control``): teleop and the stop button.

A client may advertise only the topics named in ``control_topics`` (default
``/cmd_vel``), each with one message type (default geometry_msgs/msg/Twist), CDR
encoded.  Every message is deserialized here (a malformed one is dropped with a status
line) and published on the ROS topic as any other publisher's: the controller's
plausibility checks and rate limits apply to it as to a path follower's command.

Fail safe, judged on the monotonic clock: when a client that published a Twist
disconnects or unadvertises, or sends nothing for ``input_timeout``, a zero Twist is
published once, so v_d = 0 and never the last command.  (Foxglove's Teleop panel
publishes only while a button is held, at its ``publishRate``; releasing it is such a
silence.)

Threads: the SDK calls :meth:`ClientControl.advertise`, :meth:`~ClientControl.data`
and :meth:`~ClientControl.unadvertise` from its threads; they only queue events and
wake the executor.  Publishers are made and used in :meth:`ClientControl.process`
and :meth:`ClientControl.watchdog`, on the executor's thread.
"""

from __future__ import annotations

import ipaddress
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from geometry_msgs.msg import Twist
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from slipctl.core.errors import DomainError
from slipctl.ros.msgtypes import message_class

TWIST = "geometry_msgs/msg/Twist"
DEFAULT_TOPICS = ("/cmd_vel",)


class ControlSpecError(DomainError, ValueError):
    """A ``control_topics`` entry is not ``TOPIC`` or ``TOPIC:pkg/msg/Type``."""


def normalize_type(name: str) -> str:
    """``pkg/Type`` (ROS 1 style, as some apps send it) -> ``pkg/msg/Type``."""
    parts = name.strip().split("/")
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 else name.strip()


def parse_topics(entries: Sequence[str]) -> dict[str, str]:
    """``control_topics`` -> {topic: message type}; a bare topic carries a Twist.

    Raises ControlSpecError for a malformed entry or a type that is not installed.
    """
    out: dict[str, str] = {}
    for entry in entries:
        if not entry.strip():
            continue
        topic, _, type_name = entry.strip().partition(":")
        type_name = normalize_type(type_name) if type_name else TWIST
        if not topic.startswith("/") or " " in topic:
            raise ControlSpecError(f"control topic {entry!r}: the topic must be absolute "
                                   "(/name), optionally followed by :pkg/msg/Type")
        try:
            message_class(type_name)
        except (ImportError, AttributeError, ValueError) as exc:
            raise ControlSpecError(f"control topic {entry!r}: type {type_name} is not "
                                   f"installed ({exc})") from None
        out[topic] = type_name
    return out


@dataclass
class _Channel:
    """One channel a client advertised and was allowed to publish on."""

    topic: str
    type_name: str
    cls: Any
    last: float | None = None        # monotonic time of the last message [s]
    moving: bool = False             # a message arrived since the last zero


class ClientControl:
    """Client channels -> ROS publishers, with the zero-on-silence watchdog.

    Parameters
    ----------
    node : the bridge node (owns the publishers).
    allowed : {topic: message type} clients may publish.
    input_timeout : silence after which a Twist channel is zeroed [s].
    status : sends a status line to the clients (level: info, warning, error).
    wake : makes the executor call :meth:`process` soon (any thread).
    """

    def __init__(self, node: Node, allowed: dict[str, str], input_timeout: float,
                 status: Callable[[str, str], None], wake: Callable[[], None]) -> None:
        self._node = node
        self.allowed = dict(allowed)
        self.input_timeout = input_timeout
        self._status, self._wake = status, wake
        self._events: deque[tuple[str, int, int, Any, float]] = deque()
        self._channels: dict[tuple[int, int], _Channel] = {}
        self._pubs: dict[str, Any] = {}
        self.published = 0
        self.dropped = 0

    # ------------------------------------------------------------- SDK threads
    def advertise(self, client: int, channel: int, topic: str, encoding: str,
                  schema_name: str) -> None:
        self._events.append(("advertise", client, channel,
                             (topic, encoding, normalize_type(schema_name)), 0.0))
        self._wake()

    def data(self, client: int, channel: int, data: bytes) -> None:
        self._events.append(("data", client, channel, data, time.monotonic()))
        self._wake()

    def unadvertise(self, client: int, channel: int) -> None:
        self._events.append(("unadvertise", client, channel, None, 0.0))
        self._wake()

    @property
    def busy(self) -> bool:
        """Whether events wait to be processed."""
        return bool(self._events)

    @property
    def active(self) -> bool:
        """Whether a channel has moved the rover since its last zero (watchdog needed)."""
        return any(c.moving for c in self._channels.values())

    # ---------------------------------------------------------- executor thread
    def process(self) -> None:
        """Handle the queued client events, in order."""
        while self._events:
            kind, client, channel, payload, t = self._events.popleft()
            key = (client, channel)
            if kind == "advertise":
                self._advertise(key, *payload)
            elif kind == "data":
                self._data(key, payload, t)
            else:
                ch = self._channels.pop(key, None)
                if ch is not None and ch.moving:
                    self._zero(ch, "the client left")

    def _advertise(self, key: tuple[int, int], topic: str, encoding: str,
                   type_name: str) -> None:
        want = self.allowed.get(topic)
        if want is None:
            self._status("error", f"client publishing on {topic} refused: only "
                         f"{', '.join(sorted(self.allowed))} may be published "
                         "(slipctl view --control-topic TOPIC names more)")
            return
        if type_name != want or encoding != "cdr":
            self._status("error", f"client publishing on {topic} refused: it takes "
                         f"{want} in cdr, not {type_name or '?'} in {encoding or '?'}")
            return
        cls = message_class(want)
        self._channels[key] = _Channel(topic, want, cls)
        if topic not in self._pubs:
            self._pubs[topic] = self._node.create_publisher(cls, topic, 10)
        self._node.get_logger().info(f"client {key[0]} publishes {want} on {topic}")

    def _data(self, key: tuple[int, int], data: bytes, t: float) -> None:
        ch = self._channels.get(key)
        if ch is None:
            return
        try:
            msg = deserialize_message(bytes(data), ch.cls)
        except Exception as exc:     # any malformed CDR is dropped, whatever it raises
            self.dropped += 1
            self._status("warning", f"{ch.topic}: malformed {ch.type_name} dropped: {exc}")
            return
        self._pubs[ch.topic].publish(msg)
        self.published += 1
        ch.last = t
        ch.moving = ch.type_name == TWIST and not _is_zero(msg)

    def watchdog(self, now: float | None = None) -> None:
        """Zero every Twist channel silent for ``input_timeout`` (monotonic [s])."""
        t = time.monotonic() if now is None else now
        for ch in self._channels.values():
            if ch.moving and ch.last is not None and t - ch.last >= self.input_timeout:
                self._zero(ch, f"no command for {self.input_timeout:g} s")

    def _zero(self, ch: _Channel, why: str) -> None:
        ch.moving = False
        if ch.type_name != TWIST:
            return
        self._pubs[ch.topic].publish(Twist())
        self.published += 1
        self._node.get_logger().info(f"{ch.topic}: zero published ({why})")

    def stop_all(self) -> None:
        """Zero every channel that moved the rover (the bridge is shutting down)."""
        self.process()
        for ch in self._channels.values():
            if ch.moving:
                self._zero(ch, "the bridge stops")


def is_loopback(host: str) -> bool:
    """Whether ``host`` is a loopback address (or ``localhost``)."""
    if host.strip().lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip()).is_loopback
    except ValueError:
        return False


def exposure_warning(host: str, port: int, control: bool,
                     param_nodes: Sequence[str]) -> str | None:
    """The one-line warning for a server others can reach (None on loopback)."""
    if is_loopback(host):
        return None
    if control:
        return (f"--allow-control on {host}:{port}: anyone who can reach this port can "
                "drive the rover (the Foxglove WebSocket protocol has no authentication; "
                "see docs/foxglove.md for the SSH tunnel)")
    if param_nodes:
        return (f"listening on {host}:{port}: anyone who can reach this port can set the "
                f"parameters of {', '.join(param_nodes)} (no authentication)")
    return None


def _is_zero(msg: Any) -> bool:
    lin, ang = msg.linear, msg.angular
    return not any((lin.x, lin.y, lin.z, ang.x, ang.y, ang.z))
