"""slipctl.ros.inprocess: the in-process shortcut hands each message to each reader on
the bus exactly once (its DDS copy skipped), keeps publishing the standard topic for
outside observers, queues the later nodes' deliveries behind the executor's queue and
hands nothing over from an inactive node."""

from __future__ import annotations

from typing import Any

import pytest
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

from slipctl.ros.convert import float_array_bytes, vector
from slipctl.ros.entry import make_executor
from slipctl.ros.inprocess import EXPECTED, InProcessBus, collect_young, handed, shared_qos
from slipctl.ros.managed import ManagedNode
from test.rosutil import ros_context, spin_until

TOPIC = "/toy_bus/values"


class Source(ManagedNode):
    """Publishes what :meth:`send` is given, as bytes (as the controller's nodes do)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("toy_source", **kwargs)

    def configure(self) -> None:
        self.pub = self.create_publisher(Float64MultiArray, TOPIC, 10)

    def send(self, value: float) -> None:
        self.pub.publish(float_array_bytes([value]))


class Sink(ManagedNode):
    """Keeps every value of ``TOPIC`` it takes, and where it was when it took it."""

    def __init__(self, name: str = "toy_sink", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)

    def configure(self) -> None:
        self.got: list[float] = []
        self.inside_send: list[bool] = []
        self.sending = False
        self.create_subscription(Float64MultiArray, TOPIC, self._on_value, 10, raw=True)

    def _on_value(self, msg: bytes) -> None:
        self.got.append(float(vector(msg, 1, "value")[0]))
        self.inside_send.append(self.sending)


class Outside(Node):
    """A plain subscriber, on no bus: an observer or a recorder in another process."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("toy_outside", **kwargs)
        self.got: list[float] = []
        self.create_subscription(Float64MultiArray, TOPIC,
                                 lambda m: self.got.append(float(m.data[0])), 100)


def _graph(ctx: Any, later: tuple[str, ...] = ()) -> tuple[InProcessBus, Any, Source,
                                                           Sink, Outside]:
    bus = InProcessBus(later=later)
    ex = make_executor("events", context=ctx)
    bus.executor = ex
    with bus.joining():
        source, sink = Source(context=ctx), Sink(context=ctx)
    outside = Outside(context=ctx)
    for n in (source, sink, outside):
        ex.add_node(n)
    return bus, ex, source, sink, outside


def _matched(ex: Any, source: Source, sink: Sink, outside: Outside) -> None:
    """Spin until the source's publisher reaches both subscribers (DDS discovery)."""
    assert spin_until(ex, lambda: source.pub.get_subscription_count() >= 2, timeout=10.0)



def _close(ex: Any, *nodes: Any) -> None:
    """Take ``nodes`` off ``ex``, destroy them, shut ``ex`` down."""
    for node in nodes:
        ex.remove_node(node)
        node.destroy_node()
    ex.shutdown()


def test_each_message_once_and_outside_sees_all() -> None:
    n = 50
    with ros_context() as ctx:
        bus, ex, source, sink, outside = _graph(ctx)
        try:
            _matched(ex, source, sink, outside)
            for i in range(n):
                sink.sending = True
                source.send(float(i))
                sink.sending = False
                # its DDS copy arrives and is skipped (one at a time: the sink's
                # history of 10 is not overrun, no copy lost)
                assert spin_until(ex, lambda i=i: bus.skipped == i + 1, timeout=10.0)
            assert spin_until(ex, lambda: len(outside.got) >= n, timeout=10.0)
            ex.spin_once(timeout_sec=0.2)            # any late copy would show now
            # the sink took each value once, in order, each inside the publication
            # (handed over, not delivered by DDS): n values, n handovers
            assert sink.got == [float(i) for i in range(n)]
            assert all(sink.inside_send)
            assert bus.handed == n
            # each of the sink's n DDS copies was recognised and skipped
            assert bus.skipped == n
            assert not bus.readers(TOPIC)[0].expected
            # the outside subscriber saw every message on the standard topic
            assert outside.got == [float(i) for i in range(n)]
        finally:
            _close(ex, source, sink, outside)


