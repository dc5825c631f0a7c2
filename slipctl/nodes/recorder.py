"""``recorder`` node: raw (serialized CDR) subscriptions written to a rosbag2 MCAP bag.

``ros2 run slipctl recorder [-o bags/NAME.mcap | -o bags/NAME/] [--topics T ...]``
(or ``slipctl bag record ...``).  All topics, or the listed ones, are discovered
periodically, so topics appearing later are recorded from then on.  The
subscription QoS adapts to the publishers' offers as rosbag2 does: reliable
only if every publisher offers reliable, transient-local only if every one
does.  SIGINT/SIGTERM close the bag cleanly (summary written); after SIGKILL
:class:`slipctl.bag.container.reader.BagReader` recovers every finished chunk (see
docs/bags.md for the bound on what is lost).  An existing bag at the output is
refused unless ``overwrite`` is set.  A write that fails (a full disk) is logged
as one ERROR, recording stops (messages arriving later are dropped, the file is
closed as it is: every chunk written before stays readable) and the process
exits with status 1.
"""

from __future__ import annotations

import sys
import threading
import time
from collections import deque
from typing import Any

from rclpy.node import Node

from slipctl.bag.cliargs import record_arguments
from slipctl.bag.container.writer import BagWriter, WriterError
from slipctl.bag.recording import adapt_qos, bag_file, existing_bag, offered
from slipctl.nodes.bag_entry import BagProgram
from slipctl.ros.msgtypes import message_class
from slipctl.ros.paramspec import NodeParameterError, ParamSpec, declare_parameters

#: The writer thread wakes this often [s], or when this many messages are queued.
WAKE_PERIOD = 0.03
WAKE_BATCH = 512

PARAMS = (
    ParamSpec("output", "", "bag path: NAME.mcap (one file) or a folder (bag directory "
              "with metadata.yaml); empty: bags/run_<date>_<time>.mcap", read_only=True),
    ParamSpec("topics", [""], "topics to record; [''] or []: all (except hidden ones)",
              read_only=True),
    ParamSpec("discovery_period", 0.5, "topic discovery period [s]", lo=0.05, hi=60.0),
    ParamSpec("chunk_size", 1 << 20, "uncompressed chunk size bound [bytes]",
              lo=1024, hi=1 << 30, read_only=True),
    ParamSpec("flush_period", 1.0, "finish the chunk in progress at least this often [s]; "
              "0: only when chunk_size is reached", lo=0.0, hi=3600.0),
    ParamSpec("compression", "zstd", "chunk compression", choices=("zstd", "none"),
              read_only=True),
    ParamSpec("queue_depth", 1000, "subscription history depth [messages]",
              lo=1, hi=100000, read_only=True),
    ParamSpec("overwrite", False, "replace an existing bag at output (else refused)",
              read_only=True),
)


