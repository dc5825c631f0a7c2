"""The Foxglove WebSocket server (foxglove-sdk) and its ros2msg / cdr channels.

:class:`FoxgloveServer` owns one ``foxglove.Context`` and one ``WebSocketServer``
(subprotocol ``foxglove.sdk.v1``; see docs/foxglove.md for the apps that speak it).
Channels carry CDR bytes with the topic's complete ``ros2msg`` definition as schema,
so the app decodes them as it decodes a rosbag2 MCAP.

Capabilities: ``time`` always; ``assets`` with an asset handler (a client's
``fetchAsset`` of a URDF's mesh URI answered with the file's bytes, or "not found");
``parameters`` (and ``parametersSubscribe``) with a
parameter handler (:class:`slipctl.foxglove.params.ParameterBroker`); ``clientPublish``
with a control handler (:class:`slipctl.foxglove.control.ClientControl`), so without
one the SDK itself refuses a client's advertisement with the status "Server does not
support clientPublish capability".

The SDK calls the listener from its own threads; the listener only counts
subscribers per channel under a lock and queues new subscriptions, which the ROS
node collects from its executor thread (:meth:`FoxgloveServer.take_new_subscriptions`,
:meth:`FoxgloveServer.subscribed`), and hands the parameter and client-publishing
calls to the handlers, which queue them for the executor thread: no ROS call ever
happens on an SDK thread.
"""

from __future__ import annotations

import threading
import time
from collections import defaultdict
from collections.abc import Callable, Sequence
from typing import Protocol

import foxglove
from foxglove.websocket import Capability, ChannelView, Client, ClientChannel, ServerListener

from slipctl.core.errors import DomainError

SERVER_NAME = "slipctl"


class ServerError(DomainError):
    """The WebSocket server cannot start (address in use, bad host)."""


class ParameterHandler(Protocol):
    """Serves the ``parameters`` capability (called on SDK threads)."""

    def get(self, names: Sequence[str]) -> list[foxglove.Parameter]: ...

    def set(self, params: Sequence[foxglove.Parameter]) -> list[foxglove.Parameter]: ...


class ControlHandler(Protocol):
    """Serves the ``clientPublish`` capability (called on SDK threads)."""

    def advertise(self, client: int, channel: int, topic: str, encoding: str,
                  schema_name: str) -> None: ...

    def data(self, client: int, channel: int, data: bytes) -> None: ...

    def unadvertise(self, client: int, channel: int) -> None: ...


_LEVELS = {"info": foxglove.StatusLevel.Info, "warning": foxglove.StatusLevel.Warning,
           "error": foxglove.StatusLevel.Error}


class _Listener(ServerListener):
    """ServerListener: subscriber counts per channel id, new subscriptions and clients;
    parameter and client-publishing calls go to the handlers."""

    def __init__(self, params: ParameterHandler | None,
                 control: ControlHandler | None) -> None:
        self.lock = threading.Lock()
        self.counts: dict[int, int] = defaultdict(int)
        self.fresh: set[int] = set()
        self.clients: set[int] = set()
        self.new_clients = 0
        self.params, self.control = params, control

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        with self.lock:
            self.counts[channel.id] += 1
            self.fresh.add(channel.id)
            if client.id not in self.clients:
                self.clients.add(client.id)
                self.new_clients += 1

    def on_get_parameters(self, client: Client, param_names: list[str],
                          request_id: str | None = None) -> list[foxglove.Parameter]:
        return [] if self.params is None else self.params.get(param_names)

    def on_set_parameters(self, client: Client, parameters: list[foxglove.Parameter],
                          request_id: str | None = None) -> list[foxglove.Parameter]:
        return [] if self.params is None else self.params.set(parameters)

    def on_client_advertise(self, client: Client, channel: ClientChannel) -> None:
        if self.control is not None:
            self.control.advertise(client.id, channel.id, channel.topic, channel.encoding,
                                   channel.schema_name)

    def on_message_data(self, client: Client, client_channel_id: int, data: bytes) -> None:
        if self.control is not None:
            self.control.data(client.id, client_channel_id, data)

    def on_client_unadvertise(self, client: Client, client_channel_id: int) -> None:
        if self.control is not None:
            self.control.unadvertise(client.id, client_channel_id)

    def on_unsubscribe(self, client: Client, channel: ChannelView) -> None:
        with self.lock:
            self.counts[channel.id] = max(0, self.counts[channel.id] - 1)