def test_burst_once_even_when_copies_are_lost() -> None:
    """A burst overruns the sink's DDS history (10 deep): copies are lost, yet the sink
    takes every value once (all handed over) and the outside subscriber (100 deep)
    sees them all."""
    n = 60
    with ros_context() as ctx:
        bus, ex, source, sink, outside = _graph(ctx)
        try:
            _matched(ex, source, sink, outside)
            for i in range(n):
                source.send(float(i))
            assert spin_until(ex, lambda: len(outside.got) >= n, timeout=10.0)
            ex.spin_once(timeout_sec=0.2)
            assert sink.got == [float(i) for i in range(n)]
            assert outside.got == [float(i) for i in range(n)]
            # at most the sink's history survived the burst: >= n - 10 expectations
            # wait for copies that were lost (kept at most EXPECTED)
            left = len(bus.readers(TOPIC)[0].expected)
            assert bus.skipped + left == n and bus.skipped <= 10
        finally:
            _close(ex, source, sink, outside)


def test_without_bus_as_before() -> None:
    """Nodes built outside ``joining`` have no bus: the sink takes the DDS copies."""
    with ros_context() as ctx:
        ex = make_executor("events", context=ctx)
        source, sink = Source(context=ctx), Sink(context=ctx)
        assert source.bus is None and sink.bus is None
        for node in (source, sink):
            ex.add_node(node)
        try:
            assert spin_until(ex, lambda: source.pub.get_subscription_count() >= 1,
                              timeout=10.0)
            sink.sending = True
            for i in range(5):
                source.send(float(i))
            sink.sending = False
            assert spin_until(ex, lambda: len(sink.got) >= 5, timeout=10.0)
            assert sink.got == [0.0, 1.0, 2.0, 3.0, 4.0]
            assert not any(sink.inside_send)        # taken later, from DDS
        finally:
            _close(ex, source, sink)


def test_later_node_after_the_publication_once() -> None:
    """A later node's handover is queued on the executor: it runs after the publishing
    callback, still once, and its DDS copy is skipped."""
    with ros_context() as ctx:
        bus, ex, source, sink, outside = _graph(ctx, later=("toy_sink",))
        try:
            _matched(ex, source, sink, outside)
            for i in range(10):
                sink.sending = True
                source.send(float(i))
                sink.sending = False
            assert sink.got == []                   # nothing inside the publications
            assert spin_until(ex, lambda: len(sink.got) >= 10 and bus.skipped >= 10,
                              timeout=10.0)
            ex.spin_once(timeout_sec=0.2)
            assert sink.got == [float(i) for i in range(10)]
            assert not any(sink.inside_send)
            assert bus.skipped == 10
        finally:
            _close(ex, source, sink, outside)


def test_inactive_nodes_take_and_hand_nothing() -> None:
    """Deactivated, the source hands nothing over (its lifecycle publisher is off) and
    a deactivated sink drops what it is handed (the managed gate)."""
    with ros_context() as ctx:
        bus, ex, source, sink, outside = _graph(ctx)
        try:
            _matched(ex, source, sink, outside)
            source.trigger_deactivate()
            source.send(1.0)
            assert bus.handed == 0 and sink.got == []
            source.trigger_activate()
            sink.trigger_deactivate()
            source.send(2.0)
            assert bus.handed == 1 and sink.got == []     # handed, dropped at the gate
            assert spin_until(ex, lambda: bus.skipped >= 1, timeout=10.0)
            assert spin_until(ex, lambda: outside.got == [2.0], timeout=10.0)
        finally:
            _close(ex, source, sink, outside)


