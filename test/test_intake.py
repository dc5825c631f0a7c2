"""Inputs a runaway publisher cannot turn into a backlog (slipctl.ros.intake): the
newest /cmd_vel is taken per period however many stale ones came before it, the
middleware keeps one, and exact copies of sensor messages are dropped undecoded.
The rates under a flood are benchmarks/bench_flood.py's (docs/BENCHMARKS.md)."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator

import pytest
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message

from slipctl.nodes.inverse_kinematics import InverseKinematicsNode
from slipctl.nodes.velocity_compensator import VelocityCompensatorNode
from slipctl.nodes.wheel_command_mux import WheelCommandMuxNode
from slipctl.ros import cdr
from slipctl.ros.convert import WATCHDOG, decode_command
from slipctl.ros.intake import CopyFilter, LatestIntake, drop_copies
from test.rosutil import Collector, make_executor, ros_context, spin_until
from test.test_controller_nodes import TARGETS, MuxRig

STALE, LATEST = 0.1, 0.3          # /cmd_vel [m/s] of the flood and of the last message
FLOOD = 2000


@pytest.fixture
def ctx() -> Iterator[Context]:
    with ros_context() as c:
        yield c


def twist(v: float) -> Twist:
    t = Twist()
    t.linear.x = v
    return t


def flood(node: Node, until_matched: Callable[[], bool]) -> None:
    """FLOOD stale /cmd_vel, then one LATEST, once a subscriber is matched."""
    pub = node.create_publisher(Twist, "/cmd_vel", 10)
    deadline = time.monotonic() + 10.0
    while pub.get_subscription_count() == 0 or not until_matched():
        assert time.monotonic() < deadline, "no /cmd_vel subscriber matched"
        time.sleep(0.01)
    stale = serialize_message(twist(STALE))
    for _ in range(FLOOD):
        pub.publish(stale)
    pub.publish(twist(LATEST))


def wait_take(intake: LatestIntake) -> list[float]:
    """The v of every take until the latest one (10 s at most)."""
    got: list[float] = []
    deadline = time.monotonic() + 10.0
    while (not got or got[-1] != LATEST) and time.monotonic() < deadline:
        raw = intake.take()
        if raw is not None:
            values = cdr.twist(raw)
            assert values is not None
            got.append(values[0])
        time.sleep(0.005)
    return got


def test_a_flood_of_stale_commands_does_not_hide_the_latest(ctx: Context) -> None:
    node = Node("intake", context=ctx)
    intake = LatestIntake(node, Twist, "/cmd_vel")
    flood(node, lambda: True)
    got = wait_take(intake)
    assert got and got[-1] == LATEST
    # each take drains the middleware's one slot: nothing left behind the latest, and
    # never more than one message held (depth 1: the flood overwrote the rest)
    assert intake.take() is None
    assert intake.skipped == 0
    assert intake.taken == len(got) < FLOOD
    # no executor sees it: no event, no callback per message
    assert "/cmd_vel" not in [s.topic_name for s in node.subscriptions]
    intake.destroy()
    assert intake.take() is None


def test_a_command_older_than_max_age_is_not_news(ctx: Context) -> None:
    node = Node("intake", context=ctx)
    intake = LatestIntake(node, Twist, "/cmd_vel")
    flood(node, lambda: True)
    time.sleep(0.3)
    # received at least 0.3 s ago: with max_age 0.1 s it is taken (gone) but not given
    assert intake.take(max_age=0.1) is None
    assert intake.taken == 1 and intake.take() is None


@pytest.mark.parametrize("cls", [InverseKinematicsNode, VelocityCompensatorNode,
                                 WheelCommandMuxNode])
def test_controller_nodes_take_cmd_vel_per_period(ctx: Context, cls: type[Node]) -> None:
    node = cls(context=ctx)
    assert "/cmd_vel" not in [s.topic_name for s in node.subscriptions]


def test_compensator_steps_on_the_newest_command_after_a_flood(ctx: Context) -> None:
    # the law before issue 28's ramp: the first step passes v_d through at once
    comp = VelocityCompensatorNode(context=ctx, parameter_overrides=[
        Parameter("enabled", value=False), Parameter("ramp_rate", value=0.0),
        Parameter("filter_reference", value=False)])
    probe = Node("probe", context=ctx)
    out = Collector(probe, TwistStamped, "/cmd_vel_compensated")
    odom = probe.create_publisher(Odometry, "/odom", 10)
    ex = make_executor(ctx, comp, probe)
    flood(probe, lambda: odom.get_subscription_count() > 0)
    time.sleep(0.2)                          # the flood delivered (nothing spins meanwhile)
    o = Odometry()
    o.pose.pose.orientation.w = 1.0
    o.header.stamp = probe.get_clock().now().to_msg()
    odom.publish(o)
    assert spin_until(ex, lambda: len(out.msgs) >= 1)
    # passthrough (enabled false): v_c = v_d of the newest /cmd_vel, not a stale one
    assert out.msgs[-1].twist.linear.x == pytest.approx(LATEST)


def test_compensator_triggered_by_cmd_vel_subscribes_to_it(ctx: Context) -> None:
    comp = VelocityCompensatorNode(context=ctx,
                                   parameter_overrides=[Parameter("trigger", value="cmd_vel")])
    assert "/cmd_vel" in [s.topic_name for s in comp.subscriptions]
    comp.set_parameters([Parameter("trigger", value="odom")])
    assert "/cmd_vel" not in [s.topic_name for s in comp.subscriptions]


def test_the_mux_stops_on_a_zero_cmd_vel_after_a_flood_without_waiting_for_targets(
        ctx: Context) -> None:
    # a 2 s targets timeout: the stop below cannot be the watchdog's "no targets"
    rig = MuxRig(ctx, "M2", alpha_max=10000.0, input_timeout=2.0)
    rig.step(TARGETS, n=5)
    # M2 drives: the nominal IK's v_i / r_s, not zero
    assert any(x != 0.0 for x in rig.wheels.msgs[-1].data)
    pub = rig.probe.create_publisher(Twist, "/cmd_vel", 10)
    go = serialize_message(twist(STALE))
    for _ in range(FLOOD):                 # a runaway teleop, then its stop
        pub.publish(go)
    n = len(rig.wheels.msgs)
    pub.publish(twist(0.0))
    # the zero taken by the mux's poll (no targets sent meanwhile): a zero command
    # tagged by the watchdog, long before the targets are 2 s old
    assert spin_until(rig.ex, lambda: any(
        decode_command(m)[0] == WATCHDOG and not any(m.data)
        for m in rig.wheels.msgs[n:]), timeout=1.0)
    # and the standstill holds: fresh targets are answered with zero wheel speeds
    rig.step(TARGETS, n=3)
    assert not any(rig.wheels.msgs[-1].data)


def test_a_managed_node_destroys_its_intake_at_cleanup(ctx: Context) -> None:
    comp = VelocityCompensatorNode(context=ctx)
    intake = comp._cmd
    assert comp.trigger_deactivate() is not None and comp.trigger_cleanup() is not None
    # cleanup destroyed what configure made, the intake among them: nothing taken
    assert intake._sub is None and intake.take() is None
    assert comp._made == []


def test_the_compensator_switching_trigger_leaves_configure_owning_what_exists(
        ctx: Context) -> None:
    comp = VelocityCompensatorNode(context=ctx)
    for trigger in ("cmd_vel", "odom", "cmd_vel", "odom"):
        assert comp.set_parameters([Parameter("trigger", value=trigger)])[0].successful
    made = [e for _, e in comp._made]
    # every entity configure (or a trigger change since) made still exists, once
    assert all(s in comp.subscriptions for k, s in comp._made if k == "subscription")
    assert len(made) == len({id(e) for e in made})
    assert "/cmd_vel" not in [s.topic_name for s in comp.subscriptions]


def test_a_stale_odometry_message_repeated_is_not_a_step(ctx: Context) -> None:
    comp = VelocityCompensatorNode(context=ctx)
    probe = Node("probe", context=ctx)
    out = Collector(probe, TwistStamped, "/cmd_vel_compensated")
    odom = probe.create_publisher(Odometry, "/odom", 10)
    ex = make_executor(ctx, comp, probe)
    o = Odometry()
    o.pose.pose.orientation.w = 1.0
    o.header.stamp = probe.get_clock().now().to_msg()
    stale = serialize_message(o)
    # the next sample, 10 ms on
    o.header.stamp.nanosec = (o.header.stamp.nanosec + 10_000_000) % 1_000_000_000
    assert spin_until(ex, lambda: odom.get_subscription_count() > 0)
    odom.publish(stale)
    odom.publish(o)
    for _ in range(5):          # the first sample again: a stuck relay repeating it
        odom.publish(stale)
    # two steps: the repeats are dropped, not taken for a stamp that went back (which
    # would restart the PID and answer each of them)
    assert spin_until(ex, lambda: len(out.msgs) >= 2)
    deadline = time.monotonic() + 0.3
    while time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.05)
    assert len(out.msgs) == 2


def test_copy_filter_drops_stale_repeats_for_as_long_as_they_come() -> None:
    f = CopyFilter(recent=3, min_interval=60.0)
    assert f.news(b"a") and f.news(b"b")
    assert not f.news(b"a")                  # an older message repeated: stale
    assert not f.news(bytearray(b"b"))       # the newest, within min_interval
    assert f.copies == 2
    # "a" repeated keeps it among the recent three, so it stays dropped while the
    # stream moves on (c, d would otherwise have pushed it out)
    for new in (b"c", b"d", b"e"):
        assert f.news(new)
        assert not f.news(b"a")
    # one not repeated is forgotten after three newer ones: news again
    assert f.news(b"b")
    assert f.news(Twist())                   # a decoded message: always news
    for i in range(1000):                    # bounded: ``recent`` remembered
        f.news(bytes([i % 256, i // 256]))
    assert len(f._seen) == 3


def test_copy_filter_takes_a_repeated_newest_message_once_per_interval() -> None:
    f = CopyFilter(recent=3, min_interval=0.05)
    assert f.news(b"x")
    assert not f.news(b"x")                  # at once: a copy
    time.sleep(0.06)
    assert f.news(b"x")                      # a period later: a paused driver's repeat


def test_drop_copies_calls_back_for_news() -> None:
    seen: list[bytes] = []
    take = drop_copies(seen.append, recent=2, min_interval=60.0)
    for m in (b"x", b"x", b"y", b"x", b"z", b"y", b"x"):
        take(m)
    # x, y news; x stale (kept recent: y is now the oldest); z news (pushes y out);
    # y news again (pushes x out); x news again
    assert seen == [b"x", b"y", b"z", b"y", b"x"]
