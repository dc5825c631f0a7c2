"""A sensor topic's shared reader woken by the nodes' doorbells while quiet, by the
hub's thread during a flood of copies (slipctl.ros.sensor_guard): the guard engages on
a flood and lets go once the copies stop, and across both switches every genuine sample
reaches each node once, in order.  Counts, not times: the latency and the rates under
a flood are the benchmarks' (benchmarks/bench_controller.py, bench_flood.py:
docs/BENCHMARKS.md)."""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.node import Node
from rclpy.serialization import serialize_message

from slipctl.core.health import Level
from slipctl.nodes.inverse_kinematics import InverseKinematicsNode
from slipctl.nodes.slip_estimator import SlipEstimatorNode
from slipctl.nodes.velocity_compensator import VelocityCompensatorNode
from slipctl.ros import shared_intake
from slipctl.ros.sensor_guard import GuardedSensor
from slipctl.ros.shared_intake import FLOOD_COPIES, SensorHub, SensorTaps
from test.rosutil import make_executor, ros_context, spin_for, spin_until
from test.test_shared_intake import controller_graph, sample


@pytest.fixture
def ctx(monkeypatch: pytest.MonkeyPatch) -> Iterator[Context]:
    monkeypatch.delenv("SLIPCTL_SHARED_INTAKE", raising=False)     # the default: guard
    monkeypatch.setattr(shared_intake, "QUIET", 0.3)                 # a short test
    with ros_context() as c:
        yield c


def hub_of(ctx: Context) -> SensorHub | None:
    return next((h for h in shared_intake.hubs() if h.context is ctx), None)


def guards(node: object, topic: str = "/odom") -> list[GuardedSensor]:
    return [t for t in node.sensor_intake.taps  # type: ignore[attr-defined]
            if isinstance(t, GuardedSensor) and t.reader.topic == topic]


def wait_readers(probe: Node, topic: str, nodes: list[Node], timeout: float = 10.0) -> bool:
    """Whether ``topic`` comes to have a subscription of each of these nodes, by name
    (a lingering participant of another test in the domain may hold the same names
    too: more than one of a name is no failure)."""
    want = {n.get_name() for n in nodes}
    deadline = time.monotonic() + timeout
    while True:
        got = {i.node_name for i in probe.get_subscriptions_info_by_topic(topic)}
        if want <= got or time.monotonic() > deadline:
            return want <= got
        time.sleep(0.02)


def own_topics(node: Node) -> set[str]:
    return {s.topic_name for s in node.subscriptions}


def test_quiet_topics_wake_the_nodes_by_doorbells(ctx: Context) -> None:
    nodes = [SlipEstimatorNode(context=ctx), InverseKinematicsNode(context=ctx),
             VelocityCompensatorNode(context=ctx)]
    hub = hub_of(ctx)
    assert hub is not None
    got = {r.topic: r for r in hub.readers()}
    # one shared reader per topic, a doorbell per node
    assert set(got) == {"/odom", "/joint_states"}
    assert got["/odom"].bells == 3 and got["/joint_states"].bells == 2
    for n in nodes:
        assert "/odom" in own_topics(n)
        assert all(not g.guarded for g in guards(n))
    probe = Node("probe", context=ctx)
    odom = probe.create_publisher(Odometry, "/odom", 10)
    # the graph: the three doorbells and the shared reader (its hidden node)
    assert wait_readers(probe, "/odom", [*nodes, hub._node])
    # until a doorbell rang the hub's thread waits on the reader; after, it does not
    assert not got["/odom"].woken_by_bells
    ex = make_executor(ctx, *nodes, probe)
    odom.publish(sample(probe, 1)[0])
    assert spin_until(ex, lambda: got["/odom"].woken_by_bells)
    assert got["/odom"].news == 1 and got["/odom"].floods == 0
    for n in nodes:
        n.destroy_node()
    assert hub_of(ctx) is None


def test_a_flood_engages_the_guard_and_its_end_lets_go_with_every_sample_once(
        ctx: Context) -> None:
    nodes, probe, out, odom, joints, ex = controller_graph(ctx)
    comp = nodes[2]
    hub = hub_of(ctx)
    assert hub is not None
    assert wait_readers(probe, "/odom", [*nodes, hub._node])
    assert wait_readers(probe, "/joint_states", [*nodes[:2], hub._node])
    stale = serialize_message(sample(probe, 0)[0])
    k = 0

    def period(copies: int = 0) -> None:
        """The next genuine sample (each a compensator step), then ``copies`` copies
        of the first (a stuck relay)."""
        nonlocal k
        o, j = sample(probe, k)
        odom.publish(o)
        joints.publish(j)
        for _ in range(copies):
            odom.publish(stale)
        k += 1
        assert spin_until(ex, lambda: len(out.msgs) == k, timeout=10.0), (k, len(out.msgs))

    odom.publish(stale)                        # the first sample: the copies' original
    joints.publish(serialize_message(sample(probe, 0)[1]))
    k = 1
    assert spin_until(ex, lambda: len(out.msgs) == 1)
    for _ in range(3):
        period()
    assert not guards(comp)[0].guarded and guards(comp)[0].engaged == 0
    # a flood: 2 x FLOOD_COPIES copies after each of 4 samples
    for _ in range(4):
        period(2 * FLOOD_COPIES)
    spin_for(ex, 0.1)
    odom_reader = guards(comp)[0].reader
    assert odom_reader.flooding and odom_reader.floods == 1
    for n in nodes:
        g = guards(n)[0]
        # each doorbell destroyed at its next ring (once: the first burst)
        assert g.engaged == 1 and g.guarded and "/odom" not in own_topics(n), n.get_name()
    # the copies said on /diagnostics, with the guard's state
    board = SensorTaps()
    board.taps = comp.sensor_intake.taps
    status = {c: (lv, text, v) for c, lv, text, v in board.health_statuses()}
    level, text, values = status["sensor intake /odom"]
    assert level is Level.WARN and "flood guard engaged" in text and values["guarded"]
    # quiet again: past QUIET (0.3 s) without a copy, a doorbell per node again, and
    # once one rang the hub's thread lets go of the reader
    for _ in range(50):
        period()
        if odom_reader.woken_by_bells and not any(g.guarded for n in nodes
                                                  for g in guards(n)):
            break
        spin_for(ex, 0.02)
    assert not odom_reader.flooding and odom_reader.woken_by_bells
    for n in nodes:
        assert not guards(n)[0].guarded and "/odom" in own_topics(n), n.get_name()
    for _ in range(3):
        period()
    # every genuine sample one compensator step, in order, none twice, none lost
    # (the copies never a step: they would repeat the first stamp)
    assert [m.header.stamp.nanosec for m in out.msgs] == [
        i * 10_000_000 for i in range(k)]
    # the slip estimator (a later node) took each sample once as well
    assert guards(nodes[0])[0].tap.delivered == k == odom_reader.news
    for n in nodes:
        n.destroy_node()
    assert hub_of(ctx) is None