def test_destroyed_reader_leaves_the_bus() -> None:
    with ros_context() as ctx:
        bus, ex, source, sink, outside = _graph(ctx)
        try:
            assert len(bus.readers(TOPIC)) == 1
            sink.trigger_deactivate()
            sink.trigger_cleanup()                     # its subscription destroyed
            assert bus.readers(TOPIC) == []
            source.send(3.0)
            assert bus.handed == 0
        finally:
            _close(ex, source, sink, outside)


class _Task:
    """An executor stand-in that keeps the tasks it is given."""

    def __init__(self) -> None:
        self.tasks: list[tuple[Any, tuple[Any, ...]]] = []

    def create_task(self, fn: Any, *args: Any) -> None:
        self.tasks.append((fn, args))


def test_expectations_counted_and_bounded() -> None:
    """Without ROS: a message handed twice skips two DDS copies, a third is news; the
    expectations of copies that never came are forgotten after EXPECTED newer ones."""
    bus = InProcessBus()
    got: list[bytes] = []
    reader = bus.reader("n", bytes, got.append)
    bus.attach(reader, "/t")
    for _ in range(2):
        bus._queue(bus._hand(bus.readers("/t"), bytes, b"same"), b"same")
    assert got == [b"same", b"same"]
    for _ in range(3):
        reader.on_dds(b"same")
    # two copies expected and skipped, the third taken: 3 deliveries in all
    assert got == [b"same"] * 3 and bus.skipped == 2
    for i in range(EXPECTED + 5):
        reader.expect(str(i).encode())
    assert len(reader.expected) == EXPECTED
    assert b"0" not in reader.expected and str(EXPECTED + 4).encode() in reader.expected


class _Publisher:
    """A stand-in for a (lifecycle) publisher: what it publishes, in order."""

    topic_name, msg_type, is_activated = "/t", bytes, True

    def __init__(self) -> None:
        self.sent: list[Any] = []

    def publish(self, msg: Any) -> None:
        self.sent.append(msg)


def test_values_handed_first_then_bytes() -> None:
    """Without ROS: a message handed as values reaches a values reader as the values,
    before its bytes are made; a bytes reader gets the bytes, and the topic the bytes
    after both; each reader skips its DDS copy; a node alone (no bus) publishes bytes."""
    bus = InProcessBus()
    order: list[Any] = []
    takes_values = bus.reader("mux", bytes, lambda m: order.append(("mux", m)), values=True)
    takes_bytes = bus.reader("obs", bytes, lambda m: order.append(("obs", m)))
    for reader in (takes_values, takes_bytes):
        bus.attach(reader, "/t")
    pub = bus.share(_Publisher())

    def encode() -> bytes:
        order.append("encoded")
        return b"v=1"

    pub.publish(handed(pub, {"v": 1.0}, encode))
    assert order == [("mux", {"v": 1.0}), "encoded", ("obs", b"v=1")]
    assert pub.sent == [b"v=1"]                            # the topic: the bytes, once
    for reader in (takes_values, takes_bytes):
        reader.on_dds(b"v=1")                              # the DDS copies: skipped
    assert len(order) == 3 and bus.skipped == 2 and bus.handed == 2
    assert handed(_Publisher(), {"v": 1.0}, lambda: b"v=1") == b"v=1"   # no bus: bytes


def test_young_collection_after_the_command() -> None:
    """The collector's pass runs after a publication on a ``collect_after`` topic once
    generation 0 holds half its threshold, and not before: the command path is not
    where it falls."""
    import gc

    old = gc.get_threshold()
    gc.set_threshold(1000, 10, 10)
    try:
        bus = InProcessBus(collect_after=("/t",))
        pub = bus.share(_Publisher())
        gc.collect()
        keep = [[] for _ in range(200)]          # 200 young lists: under half of 1000
        assert collect_young() is None and gc.get_count()[0] >= 200
        pub.publish(b"command")
        assert gc.get_count()[0] >= 200           # not due: nothing collected
        keep += [[] for _ in range(400)]          # 600 > 500: due
        pub.publish(b"command")
        # collected right after the publication: generation 0 emptied (a few objects
        # made since, by the call itself, may count)
        assert pub.sent == [b"command", b"command"] and gc.get_count()[0] < 50
        assert len(keep) == 600
    finally:
        gc.set_threshold(*old)


