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
from typing import Any

from rclpy.node import Node

from slipctl.bag.cliargs import record_arguments
from slipctl.bag.container.queued import QueuedWriter
from slipctl.bag.container.writer import BagWriter, WriterError
from slipctl.bag.recording import adapt_qos, bag_file, existing_bag, offered, records_topic
from slipctl.nodes.bag_entry import BagProgram
from slipctl.ros.msgtypes import message_class
from slipctl.ros.paramspec import NodeParameterError, ParamSpec, declare_parameters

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
    """Records topics raw into a :class:`BagWriter`, written by a
    :class:`~slipctl.bag.container.queued.QueuedWriter`."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("recorder", **kwargs)
        self.params = declare_parameters(self, PARAMS, self._on_change)
        path, as_dir = bag_file(self.params["output"])
        old = existing_bag(path, as_dir)
        if old is not None and not self.params["overwrite"]:
            raise NodeParameterError(
                f"recorder: {old} exists; refusing to overwrite it (--overwrite, or "
                "-p overwrite:=true, replaces it)")
        try:
            writer = BagWriter(path, chunk_size=int(self.params["chunk_size"]),
                               compression=str(self.params["compression"]).lower(),
                               metadata_yaml=as_dir)
        except (OSError, WriterError) as exc:
            raise NodeParameterError(f"recorder: cannot write {path}: {exc}") from None
        self.path = path
        self._bag = QueuedWriter(writer, float(self.params["flush_period"]),
                                 self.get_logger().error)
        self.writer, self.failed = writer, self._bag.failed
        self.selection = {t for t in self.params["topics"] if t}
        self._subs: dict[str, Any] = {}
        self._skipped: set[str] = set()
        self.discover()
        self._discovery = self.create_timer(float(self.params["discovery_period"]), self.discover)
        self.get_logger().info(
            f"recording {'all topics' if not self.selection else sorted(self.selection)} "
            f"to {path}")

    @property
    def error(self) -> OSError | None:
        """The write error that stopped recording (None while recording works)."""
        return self._bag.error

    def _on_change(self, changed: dict[str, Any]) -> None:
        self.params.update(changed)
        self._bag.flush_period = float(self.params["flush_period"])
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
            if (topic in self._subs or topic in self._skipped
                    or not records_topic(topic, self.selection)):
                continue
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
            offers = [offered(p.qos_profile) for p in pubs]
            if not self._bag.add_topic(topic, type_name, offers):
                return                              # recording stopped
            qos = adapt_qos(offers, int(self.params["queue_depth"]))
            # one-argument callback: rclpy.experimental.EventsExecutor rejects callbacks
            # that take a MessageInfo (SystemError), so the source timestamp is not
            # available; the publish time is recorded as the receive time
            self._subs[topic] = self.create_subscription(
                cls, topic, self._bag.callback(topic), qos, raw=True)
            self.get_logger().info(f"subscribed {topic} [{type_name}] "
                                   f"({qos.reliability.name.lower()})")

    def counts(self) -> dict[str, int]:
        """Messages recorded per topic."""
        return self.writer.counts()

    def close(self) -> None:
        """Finish the bag (summary, metadata record, metadata.yaml); idempotent."""
        said = self._bag.close()
        if said is not None:
            print(f"recorder: {said}", file=sys.stderr)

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
