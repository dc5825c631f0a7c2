"""One /clock subscription per process: every sim-time node's clock follows it."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from slipctl.ros.sim_clock import share_sim_clock
from test.rosutil import make_executor, ros_context, spin_until


@pytest.fixture()
def context() -> Iterator[Context]:
    with ros_context() as ctx:
        yield ctx


def _nodes(ctx: Context, sim: list[bool]) -> list[Node]:
    return [Node(f"clock_user_{i}", context=ctx,
                 parameter_overrides=[Parameter("use_sim_time", value=s)])
            for i, s in enumerate(sim)]


def test_shared_clock_drives_every_sim_time_node(context: Context) -> None:
    users = _nodes(context, [True, False, True, True])
    probe = Node("clock_probe", context=context)
    pub = probe.create_publisher(Clock, "/clock", 10)
    hub = share_sim_clock(users)
    assert hub is users[0]
    # three sim-time nodes, one subscription left (the hub's); the wall-clock node has none
    assert probe.count_subscribers("/clock") == 1
    ex = make_executor(context, probe, *users)
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = 12, 500_000_000

    def all_moved() -> bool:
        pub.publish(msg)
        return all(users[i].get_clock().now().nanoseconds == 12_500_000_000
                   for i in (0, 2, 3))

    assert spin_until(ex, all_moved, timeout=5.0)
    # the wall-clock node kept the system clock (about now, far beyond 12.5 s)
    assert users[1].get_clock().now().nanoseconds > 1_000_000_000_000_000_000
    ex.shutdown()
    for n in (probe, *users):
        n.destroy_node()


def test_nothing_to_share(context: Context) -> None:
    users = _nodes(context, [True, False])
    probe = Node("clock_probe", context=context)
    assert share_sim_clock(users) is None
    assert probe.count_subscribers("/clock") == 1       # the one sim-time node's own
    for n in (probe, *users):
        n.destroy_node()


def test_a_clock_without_a_lease_is_told_once_in_our_words(
        context: Context, capfd: pytest.CaptureFixture[str]) -> None:
    # another simulator's /clock (a default-QoS publisher: no liveliness lease) beside
    # the mux under sim time: rclpy would warn "offering incompatible QoS ... No
    # messages will be received from it", true only of the liveliness probe
    from slipctl.nodes.wheel_command_mux import WheelCommandMuxNode

    mux = WheelCommandMuxNode(context=context,
                              parameter_overrides=[Parameter("use_sim_time", value=True)])
    probe = Node("foreign_sim", context=context)
    pubs = [probe.create_publisher(Clock, "/clock", 10) for _ in range(2)]
    ex = make_executor(context, probe, mux)
    msg = Clock()
    msg.clock.sec = 3

    def moved() -> bool:
        for p in pubs:
            p.publish(msg)
        return mux.get_clock().now().nanoseconds == 3_000_000_000

    assert spin_until(ex, moved, timeout=5.0)      # the clock itself is followed
    spin_until(ex, lambda: False, timeout=0.5)
    err = capfd.readouterr().err
    # (the foreign publisher's own side still says so: that is its process, not ours)
    assert not [ln for ln in err.splitlines() if "[wheel_command_mux]" in ln
                and "incompatible QoS" in ln], err
    assert err.count("this /clock offers no liveliness lease") == 1, err
    ex.shutdown()
    for n in (probe, mux):
        n.destroy_node()
