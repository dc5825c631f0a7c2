"""One reader per process and sensor topic, drained off the executor
(slipctl.ros.shared_intake): a flood of copies on /odom and /joint_states costs the
controller's nodes no callback and no executor event per copy, every genuine sample is
still a period, handed to the nodes in their executor's thread in arrival order, the
queues are bounded and the drops counted.  Counts, not times: the rates under a flood
are benchmarks/bench_flood.py's (docs/BENCHMARKS.md)."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from typing import Any, cast

import pytest
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from slipctl.core.health import Level
from slipctl.nodes.inverse_kinematics import InverseKinematicsNode
from slipctl.nodes.slip_estimator import SlipEstimatorNode
from slipctl.nodes.velocity_compensator import VelocityCompensatorNode
from slipctl.ros import shared_intake
from slipctl.ros.shared_intake import SensorHub, SensorTaps, SharedReader, tap_sensor
from test.rosutil import Collector, make_executor, ros_context, spin_for, spin_until
from test.test_controller_nodes import ROVER

SAMPLES = 8          # genuine periods after the first
COPIES = 150         # copies of the first sample after each (below the reader's depth)


@pytest.fixture
def ctx(monkeypatch: pytest.MonkeyPatch) -> Iterator[Context]:
    monkeypatch.setenv("SLIPCTL_SHARED_INTAKE", "always")     # the hub from the start
    with ros_context() as c:
        yield c


def hub_of(ctx: Context) -> SensorHub | None:
    return next((h for h in shared_intake.hubs() if h.context is ctx), None)


def readers(ctx: Context) -> dict[str, SharedReader]:
    hub = hub_of(ctx)
    return {} if hub is None else {r.topic: r for r in hub.readers()}


def sample(probe: Node, k: int) -> tuple[Odometry, JointState]:
    """The k-th period's odometry and joint states, stamped 10 ms apart."""
    stamp = probe.get_clock().now().to_msg()
    stamp.sec, stamp.nanosec = 1000 + k // 100, (k % 100) * 10_000_000
    o = Odometry()
    o.header.stamp = stamp
    o.pose.pose.orientation.w = 1.0
    j = JointState()
    j.header.stamp = stamp
    j.name = [*ROVER.wheel_joints, *ROVER.steering_joints, *ROVER.roles.passive_joints]
    j.position = [0.0] * 10
    j.velocity = [0.0] * 10
    j.effort = [0.0] * 10
    return o, j