def test_full_collection_only_when_allowed() -> None:
    """The full pass (generation 2) runs only when the caller allows it and generation
    2's count passed its threshold; otherwise the same due state gives generation 1.
    Thresholds (10, 1, 1): after one generation-1 pass the counts are (0, 0, 1), so
    generation 2 is due at the next pass that finds generation 1 due."""
    import gc

    old = gc.get_threshold()
    gc.set_threshold(10, 1, 1)
    try:
        gc.collect()                              # counts (0, 0, 0)
        gc.collect(1)                             # counts (0, 0, 1): generation 2 due
        keep = [[] for _ in range(5)]             # 5 of 10: due at half
        gc.collect(0)                             # generation 1's count 1: due
        keep += [[] for _ in range(6)]
        assert collect_young(full=False) == 1     # not allowed: generation 1
        gc.collect(1)                             # generation 2's count past 1 again
        keep += [[] for _ in range(6)]
        gc.collect(0)
        keep += [[] for _ in range(6)]
        assert collect_young(full=True) == 2
        assert gc.get_count()[2] == 0             # the full pass reset its count
        assert len(keep) == 23
    finally:
        gc.set_threshold(*old)


def test_work_after_the_command() -> None:
    """Work queued with ``after_command`` runs once, right after the next publication on
    a ``collect_after`` topic (the publication first); a bus without one queues none."""
    bus = InProcessBus(collect_after=("/t",))
    pub = bus.share(_Publisher())
    ran: list[list[Any]] = []
    assert bus.after_command(lambda: ran.append(list(pub.sent)))
    assert ran == []
    pub.publish(b"command")
    pub.publish(b"command")
    assert ran == [[b"command"]]                  # after the first publication, once
    assert not InProcessBus().after_command(lambda: None)


def test_queued_failure_raised_by_next_delivery() -> None:
    """A later node's exception (its delivery may run in an executor task, which would
    crash the EventsExecutor of these wheels) is kept and raised by the bus's next
    delivery, once."""
    bus = InProcessBus(later=("est",))
    bus.executor = _Task()
    seen: list[bytes] = []

    def boom(msg: bytes) -> None:
        seen.append(msg)
        if msg == b"x":
            raise ValueError(msg)

    reader = bus.reader("est", bytes, boom)
    bus.attach(reader, "/t")
    reader.on_dds(b"x")                         # no other reader: runs now; kept
    assert seen == [b"x"]
    with pytest.raises(ValueError, match="x"):
        reader.on_dds(b"y")
    reader.on_dds(b"z")                         # raised once
    # y raised instead of being taken (the process stops on it, as on a callback's)
    assert seen == [b"x", b"z"]
    assert bus.run_later.__name__ == "run_later"      # the probe's hook (bench_controller)


def test_best_effort_stays_with_dds() -> None:
    assert shared_qos(10)
    assert shared_qos(QoSProfile(depth=10))
    assert not shared_qos(QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))


