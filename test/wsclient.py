"""A minimal Foxglove WebSocket client for tests (the ``websockets`` package).

Speaks the ``foxglove.sdk.v1`` subprotocol (JSON control messages, binary message
data: opcode 1, uint32 subscription id, uint64 log time, payload; opcode 2: server
time).  As a publishing client it advertises channels and sends binary client
message data (opcode 1, uint32 client channel id, payload); it gets and sets
parameters.  Runs its asyncio loop in a daemon thread so the test thread can spin ROS.
"""

from __future__ import annotations

import asyncio
import json
import re
import struct
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import websockets
from websockets.typing import Subprotocol

SUBPROTOCOL = "foxglove.sdk.v1"


@dataclass
class Received:
    """What the client saw."""

    server_info: dict[str, Any] | None = None
    channels: dict[str, dict[str, Any]] = field(default_factory=dict)   # topic -> channel
    messages: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict)
    times: list[int] = field(default_factory=list)
    statuses: list[dict[str, Any]] = field(default_factory=list)
    answers: dict[str, dict[str, Any]] = field(default_factory=dict)   # request id -> doc
    pushed: list[dict[str, Any]] = field(default_factory=list)          # parameterValues


class FoxgloveTestClient:
    """Connects to ``ws://127.0.0.1:port``, records advertisements, subscribes on request."""

    def __init__(self, port: int) -> None:
        self.url = f"ws://127.0.0.1:{port}"
        self.rx = Received()
        self.lock = threading.Lock()
        self._want: list[str] = []
        self._subscribed: dict[int, str] = {}
        self._stop = threading.Event()
        self.error: BaseException | None = None
        self.log: list[dict[str, Any]] = []
        self._out: deque[str | bytes] = deque()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._ws: Any = None
        self._next_request = 0
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def subscribe(self, *topics: str) -> None:
        """Subscribe to ``topics`` as soon as they are advertised (``"*"``: all)."""
        with self.lock:
            self._want.extend(topics)

    def request(self, doc: dict[str, Any]) -> None:
        """Send a JSON control message."""
        self._send(json.dumps(doc))

    def _send(self, msg: str | bytes) -> None:
        """Send now from any thread (queued until the connection is open)."""
        with self.lock:
            loop, ws = self._loop, self._ws
            if loop is None or ws is None:
                self._out.append(msg)
                return
        asyncio.run_coroutine_threadsafe(ws.send(msg), loop)

    def call(self, doc: dict[str, Any], spin: Callable[[], object] | None = None,
             timeout: float = 10.0) -> dict[str, Any]:
        """Send ``doc`` with a fresh request id and wait (spinning ``spin``) for the
        ``parameterValues`` answering it; raises TimeoutError."""
        self._next_request += 1
        rid = f"r{self._next_request}"
        self.request({**doc, "id": rid})
        if not wait_for(lambda: rid in self.rx.answers, timeout, spin):
            raise TimeoutError(f"no answer to {doc} (statuses: {self.rx.statuses})")
        with self.lock:
            return self.rx.answers[rid]

    def advertise(self, channel: int, topic: str, schema_name: str,
                  encoding: str = "cdr") -> None:
        """Advertise client channel ``channel`` (clientPublish)."""
        self.request({"op": "advertise", "channels": [
            {"id": channel, "topic": topic, "encoding": encoding, "schemaName": schema_name}]})

    def publish(self, channel: int, data: bytes) -> None:
        """Send one message on client channel ``channel``."""
        self._send(b"\x01" + struct.pack("<I", channel) + data)

    def subscribed(self) -> set[str]:
        with self.lock:
            return set(self._subscribed.values())

    def total(self) -> int:
        """Messages received on all topics."""
        with self.lock:
            return sum(len(v) for v in self.rx.messages.values())

    def count(self, topic: str) -> int:
        with self.lock:
            return len(self.rx.messages.get(topic, []))

    def close(self, timeout: float = 5.0) -> None:
        self._stop.set()
        self._thread.join(timeout)

    def _run(self) -> None:
        try:
            asyncio.run(self._main())
        except BaseException as exc:  # reported to the test through .error
            self.error = exc

    async def _main(self) -> None:
        async with websockets.connect(self.url, subprotocols=[Subprotocol(SUBPROTOCOL)],
                                      max_size=None) as ws:
            next_id = 1
            with self.lock:
                early = list(self._out)
                self._out.clear()
                self._loop, self._ws = asyncio.get_running_loop(), ws
            for m in early:
                await ws.send(m)
            while not self._stop.is_set():
                with self.lock:
                    want = self.rx.channels if "*" in self._want else self._want
                    pending = [t for t in want if t in self.rx.channels
                               and t not in self._subscribed.values()]
                if pending:
                    subs = []
                    for t in pending:
                        with self.lock:
                            self._subscribed[next_id] = t
                            subs.append({"id": next_id, "channelId": self.rx.channels[t]["id"]})
                        next_id += 1
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                try:
                    msg = await asyncio.wait_for(ws.recv(), 0.05)
                except TimeoutError:
                    continue
                self._handle(msg)

    def _retry(self, status: str) -> None:
        """A refused subscription ("Unknown channel ID: N": the SDK can receive a
        subscription to a channel it has just advertised before it registered the
        channel for this client): forget it, so it is sent again."""
        m = re.search(r"unknown channel(?: id)?:? *(\d+)", status, re.IGNORECASE)
        if m:
            cid = int(m.group(1))
            for sub, topic in list(self._subscribed.items()):
                if self.rx.channels.get(topic, {}).get("id") == cid:
                    del self._subscribed[sub]

    def _handle(self, msg: str | bytes) -> None:
        with self.lock:
            if isinstance(msg, str):
                doc = json.loads(msg)
                if doc.get("op") == "serverInfo":
                    self.rx.server_info = doc
                elif doc.get("op") == "advertise":
                    self.log.append(doc)
                    for ch in doc["channels"]:
                        self.rx.channels[ch["topic"]] = ch
                elif doc.get("op") == "status":
                    self.log.append(doc)
                    self.rx.statuses.append(doc)
                    self._retry(str(doc.get("message", "")))
                elif doc.get("op") == "parameterValues":
                    if doc.get("id"):
                        self.rx.answers[str(doc["id"])] = doc
                    else:
                        self.rx.pushed.append(doc)
                elif doc.get("op") == "unadvertise":
                    self.log.append(doc)
                    ids = set(doc["channelIds"])
                    for t in [t for t, c in self.rx.channels.items() if c["id"] in ids]:
                        del self.rx.channels[t]
                return
            op = msg[0]
            if op == 1:
                sub, log_time = struct.unpack_from("<IQ", msg, 1)
                topic = self._subscribed.get(sub)
                if topic is not None:
                    self.rx.messages.setdefault(topic, []).append((log_time, bytes(msg[13:])))
            elif op == 2:
                self.rx.times.append(struct.unpack_from("<Q", msg, 1)[0])


def wait_for(cond: Any, timeout: float, spin: Any = None) -> bool:
    """Poll ``cond()`` (calling ``spin()`` in between) until true or ``timeout`` [s]."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        if spin is not None:
            spin()
        else:
            time.sleep(0.01)
    return bool(cond())


def main(argv: list[str] | None = None) -> int:
    """``python -m test.wsclient PORT [TOPIC ...]`` (``*``: all): subscribe, then on
    SIGINT / SIGTERM print ``received <messages> <channels>`` and exit (benchmarks)."""
    import signal
    import sys

    args = sys.argv[1:] if argv is None else argv
    client = FoxgloveTestClient(int(args[0]))
    client.subscribe(*args[1:])
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    while not stop.wait(0.1):
        if client.error is not None:
            print(f"error {client.error!r}", flush=True)
            return 1
    print(f"received {client.total()} {len(client.subscribed())}", flush=True)
    client.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
