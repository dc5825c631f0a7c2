"""The four controller nodes as managed (lifecycle) nodes: every transition through the
standard services (slipctl.ros.managed), deactivate under traffic included; a refused
configure leaves the node unconfigured with the reason; unmanaged (the default) each
node configures and activates itself, as ``ros2 run slipctl controller`` needs."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import pytest
from geometry_msgs.msg import TwistStamped
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray

from slipctl.nodes.controller import CONTROLLER_NODES
from slipctl.nodes.inverse_kinematics import InverseKinematicsNode
from slipctl.nodes.slip_estimator import SlipEstimatorNode
from slipctl.nodes.velocity_compensator import VelocityCompensatorNode
from slipctl.nodes.wheel_command_mux import WheelCommandMuxNode
from slipctl.ros.convert import decode_targets, encode_targets
from slipctl.ros.managed import ManagedNode
from slipctl.ros.paramspec import NodeParameterError
from slipctl.ros.topics import WHEEL_COMMANDS
from test.rosutil import Collector, make_executor, ros_context, spin_for
from test.test_controller_nodes import TARGETS, Driver, target_set
from test.test_managed import Manager


@pytest.fixture
def ctx() -> Iterator[Context]:
    with ros_context() as c:
        yield c


@dataclass(frozen=True)
class Case:
    """A node, the topic it commands on, and what its deactivate sends (None: nothing)."""

    node: type[ManagedNode]
    out: str
    msg_type: Any
    stop: Callable[[Any], bool] | None
    params: tuple[tuple[str, Any], ...] = ()


def _zero_wheels(msg: Float64MultiArray) -> bool:
    return len(msg.data) == 4 and all(x == 0.0 for x in msg.data)


def _no_targets(msg: Float64MultiArray) -> bool:
    return decode_targets(msg).targets is None


def _zero_twist(msg: TwistStamped) -> bool:
    return msg.twist.linear.x == 0.0 and msg.twist.angular.z == 0.0


CASES = {
    "slip_estimator": Case(SlipEstimatorNode, "/slip_estimator/slip", Float64MultiArray, None),
    "velocity_compensator": Case(VelocityCompensatorNode, "/cmd_vel_compensated",
                                 TwistStamped, _zero_twist),
    "inverse_kinematics": Case(InverseKinematicsNode, "/inverse_kinematics/wheel_targets",
                               Float64MultiArray, _no_targets),
    # a 2 s timeout: a loaded machine must not let the watchdog's stop in
    "wheel_command_mux": Case(WheelCommandMuxNode, WHEEL_COMMANDS, Float64MultiArray,
                              _zero_wheels, (("method", "M2"), ("alpha_max", 10000.0),
                                             ("input_timeout", 2.0))),
}


class Traffic:
    """What the graph sends each node: the driver's state, /cmd_vel, the compensated
    command and the IK's targets (not the tested node's output), one period per
    :meth:`period`."""

    def __init__(self, probe: Node, ex: Any, out: str) -> None:
        self.driver, self.ex, self.out = Driver(probe), ex, out
        self.targets = (None if out == "/inverse_kinematics/wheel_targets" else
                        probe.create_publisher(Float64MultiArray,
                                               "/inverse_kinematics/wheel_targets", 10))

    def period(self, n: int = 1) -> None:
        for _ in range(n):
            self.driver.publish_state()
            self.driver.publish_cmd(0.1)
            if self.out != "/cmd_vel_compensated":
                self.driver.publish_cmd(0.15, compensated=True)
            if self.targets is not None:
                stamp = self.driver.node.get_clock().now().nanoseconds
                self.targets.publish(encode_targets(target_set(TARGETS, 0.1), stamp))
            spin_for(self.ex, 0.02, step=0.005)


def _rig(ctx: Context, case: Case, **params: Any) -> tuple[ManagedNode, Any, Manager,
                                                           Collector, Traffic]:
    overrides = [Parameter(k, value=v) for k, v in (*case.params, *params.items())]
    node = case.node(context=ctx, parameter_overrides=overrides)
    probe = Node("manager", context=ctx)
    ex = make_executor(ctx, node, probe)
    manager = Manager(probe, ex, node.get_name())
    out = Collector(probe, case.msg_type, case.out)
    return node, ex, manager, out, Traffic(probe, ex, case.out)


def _pubs(node: Node, topic: str) -> int:
    """The node's own publishers on ``topic`` (its handles, not the graph: an earlier
    test's node of the same name can linger in the graph's discovery cache)."""
    return sum(1 for p in node.publishers if p.topic_name == topic)


def _subs(node: Node, topic: str) -> int:
    """The node's own subscriptions on ``topic`` (as :func:`_pubs`)."""
    return sum(1 for s in node.subscriptions if s.topic_name == topic)