def test_controller_graph_on_the_bus_answers_each_odometry_once() -> None:
    """The four controller nodes on one bus, driven from outside: an outside observer
    sees, per odometry stamp answered, exactly one /cmd_vel_compensated, one
    wheel_targets and one wheel command (the standard topics still carry everything);
    each handover's DDS copy is skipped; the estimator (a later node) still estimates
    once per odometry sample."""
    from geometry_msgs.msg import TwistStamped

    from slipctl.nodes.controller import CONTROLLER_NODES, LATER
    from slipctl.ros.convert import command_tag, decode_targets, stamp_ns
    from slipctl.ros.topics import CMD_VEL_COMPENSATED, SLIP, WHEEL_COMMANDS, WHEEL_TARGETS
    from test.rosutil import Collector, spin_for
    from test.test_controller_nodes import Driver

    with ros_context() as ctx:
        bus = InProcessBus(later=LATER)
        ex = make_executor("events", context=ctx)
        bus.executor = ex
        with bus.joining():
            nodes = [factory(context=ctx) for factory in CONTROLLER_NODES]
        outside = Node("observer", context=ctx)
        driver = Driver(Node("driver", context=ctx))
        seen = {name: Collector(outside, cls, topic) for name, cls, topic in (
            ("compensated", TwistStamped, CMD_VEL_COMPENSATED),
            ("targets", Float64MultiArray, WHEEL_TARGETS),
            ("command", Float64MultiArray, WHEEL_COMMANDS),
            ("slip", Float64MultiArray, SLIP))}
        for n in (*nodes, outside, driver.node):
            ex.add_node(n)
        try:
            spin_for(ex, 1.0)                     # discovery
            sent = []
            for _ in range(60):                   # 1.2 s at 50 Hz
                driver.publish_state()
                driver.publish_cmd(0.1)
                sent.append(stamp_ns(driver.stamp))
                spin_for(ex, 0.02, step=0.005)
            spin_for(ex, 0.5)
            stamps = {
                "compensated": [stamp_ns(m.header.stamp) for m in seen["compensated"].msgs],
                "targets": [decode_targets(m).stamp_ns for m in seen["targets"].msgs],
                "command": [t for t in (command_tag(m) for m in seen["command"].msgs)
                            if t is not None and t > 0]}
            answered = set(stamps["command"])
            # nearly every period answered (the first ones may precede discovery)
            assert len(answered & set(sent)) >= 50
            for name, got in stamps.items():
                assert len(got) == len(set(got)), f"{name}: a stamp published twice"
                assert answered <= set(got) | {0}, name
            # every handover's copy came (no burst here) and was skipped, none twice
            assert bus.handed > 0 and bus.skipped == bus.handed
            # the estimator, queued after the command path, estimated each period once:
            # 60 odometry samples give at most 60 estimates, the first few none
            assert 45 <= len(seen["slip"].msgs) <= 60
        finally:
            _close(ex, *nodes, outside, driver.node)


def test_later_delivery_waits_for_the_other_readers() -> None:
    """Without ROS: a later node's DDS copy of a message waits until the other reader of
    the topic has taken the same message, then runs at once; one that came after it runs
    at once; the order of the later node's messages is kept."""
    bus = InProcessBus(later=("est",))
    bus.executor = _Task()
    order: list[str] = []
    est = bus.reader("est", bytes, lambda m: order.append(f"est {m.decode()}"))
    ik = bus.reader("ik", bytes, lambda m: order.append(f"ik {m.decode()}"))
    for r in (est, ik):
        bus.attach(r, "/odom")
    est.on_dds(b"1")                       # before the IK's copy: held
    est.on_dds(b"2")
    assert order == []
    ik.on_dds(b"1")                        # the IK took 1: est 1 goes on, 2 still waits
    assert order == ["ik 1", "est 1"]
    ik.on_dds(b"2")
    ik.on_dds(b"3")
    est.on_dds(b"3")                       # after the IK's copy: at once
    assert order == ["ik 1", "est 1", "ik 2", "est 2", "ik 3", "est 3"]


def test_later_delivery_goes_on_after_its_turns_without_the_copy() -> None:
    """A later delivery whose other reader never takes the message (its copy lost) goes
    on after TURNS turns through the executor's queue."""
    from slipctl.ros.inprocess import TURNS

    bus = InProcessBus(later=("est",))
    bus.executor = _Task()
    got: list[bytes] = []
    est = bus.reader("est", bytes, got.append)
    ik = bus.reader("ik", bytes, lambda m: None)
    for r in (est, ik):
        bus.attach(r, "/odom")
    est.on_dds(b"lost")
    turns = 0
    while not got:
        fn, args = bus.executor.tasks.pop(0)
        fn(*args)
        turns += 1
    assert got == [b"lost"] and turns == TURNS and not bus.executor.tasks