def matched(pub: object, n: int, timeout: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout
    while pub.get_subscription_count() != n and time.monotonic() < deadline:  # type: ignore[attr-defined]
        time.sleep(0.01)
    return pub.get_subscription_count() == n  # type: ignore[attr-defined]


def controller_graph(ctx: Context) -> tuple[list[Any], Node, Collector, Any, Any, Any]:
    """The slip estimator, the IK and the compensator, a probe with the compensator's
    output collected and publishers of /odom and /joint_states, and an executor of all
    four."""
    nodes = [SlipEstimatorNode(context=ctx), InverseKinematicsNode(context=ctx),
             VelocityCompensatorNode(context=ctx)]
    probe = Node("probe", context=ctx)
    out = Collector(probe, TwistStamped, "/cmd_vel_compensated")
    odom = probe.create_publisher(Odometry, "/odom", 10)
    joints = probe.create_publisher(JointState, "/joint_states", 10)
    return nodes, probe, out, odom, joints, make_executor(ctx, *nodes, probe)


def test_the_controllers_nodes_share_one_reader_per_sensor_topic(ctx: Context) -> None:
    nodes = [SlipEstimatorNode(context=ctx), InverseKinematicsNode(context=ctx),
             VelocityCompensatorNode(context=ctx)]
    got = readers(ctx)
    assert set(got) == {"/odom", "/joint_states"}
    # three nodes read /odom and two /joint_states, through one reader each
    assert len(got["/odom"].taps) == 3 and len(got["/joint_states"].taps) == 2
    # no executor sees the readers: no event and no callback per message
    for n in nodes:
        assert not {"/odom", "/joint_states"} & {s.topic_name for s in n.subscriptions}
    probe = Node("probe", context=ctx)
    # one subscription in the graph for the three nodes
    assert matched(probe.create_publisher(Odometry, "/odom", 10), 1)
    for n in nodes:
        n.destroy_node()
    # the last tap gone, the hub stopped: its thread, readers and node
    assert hub_of(ctx) is None and readers(ctx) == {}


def test_a_copy_flood_on_odom_and_joint_states_does_not_starve_the_periods(
        ctx: Context) -> None:
    nodes, probe, out, odom, joints, ex = controller_graph(ctx)
    got = readers(ctx)
    assert matched(odom, 1) and matched(joints, 1)
    # the bytes a relay repeats (a message object serialized again may differ in its
    # padding bytes: not an exact copy)
    stale_o, stale_j = (serialize_message(m) for m in sample(probe, 0))
    odom.publish(stale_o)
    joints.publish(stale_j)
    sent = 1
    assert spin_until(ex, lambda: len(out.msgs) == 1)
    longest = 0
    for k in range(1, SAMPLES + 1):
        o, j = sample(probe, k)
        odom.publish(o)
        joints.publish(j)
        for _ in range(COPIES):            # a stuck relay repeating the first sample
            odom.publish(stale_o)
            joints.publish(stale_j)
        sent += 1 + COPIES

        def taken(k: int = k) -> bool:
            nonlocal longest
            longest = max([longest, *(len(t.queue) for r in got.values() for t in r.taps)])
            return len(out.msgs) == k + 1 and all(r.news == k + 1 for r in got.values())
        # each burst's genuine sample through before the next burst
        assert spin_until(ex, taken, timeout=10.0), (
            k, len(out.msgs), {t: (r.taken, r.news, r.copies, r.overruns,
                                   [(len(x.queue), x.delivered, x.dropped) for x in r.taps])
                               for t, r in got.items()}, sent)
    spin_for(ex, 0.3)
    # one compensator step per genuine sample, none per copy: 1 + SAMPLES, in order
    assert len(out.msgs) == 1 + SAMPLES
    assert [m.header.stamp.nanosec for m in out.msgs] == [
        k * 10_000_000 for k in range(SAMPLES + 1)]
    for r in got.values():
        # every message taken is news or a counted copy; the copies are nearly all of
        # SAMPLES x COPIES (a loaded machine's middleware may lose a few of a burst to
        # the publisher's KEEP_LAST 10 history: copies, never taken)
        assert r.copies + r.news == r.taken <= sent
        assert r.copies >= 0.9 * SAMPLES * COPIES
        # the news queued once per genuine sample, and each
        # tap handed every one of them with none dropped
        # (an overrun, DEPTH takes in a row, depends on the machine keeping up with the
        # bursts: counted, not asserted here; test_an_overrun_is_counted)
        assert r.news == 1 + SAMPLES
        assert all(t.delivered == 1 + SAMPLES and t.dropped == 0 for t in r.taps)
    # what waits in the nodes' queues is the news only: at most the 2 genuine messages
    # of one burst per tap, never the copies
    assert longest <= 2
    # the copies said on /diagnostics (a WARN per topic, the counts as values)
    # (a board of its own: the node's own refreshes take the counts once a period)
    board = SensorTaps()
    board.taps = nodes[2].sensor_intake.taps
    statuses = {c: (lv, v) for c, lv, _, v in board.health_statuses()}
    assert statuses["sensor intake /odom"][0] is Level.WARN
    assert statuses["sensor intake /odom"][1]["copies_dropped"] == got["/odom"].copies
    # nothing new since: OK again
    assert board.health_statuses()[0][1] is Level.OK


class _Taken:
    """A reader's subscription that hands out ``n`` distinct messages, then None."""

    def __init__(self, n: int) -> None:
        self.left = list(range(n))

    def take_message(self, _kind: Any, _raw: bool) -> tuple[bytes, dict[str, int]] | None:
        if not self.left:
            return None
        k = self.left.pop(0)
        return k.to_bytes(4, "little"), {"received_timestamp": k}


def test_an_overrun_is_counted(ctx: Context) -> None:
    """DEPTH takes in a row without the history found empty count one overrun (the
    middleware may have replaced messages unseen); DEPTH - 1 and then an empty take
    count none, and the empty take starts the count again."""
    from slipctl.ros.shared_intake import DEPTH

    reader = SharedReader(cast(Any, None), Node("r", context=ctx), Odometry, "/odom")
    reader.sub = _Taken(DEPTH - 1)
    news: list[Any] = []
    while reader.drain(news):
        pass
    assert reader.overruns == 0 and reader.taken == DEPTH - 1 == len(news)
    reader.sub = _Taken(DEPTH - 1)             # the count restarted by the empty take:
    while reader.drain(news):                  # 2 DEPTH - 2 in all, none in a row
        pass
    assert reader.overruns == 0 and reader.taken == 2 * DEPTH - 2
    reader.sub = _Taken(DEPTH)
    while reader.drain(news):
        pass
    assert reader.overruns == 1 and reader.taken == 3 * DEPTH - 2
    reader.destroy()


def test_a_queue_is_bounded_and_its_overflow_counted(ctx: Context) -> None:
    node = Node("alone", context=ctx)
    seen: list[bytes] = []
    tap = tap_sensor(node, Odometry, "/odom", seen.append, depth=2)
    probe = Node("probe", context=ctx)
    pub = probe.create_publisher(Odometry, "/odom", 10)
    assert matched(pub, 1)
    msgs = [serialize_message(sample(probe, k)[0]) for k in range(5)]
    for m in msgs:
        pub.publish(m)
    deadline = time.monotonic() + 5.0
    while tap.reader.news < 5 and time.monotonic() < deadline:
        time.sleep(0.01)
    # taken, but nothing spins the node: nothing called; the queue (depth 2) keeps the
    # two newest and counts the three it dropped
    assert tap.reader.news == 5 and seen == [] and len(tap.queue) == 2 and tap.dropped == 3
    ex = make_executor(ctx, node)
    pub.publish(serialize_message(sample(probe, 5)[0]))      # the next one wakes it
    assert spin_until(ex, lambda: len(seen) == 2)
    spin_for(ex, 0.1)
    # the newest two, in order (the 6th pushed out the 4th: 4 dropped)
    assert seen == [msgs[4], serialize_message(sample(probe, 5)[0])] and tap.dropped == 4
    tap.destroy()
    assert hub_of(ctx) is None


def test_each_message_reaches_the_command_path_before_the_later_nodes(
        ctx: Context) -> None:
    node = Node("n", context=ctx)
    order: list[tuple[str, bytes]] = []
    # made first, but later: after the others for each message
    taps = [tap_sensor(node, Odometry, "/odom", lambda m: order.append(("late", m)), 10,
                       later=True),
            tap_sensor(node, Odometry, "/odom", lambda m: order.append(("a", m)), 10),
            tap_sensor(node, JointState, "/joint_states",
                       lambda m: order.append(("j", m)), 10)]
    probe = Node("probe", context=ctx)
    odom = probe.create_publisher(Odometry, "/odom", 10)
    joints = probe.create_publisher(JointState, "/joint_states", 10)
    assert matched(odom, 1) and matched(joints, 1)
    ex = EventsExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(probe)
    sent = []
    for k in range(3):
        o, j = (serialize_message(m) for m in sample(probe, k))
        odom.publish(o)
        time.sleep(0.005)            # arrival order: odometry, then the joints
        joints.publish(j)
        time.sleep(0.005)
        sent += [("a", o), ("j", j)]
    # all six arrived before the executor spins: one burst
    hub = hub_of(ctx)
    assert hub is not None
    deadline = time.monotonic() + 5.0
    while sum(r.news for r in hub.readers()) < 6 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert spin_until(ex, lambda: len(order) == 9)
    # the command path's taps first, every message in arrival order, then the later
    # tap's messages in arrival order
    assert order == sent + [("late", m) for name, m in sent if name == "a"]
    for t in taps:
        t.destroy()
    ex.shutdown()


def test_a_callbacks_exception_ends_the_spin_as_a_callbacks_does(ctx: Context) -> None:
    node = Node("n", context=ctx)

    def boom(_msg: bytes) -> None:
        raise ZeroDivisionError("a defect in a node")
    tap = tap_sensor(node, Odometry, "/odom", boom, 10)
    probe = Node("probe", context=ctx)
    pub = probe.create_publisher(Odometry, "/odom", 10)
    assert matched(pub, 1)
    ex = EventsExecutor(context=ctx)        # out of a task it would crash this executor
    ex.add_node(node)
    threading.Timer(0.1, pub.publish, (serialize_message(sample(probe, 1)[0]),)).start()
    with pytest.raises(ZeroDivisionError, match="a defect"):
        spin_for(ex, 3.0)
    tap.destroy()
    ex.shutdown()


def test_one_nodes_cleanup_leaves_the_others_reading(ctx: Context) -> None:
    comp = VelocityCompensatorNode(context=ctx)
    ik = InverseKinematicsNode(context=ctx)
    assert len(readers(ctx)["/odom"].taps) == 2
    assert comp.trigger_deactivate() is not None and comp.trigger_cleanup() is not None
    # the compensator's tap destroyed with what configure made; the IK's reads on
    assert len(readers(ctx)["/odom"].taps) == 1 and comp._made == []
    assert comp.sensor_intake.taps == []
    ik.destroy_node()
    assert hub_of(ctx) is None


def test_off_a_subscription_per_node(ctx: Context, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SLIPCTL_SHARED_INTAKE", "0")
    comp = VelocityCompensatorNode(context=ctx)
    assert hub_of(ctx) is None
    assert "/odom" in {s.topic_name for s in comp.subscriptions}
    comp.destroy_node()
