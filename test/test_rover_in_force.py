"""The rover in force does not change under a moving rover (issue 28 item 5,
slipctl.ros.rover_source.DescriptionWatch): a new /robot_description is taken only
while the rover is stopped, only the first one unless follow_robot_description:=true,
never one that contradicts the joint states or the joints of the rover in force; every
change is a WARN of the node's rover status on /diagnostics."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import SetBool

from slipctl.core.inputs.joints import JointHistory
from slipctl.core.rover.driven import DrivenRover
from slipctl.core.rover.rover_file import default_rover, rover_from_urdf_text
from slipctl.nodes.inverse_kinematics import InverseKinematicsNode
from slipctl.ros.rover_source import description_qos, load_rover_param
from test.rosutil import make_executor, ros_context, spin_for, spin_until
from test.test_controller_nodes import TARGETS, MuxRig
from test.test_description_geometry import _longer_eldorado
from test.test_node_health import Diagnostics

ELDORADO = default_rover()


@pytest.fixture
def ctx() -> Iterator[Context]:
    with ros_context() as c:
        yield c


class Graph:
    """An inverse kinematics node (no rover parameter), the driver's joint states
    (wheels at ``omega`` rad/s) and two /robot_description publishers, as two robots'
    robot_state_publishers in one domain."""

    def __init__(self, ctx: Context, node_class: Any = InverseKinematicsNode,
                 **params: Any) -> None:
        self.node = node_class(context=ctx, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()])
        self.probe = Node("driver", context=ctx)
        self.second = Node("second_robot", context=ctx)
        self.diag = Diagnostics(self.probe)
        self.joints = self.probe.create_publisher(JointState, "/joint_states", 10)
        self.desc = self.probe.create_publisher(String, "/robot_description",
                                                description_qos())
        self.desc2 = self.second.create_publisher(String, "/robot_description",
                                                  description_qos())
        self.ex = make_executor(ctx, self.node, self.probe, self.second)
        self.omega = 0.0

    def rover(self) -> DrivenRover:
        node = self.node
        return node._solver.rover if hasattr(node, "_solver") else node._rover

    def drive(self, seconds: float) -> None:
        """Publish El-Dorado II's joint states every 20 ms for ``seconds``."""
        for _ in range(max(1, round(seconds / 0.02))):
            j = JointState()
            j.header.stamp = self.probe.get_clock().now().to_msg()
            j.name = [*ELDORADO.wheel_joints, *ELDORADO.steering_joints,
                      *ELDORADO.roles.passive_joints]
            j.position = [0.0] * len(j.name)
            j.velocity = [self.omega] * 4 + [0.0] * (len(j.name) - 4)
            j.effort = [0.0] * len(j.name)
            self.joints.publish(j)
            spin_for(self.ex, 0.02, step=0.005)

    def said(self, concern: str, text: str, level: bytes | None = None) -> bool:
        """Whether a status ``concern`` of the node had ``text`` (at ``level``)."""
        name = f"{self.node.get_name()}: {concern}"
        return any(s.name == name and text in s.message and level in (None, s.level)
                   for a in self.diag.arrays for s in a.status)

    def rover_status(self) -> DiagnosticStatus | None:
        return self.diag.latest(f"{self.node.get_name()}: rover")


def test_a_second_robot_s_description_is_refused_while_driving(ctx: Context) -> None:
    # the case: the rover drives, a second robot_state_publisher offers the same
    # joints with another geometry; without follow_robot_description it is refused
    g = Graph(ctx)
    g.omega = 0.5                                     # the wheels turn: moving
    g.drive(0.3)
    g.desc.publish(String(data=str(ELDORADO.urdf_text)))     # this robot's: no change
    g.drive(0.3)
    before = g.rover()
    g.desc2.publish(String(data=_longer_eldorado()))
    g.drive(0.6)
    assert g.rover() is before                        # refused
    g.omega = 0.0                                      # stopped: still refused (once)
    g.drive(0.6)
    assert g.rover() is before
    # the refusal is a WARN of the node's problems, saying what to set
    assert spin_until(g.ex, lambda: g.said("problems", "follow_robot_description",
                                           DiagnosticStatus.WARN), timeout=5.0)