class FoxgloveServer:
    """A foxglove-sdk WebSocket server with one channel per topic.

    Parameters
    ----------
    host, port : where to listen (port 0: any free port, see :attr:`port`).
    params : serves the ``parameters`` capability (None: not offered).
    control : serves ``clientPublish`` (None: not offered; clients are refused).
    assets : serves ``assets``: a URI -> its bytes, or None when there is no such asset
        (called on SDK threads; None: not offered).

    Raises
    ------
    ServerError
        The server cannot bind (the message names host and port).
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 8765, *,
                 params: ParameterHandler | None = None,
                 control: ControlHandler | None = None,
                 assets: Callable[[str], bytes | None] | None = None) -> None:
        self.context = foxglove.Context()
        self._listener = _Listener(params, control)
        caps = [Capability.Time]
        if params is not None:
            caps.append(Capability.Parameters)
        if control is not None:
            caps.append(Capability.ClientPublish)
        try:
            self._server = foxglove.start_server(
                name=SERVER_NAME, host=host, port=port, context=self.context,
                capabilities=caps, server_listener=self._listener,
                supported_encodings=["cdr"], asset_handler=assets)
        except RuntimeError as exc:     # FoxgloveError: Failed to bind port ...
            raise ServerError(f"cannot serve on {host}:{port}: {exc}") from None
        self.host = host
        self._channels: dict[str, foxglove.Channel] = {}
        self._topic_of: dict[int, str] = {}
        self._closed = False

    @property
    def port(self) -> int:
        """The port the server listens on."""
        return int(self._server.port)

    # ---------------------------------------------------------------- channels
    def advertise(self, topic: str, type_name: str, definition: str) -> None:
        """Add channel ``topic`` (cdr, schema ``type_name`` / ros2msg ``definition``);
        advertising a topic again does nothing."""
        if topic in self._channels:
            return
        ch = foxglove.Channel(topic, schema=foxglove.Schema(
            name=type_name, encoding="ros2msg", data=definition.encode()),
            message_encoding="cdr", context=self.context)
        self._channels[topic] = ch
        self._topic_of[ch.id()] = topic

    def unadvertise(self, topic: str) -> None:
        """Remove channel ``topic`` (clients are told); unknown topics are ignored."""
        ch = self._channels.pop(topic, None)
        if ch is not None:
            self._topic_of.pop(ch.id(), None)
            ch.close()

    @property
    def topics(self) -> list[str]:
        """Advertised topics."""
        return list(self._channels)

    def log(self, topic: str, data: bytes, log_time: int | None = None) -> None:
        """Send ``data`` (CDR) on ``topic`` to its subscribers, stamped ``log_time`` [ns]
        (None: now); a topic not advertised is ignored."""
        ch = self._channels.get(topic)
        if ch is not None:
            ch.log(data, log_time=time.time_ns() if log_time is None else log_time)

    # ----------------------------------------------------------- subscriptions
    def subscribed(self) -> set[str]:
        """Topics with at least one subscribed client."""
        with self._listener.lock:
            ids = [cid for cid, n in self._listener.counts.items() if n > 0]
        return {self._topic_of[i] for i in ids if i in self._topic_of}

    def take_new_subscriptions(self) -> set[str]:
        """Topics a client subscribed to since the last call."""
        with self._listener.lock:
            ids, self._listener.fresh = self._listener.fresh, set()
        return {self._topic_of[i] for i in ids if i in self._topic_of}

    def take_new_clients(self) -> int:
        """Clients seen (at their first subscription) since the last call."""
        with self._listener.lock:
            n, self._listener.new_clients = self._listener.new_clients, 0
        return n

    # ------------------------------------------------------ parameters, status
    def publish_parameters(self, params: list[foxglove.Parameter]) -> None:
        """Send parameter values to the clients subscribed to them."""
        if params and not self._closed:
            self._server.publish_parameter_values(params)

    def status(self, level: str, message: str, status_id: str | None = None) -> None:
        """A status line to every client (level ``info``, ``warning`` or ``error``)."""
        if not self._closed:
            self._server.publish_status(message, _LEVELS[level], status_id)

    # -------------------------------------------------------------------- time
    def broadcast_time(self, ns: int) -> None:
        """Tell the clients the current (simulation) time [ns]."""
        self._server.broadcast_time(int(ns))

    def stop(self) -> None:
        """Close every channel and stop the server (idempotent)."""
        if self._closed:
            return
        self._closed = True
        for topic in list(self._channels):
            self.unadvertise(topic)
        self._server.stop()