@pytest.mark.parametrize("name", list(CASES))
def test_every_transition_under_traffic(ctx: Context, name: str) -> None:
    case = CASES[name]
    node, _ex, manager, out, traffic = _rig(ctx, case, managed=True)
    assert manager.state() == "unconfigured"
    assert not manager.transition("activate")            # out of order: refused
    assert manager.state() == "unconfigured"

    assert manager.transition("configure") and manager.state() == "inactive"
    traffic.period(15)
    assert out.msgs == []                        # inactive: nothing computed, nothing sent

    assert manager.transition("activate") and manager.state() == "active"
    traffic.period(15)
    assert len(out.msgs) >= 3, f"{name} sent {len(out.msgs)} messages when active"
    if case.stop is not None:
        assert not case.stop(out.msgs[-1])     # commanding: not the stop

    # deactivate in the middle of the traffic
    n_before = len(out.msgs)
    assert manager.transition("deactivate") and manager.state() == "inactive"
    n_after = len(out.msgs)
    traffic.period(15)                           # 15 periods more: ~15 messages if it ran on
    tail = out.msgs[n_before:]
    if case.stop is not None:
        # the stop arrives (sent in the transition: within one period), and is the last
        stops = [i for i, m in enumerate(tail) if case.stop(m)]
        assert stops, f"{name} sent no stop on deactivate"
        assert all(case.stop(m) for m in tail[stops[0]:])
        assert len(tail) - stops[0] <= 2           # that stop (and a watchdog's at most)
    # a message in flight at the transition at most, then nothing
    assert len(out.msgs) - n_after <= 2, f"{name} went on sending when inactive"

    assert _pubs(node, case.out) == 1
    assert manager.transition("cleanup") and manager.state() == "unconfigured"
    # what configure made is gone: its publisher, its subscriptions
    assert _pubs(node, case.out) == 0
    assert _subs(node, "/cmd_vel") == 0 or name == (
        "slip_estimator")
    assert sum(_subs(node, t)
               for t in ("/odom", "/joint_states", "/inverse_kinematics/wheel_targets")) == 0
    # configured and activated again: it commands again
    assert manager.transition("configure") and manager.transition("activate")
    n = len(out.msgs)
    traffic.period(15)
    assert len(out.msgs) - n >= 3
    assert manager.transition("shutdown") and node.state == "finalized"
    n = len(out.msgs)
    traffic.period(10)
    assert len(out.msgs) - n <= 2


@pytest.mark.parametrize("name", ["slip_estimator", "inverse_kinematics", "wheel_command_mux"])
def test_a_bad_rover_refuses_configure(ctx: Context, name: str, tmp_path: Any) -> None:
    missing = str(tmp_path / "no_such_rover.yaml")
    node, _ex, manager, _out, _traffic = _rig(ctx, CASES[name], managed=True, rover=missing)
    assert not manager.transition("configure")
    assert manager.state() == "unconfigured"
    assert isinstance(node.refusal, NodeParameterError)
    assert "parameter 'rover'" in str(node.refusal) and "no_such_rover" in str(node.refusal)
    # nothing of the attempt left
    assert _pubs(node, CASES[name].out) == 0
    assert manager.can() == {"configure", "shutdown"}


def test_a_bad_parameter_refuses_configure(ctx: Context) -> None:
    # each in its range, but v_min = v_max = 0 leaves the PID no output band
    node, _ex, manager, _out, _traffic = _rig(ctx, CASES["velocity_compensator"],
                                              managed=True, v_min=0.0, v_max=0.0)
    assert not manager.transition("configure")
    assert manager.state() == "unconfigured" and "v_min" in str(node.refusal)


@pytest.mark.parametrize("node_class", CONTROLLER_NODES)
def test_unmanaged_each_node_is_active_at_once(ctx: Context, node_class: type) -> None:
    node = node_class(context=ctx)
    assert node.state == "active" and not node.managed


def test_unmanaged_a_bad_rover_is_raised_as_before(ctx: Context, tmp_path: Any) -> None:
    with pytest.raises(NodeParameterError, match="parameter 'rover'"):
        WheelCommandMuxNode(context=ctx, parameter_overrides=[
            Parameter("rover", value=str(tmp_path / "none.yaml"))])