class Recorder(Node):
    """Records topics raw into a :class:`BagWriter`."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("recorder", **kwargs)
        self.p = declare_parameters(self, PARAMS, self._on_change)
        path, as_dir = bag_file(self.p["output"])
        old = existing_bag(path, as_dir)
        if old is not None and not self.p["overwrite"]:
            raise NodeParameterError(
                f"recorder: {old} exists; refusing to overwrite it (--overwrite, or "
                "-p overwrite:=true, replaces it)")
        try:
            self.writer = BagWriter(path, chunk_size=int(self.p["chunk_size"]),
                                    compression=str(self.p["compression"]).lower(),
                                    metadata_yaml=as_dir)
        except (OSError, WriterError) as exc:
            raise NodeParameterError(f"recorder: cannot write {path}: {exc}") from None
        self.path = path
        #: The write error that stopped recording (None while recording works).
        self.error: OSError | None = None
        self.failed = threading.Event()
        self.selection = {t for t in self.p["topics"] if t}
        self._subs: dict[str, Any] = {}
        self._skipped: set[str] = set()
        self._dirty = False
        self._last_flush = time.monotonic()
        self._closed = False
        self._queue: deque[tuple[str, bytes, int, int]] = deque()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._drain, name="bag-writer", daemon=True)
        self._thread.start()
        self.discover()
        self._discovery = self.create_timer(float(self.p["discovery_period"]), self.discover)
        self.get_logger().info(
            f"recording {'all topics' if not self.selection else sorted(self.selection)} "
            f"to {path}")

    def _on_change(self, changed: dict[str, Any]) -> None:
        self.p.update(changed)
        if "discovery_period" in changed:
            self._discovery.cancel()
            self._discovery = self.create_timer(float(changed["discovery_period"]),
                                                self.discover)

    def recording(self) -> list[str]:
        """The topics subscribed so far."""
        return sorted(self._subs)

    def discover(self) -> None:
        """Subscribe to newly seen topics that match the selection."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subs or topic in self._skipped:
                continue
            if self.selection and topic not in self.selection:
                continue
            if not self.selection and any(part.startswith("_") for part in topic.split("/")):
                continue  # hidden topic
            pubs = self.get_publishers_info_by_topic(topic)
            if not pubs:
                continue
            type_name = types[0]
            try:
                cls = message_class(type_name)
            except (ImportError, AttributeError, ValueError):
                self._skipped.add(topic)
                self.get_logger().warning(f"{topic}: type {type_name} not installed, skipped")
                continue
            if self.failed.is_set():
                return
            offers = [offered(p.qos_profile) for p in pubs]
            try:
                with self._lock:
                    self.writer.add_topic(topic, type_name, offers)
            except OSError as exc:
                self._fail(exc)
                return
            qos = adapt_qos(offers, int(self.p["queue_depth"]))
            self._subs[topic] = self.create_subscription(
                cls, topic, self._callback(topic), qos, raw=True)
            self.get_logger().info(f"subscribed {topic} [{type_name}] "
                                   f"({qos.reliability.name.lower()})")

    def _callback(self, topic: str) -> Any:
        put = self._queue.append
        wake = self._wake.set
        failed = self.failed.is_set

        # One-argument callback: rclpy.experimental.EventsExecutor rejects callbacks
        # that take a MessageInfo (SystemError), so the source timestamp is not
        # available; the publish time is recorded as the receive time.
        q = self._queue

        def on_message(data: bytes) -> None:
            if failed():
                return  # recording stopped: the writer failed
            now = time.time_ns()
            put((topic, data, now, now))
            # the writer wakes by itself every WAKE_PERIOD; waking it per message cost
            # the main thread 20-28 % in cross-core hand-offs (docs/BENCHMARKS.md)
            if len(q) >= WAKE_BATCH:
                wake()

        return on_message

    def _fail(self, exc: OSError) -> None:
        """Stop recording after a failed write: one ERROR, nothing more written."""
        if self.failed.is_set():
            return
        self.error = exc
        self.failed.set()
        self._queue.clear()
        self.get_logger().error(
            f"recording stopped: writing {self.path} failed ({exc.strerror or exc}); the "
            f"{self.writer.message_count} messages written before are readable "
            "(slipctl bag info); later messages are dropped")

    def _drain(self) -> None:
        """Writer thread: moves queued messages into the bag (compression happens here)."""
        try:
            self._drain_loop()
        except OSError as exc:
            self._fail(exc)

    def _drain_loop(self) -> None:
        q, write = self._queue, self.writer.write
        while True:
            self._wake.wait(WAKE_PERIOD)
            self._wake.clear()
            while q:
                with self._lock:  # batches, so add_topic can get in between
                    for _ in range(min(len(q), 1000)):
                        topic, data, lt, pt = q.popleft()
                        write(topic, data, lt, pt)
                self._dirty = True
            period = float(self.p["flush_period"])
            if (period > 0.0 and self._dirty
                    and time.monotonic() - self._last_flush >= period):
                with self._lock:
                    self.writer.flush()
                self._dirty = False
                self._last_flush = time.monotonic()
            if self._stop.is_set() and not q:
                return

    def counts(self) -> dict[str, int]:
        """Messages recorded per topic."""
        return self.writer.counts()

    def close(self) -> None:
        """Finish the bag (summary, metadata record, metadata.yaml); idempotent."""
        if not self._closed:
            self._closed = True
            self._stop.set()
            self._wake.set()
            self._thread.join()
            if self.error is None:
                try:
                    self.writer.close()
                except OSError as exc:
                    self._fail(exc)
            if self.error is not None:
                self.writer.abort()
                print(f"recorder: recording failed ({self.error.strerror or self.error}); "
                      f"{self.writer.message_count} messages written to {self.path} before "
                      "the failure (no summary: readers rebuild it by scanning)",
                      file=sys.stderr)
                return
            print(f"recorder: {self.writer.message_count} messages on "
                  f"{len(self.writer.topics)} topics -> {self.path}", file=sys.stderr)

    def destroy_node(self) -> None:
        self.close()
        super().destroy_node()


#: The ``recorder`` executable (slipctl.nodes.bag_entry): exits 1 when writing failed.
PROGRAM = BagProgram(
    prog="recorder",
    description="Record ROS 2 topics (raw CDR) into a rosbag2-compatible MCAP bag.",
    params=PARAMS, add_arguments=record_arguments,
    options=("output", "chunk_size", "flush_period", "compression", "discovery_period",
             "overwrite", "topics"),
    node=Recorder, finished=lambda node: node.failed.is_set(),
    failed=lambda node: node.error is not None)
parse_args, overrides, run, main = (PROGRAM.parse_args, PROGRAM.overrides, PROGRAM.run,
                                    PROGRAM.main)


if __name__ == "__main__":
    sys.exit(main())