def test_following_takes_a_new_description_only_once_stopped(ctx: Context) -> None:
    g = Graph(ctx, follow_robot_description=True)
    g.omega = 0.5
    g.drive(0.3)
    g.desc.publish(String(data=str(ELDORADO.urdf_text)))
    g.drive(0.3)
    before = g.rover()
    g.desc2.publish(String(data=_longer_eldorado()))
    g.drive(1.2)                                     # moving: it waits
    assert g.rover() is before
    assert spin_until(g.ex, lambda: "waits until the rover is stopped" in (
        (g.rover_status() or DiagnosticStatus()).message), timeout=5.0)
    assert (g.rover_status() or DiagnosticStatus()).level == DiagnosticStatus.WARN
    g.omega = 0.0                                    # stopped: taken at the next poll
    g.drive(0.5)
    assert g.rover() is not before
    assert g.rover().drives_like(DrivenRover.from_model(
        rover_from_urdf_text(_longer_eldorado())))
    # the change is a WARN that says from what to what
    assert spin_until(g.ex, lambda: "rover changed from" in (
        (g.rover_status() or DiagnosticStatus()).message), timeout=5.0)
    status = g.rover_status()
    assert status is not None and status.level == DiagnosticStatus.WARN


def test_a_description_that_contradicts_the_joint_states_is_refused(ctx: Context) -> None:
    g = Graph(ctx)
    g.drive(0.3)                                     # El-Dorado II's joints, at rest
    before = g.rover()
    other = load_rover_param("test", "rocker_bogie6").urdf_text
    assert other is not None
    g.desc2.publish(String(data=other))
    g.drive(0.6)
    assert g.rover() is before
    assert spin_until(g.ex, lambda: g.said("problems", "contradicts the driver's "
                                           "/joint_states"), timeout=5.0)


def test_following_refuses_other_joints_than_the_rover_in_force(ctx: Context) -> None:
    g = Graph(ctx, follow_robot_description=True)     # no joint states: no such check
    g.desc.publish(String(data=_longer_eldorado()))   # the first: taken (at rest)
    assert spin_until(g.ex, lambda: g.rover().drives_like(DrivenRover.from_model(
        rover_from_urdf_text(_longer_eldorado()))), timeout=10.0)
    taken = g.rover()
    other = load_rover_param("test", "rocker_bogie6").urdf_text
    g.desc2.publish(String(data=str(other)))
    spin_for(g.ex, 0.6)
    assert g.rover() is taken
    assert spin_until(g.ex, lambda: g.said("problems", "not those of the rover in force"),
                      timeout=5.0)


def test_the_mux_takes_it_only_with_its_wheels_at_zero(ctx: Context) -> None:
    # a 2 s timeout: a loaded machine must not let the watchdog's stop in
    rig = MuxRig(ctx, "M2", alpha_max=10000.0, input_timeout=2.0,
                 follow_robot_description=True)
    desc = rig.probe.create_publisher(String, "/robot_description", description_qos())
    rig.step(TARGETS, n=5)
    assert max(rig.wheels.msgs[-1].data) > 0.0          # commanding
    before = rig.mux._rover
    desc.publish(String(data=_longer_eldorado()))
    rig.step(TARGETS, n=30)                             # 30 periods of commanding
    assert rig.mux._rover is before                     # waits: the wheels are driven
    client = rig.probe.create_client(SetBool, "/wheel_command_mux/estop")
    assert client.wait_for_service(timeout_sec=5.0)
    fut = client.call_async(SetBool.Request(data=True))  # a stop: taken at the next poll
    assert spin_until(rig.ex, fut.done)
    assert spin_until(rig.ex, lambda: rig.mux._rover is not before, timeout=5.0)


def test_at_rest() -> None:
    from slipctl.ros.rover_source import at_rest

    joints = JointHistory()
    assert at_rest(joints)                           # nothing known to move
    joints.update(["a", "b"], [0.0, 0.0], [0.005, float("nan")], [0.0, 0.0], 1.0)
    assert at_rest(joints)                           # below 0.01; NaN: no velocity sent
    joints.update(["a", "b"], [0.0, 0.0], [0.0, 0.02], [0.0, 0.0], 1.1)
    assert not at_rest(joints)
