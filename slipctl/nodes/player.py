"""``player`` node: replays a bag's serialized messages with their original timing.

``ros2 run slipctl player BAG [--rate R] [--loop] [--topics T ...] [--remap /a:=/b]
[--start-offset SEC]`` (or ``slipctl bag play ...``).  Messages are published
raw (no deserialisation) when due: ``(log_time - start - offset) / rate`` after
the start.  ``/clock`` (rosgraph_msgs/Clock) follows the bag: the bag's own
``/clock`` messages are replayed if it has them (a simulator run), else a clock
carrying the bag's receive time is published at ``clock_hz`` (a hardware run),
so nodes with ``use_sim_time`` follow the bag either way.  Either /clock is offered
with the simulator's DDS liveliness lease (:func:`slipctl.ros.freshness.clock_qos`),
so a controller notices a player that died (docs/safety.md).  Every chunk is
checked before playing: a damaged or truncated bag (or one with undecodable
parts) is refused with a line naming what was lost, unless ``allow_damaged``
(``--allow-damaged``), which plays every readable message.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from slipctl.bag.cliargs import play_arguments
from slipctl.bag.container.reader import BagReader
from slipctl.bag.playback import Timing, offered_qos, parse_remaps, replay_qos
from slipctl.core import stamps
from slipctl.core.errors import DomainError
from slipctl.nodes.bag_entry import BagProgram
from slipctl.ros.freshness import clock_qos
from slipctl.ros.msgtypes import message_class
from slipctl.ros.paramspec import NodeParameterError, ParamSpec, declare_parameters

PARAMS = (
    ParamSpec("bag", "", "bag to play (.mcap file or bag directory)", read_only=True),
    ParamSpec("rate", 1.0, "playback rate [-] (2: twice as fast)", lo=1e-3, hi=1e3,
              read_only=True),
    ParamSpec("loop", False, "start again at the end", read_only=True),
    ParamSpec("topics", [""], "topics to play; [''] or []: all", read_only=True),
    ParamSpec("remap", [""], "topic remaps /old:=/new", read_only=True),
    ParamSpec("start_offset", 0.0, "skip the first SEC seconds of the bag [s]", lo=0.0,
              hi=1e9, read_only=True),
    ParamSpec("clock", True, "publish /clock from the bag time", read_only=True),
    ParamSpec("clock_hz", 100.0, "rate of the generated /clock when the bag has none [Hz]",
              lo=1.0, hi=10000.0, read_only=True),
    ParamSpec("start_delay", 0.5, "wait before playing, for subscribers to match [s]",
              lo=0.0, hi=60.0, read_only=True),
    ParamSpec("allow_damaged", False, "play what can be read of a damaged bag (else "
              "refused)", read_only=True),
)


class Player(Node):
    """Publishes a bag's messages; :attr:`done` is set when playback ends."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("player", **kwargs)
        self.params = declare_parameters(self, PARAMS)
        if not self.params["bag"]:
            raise NodeParameterError("player: no bag given (parameter 'bag' or BAG argument)")
        try:
            self.reader = BagReader(self.params["bag"])
            self.remaps = parse_remaps([r for r in self.params["remap"] if r])
        except (DomainError, OSError) as exc:
            raise NodeParameterError(f"player: {exc}") from None
        self.reader.verify()
        if self.reader.problems and not self.params["allow_damaged"]:
            problems = "; ".join(self.reader.problems)
            self.reader.close()
            raise NodeParameterError(
                f"player: {self.reader.path}: {problems} (--allow-damaged, or -p "
                "allow_damaged:=true, plays what can be read)")
        for prob in self.reader.problems:
            self.get_logger().warning(f"{self.reader.path}: {prob}")
        chans = self.reader.topics()
        chosen = {t for t in self.params["topics"] if t}
        missing = chosen - set(chans)
        if missing:
            raise NodeParameterError(f"player: topics not in the bag: {sorted(missing)}")
        self.play_topics = sorted(chosen or set(chans))
        self.has_clock = "/clock" in self.play_topics  # else a clock is generated
        self.pubs: dict[str, Any] = {}
        for topic in self.play_topics:
            ch = chans[topic]
            type_name = self.reader.type_of(ch)
            try:
                cls = message_class(type_name)
            except (ImportError, AttributeError, ValueError):
                self.get_logger().warning(f"{topic}: type {type_name} not installed, skipped")
                continue
            rel, dur = replay_qos(offered_qos(ch.metadata.get("offered_qos_profiles", "")))
            qos = QoSProfile(
                depth=100,
                reliability=ReliabilityPolicy.RELIABLE if rel == "reliable"
                else ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL if dur == "transient_local"
                else DurabilityPolicy.VOLATILE)
            if topic == "/clock":      # with a liveliness lease, as a simulator's
                lease = clock_qos()
                qos.liveliness = lease.liveliness
                qos.liveliness_lease_duration = lease.liveliness_lease_duration
            self.pubs[topic] = self.create_publisher(cls, self.remaps.get(topic, topic), qos)
        self.clock_pub = None
        if self.params["clock"] and not self.has_clock:
            from rosgraph_msgs.msg import Clock

            self.clock_pub = self.create_publisher(Clock, "/clock", clock_qos())
        self.published: dict[str, int] = dict.fromkeys(self.pubs, 0)
        self.done = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._play, name="bag-player", daemon=True)
        self._thread.start()

    def _play(self) -> None:
        try:
            if self._stop.wait(float(self.params["start_delay"])):
                return
            while True:
                self._play_once()
                if not self.params["loop"] or self._stop.is_set():
                    break
        except Exception as exc:  # never let the thread die silently
            self.get_logger().error(f"playback failed: {exc}")
        finally:
            self.done.set()

    def _play_once(self) -> None:
        from rosgraph_msgs.msg import Clock

        timing = Timing(self.reader.stats.start, time.monotonic(), float(self.params["rate"]),
                        float(self.params["start_offset"]))
        clock_period = 1e9 / float(self.params["clock_hz"])
        next_clock = float(timing.first_ns)
        for m in self.reader.messages(list(self.pubs)):
            if m.log_time < timing.first_ns:
                continue
            if self.clock_pub is not None:  # generated clock up to this message
                while next_clock <= m.log_time:
                    if not self._sleep_until(timing.due(next_clock)):
                        return
                    c = Clock()
                    c.clock.sec, c.clock.nanosec = stamps.from_ns(int(next_clock))
                    self.clock_pub.publish(c)
                    next_clock += clock_period
            if not self._sleep_until(timing.due(m.log_time)):
                return
            self.pubs[m.channel.topic].publish(m.data)
            self.published[m.channel.topic] += 1

    def _sleep_until(self, due: float) -> bool:
        """Sleep until ``due`` (monotonic [s]); False if stopped meanwhile."""
        while True:
            left = due - time.monotonic()
            if self._stop.is_set():
                return False
            if left <= 0:
                return True
            if left > 0.002:
                self._stop.wait(left - 0.001)
            # the last millisecond: yield without sleeping past the due time
            else:
                time.sleep(0)

    def stop(self) -> None:
        """Stop playback (idempotent)."""
        self._stop.set()
        self._thread.join(timeout=5.0)

    def destroy_node(self) -> None:
        self.stop()
        self.reader.close()
        super().destroy_node()


#: The ``player`` executable (slipctl.nodes.bag_entry): exits when playback ends.
PROGRAM = BagProgram(
    prog="player", description="Replay a rosbag2 MCAP bag with its original timing.",
    params=PARAMS, add_arguments=play_arguments,
    options=("bag", "rate", "loop", "topics", "remap", "start_offset", "clock_hz",
             "start_delay", "allow_damaged"),
    negations={"no_clock": "clock"},
    node=Player, finished=lambda node: node.done.is_set(), executor="single")
parse_args, overrides, run, main = (PROGRAM.parse_args, PROGRAM.overrides, PROGRAM.run,
                                    PROGRAM.main)


if __name__ == "__main__":
    sys.exit(main())
