"""The defect issue 27 removed: the controller recognised El-Dorado II by its joint names
alone, so a /robot_description with El-Dorado's joint names but another geometry was
driven with the preset's l, d, h.  Now every node drives the rover the URDF describes,
and keeps its rover only when the new one is driven exactly alike."""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from slipctl.core.rover.driven import DrivenRover
from slipctl.core.rover.rover_file import default_rover, rover_from_urdf_text
from slipctl.nodes.inverse_kinematics import InverseKinematicsNode
from slipctl.nodes.slip_estimator import SlipEstimatorNode
from slipctl.nodes.wheel_command_mux import WheelCommandMuxNode
from test.rosutil import make_executor, ros_context, spin_until

L_OTHER = 0.35          # [m] half wheelbase of the other rover (El-Dorado II: 0.25)
D = 0.22                # [m] half track of both


def _longer_eldorado() -> str:
    """El-Dorado II's URDF with the steering joints l = 0.35 m (not 0.25 m) from the
    rocker pivots: the same joint names, another geometry."""
    text = default_rover().urdf_text
    assert text is not None
    out = text.replace('origin xyz="0.25 0 0"', f'origin xyz="{L_OTHER:g} 0 0"')
    out = out.replace('origin xyz="-0.25 0 0"', f'origin xyz="{-L_OTHER:g} 0 0"')
    assert out.count(f"{L_OTHER:g} 0 0") == 4, "the steering origins were not found"
    return out


@pytest.fixture
def ctx() -> Iterator[Context]:
    with ros_context() as c:
        yield c


def test_same_joint_names_other_geometry_is_another_rover() -> None:
    eldorado = DrivenRover.from_model(default_rover())
    other = DrivenRover.from_model(rover_from_urdf_text(_longer_eldorado()))
    again = DrivenRover.from_model(rover_from_urdf_text(str(default_rover().urdf_text)))
    assert other.wheel_joints == eldorado.wheel_joints
    assert other.steering_joints == eldorado.steering_joints
    assert not other.drives_like(eldorado)
    assert again.drives_like(eldorado)          # the same URDF read bare: the same drive


def driven_rover(node: Any) -> DrivenRover:
    """The rover a controller node drives now (the estimator's tracker, the inverse
    kinematics' solver, the mux's own)."""
    for core in ("_tracker", "_solver"):
        if hasattr(node, core):
            return getattr(node, core).rover
    return node._rover


def test_nodes_drive_the_geometry_of_the_description(ctx: Context) -> None:
    nodes = [cls(context=ctx) for cls in (InverseKinematicsNode, SlipEstimatorNode,
                                          WheelCommandMuxNode)]
    pub_node = Node("fake_driver", context=ctx)
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub = pub_node.create_publisher(String, "/robot_description", qos)
    ex = make_executor(ctx, *nodes, pub_node)
    try:
        before = [driven_rover(n) for n in nodes]
        pub.publish(String(data=_longer_eldorado()))

        def driven() -> list[DrivenRover]:
            return [driven_rover(n) for n in nodes]

        assert spin_until(ex, lambda: all(a is not b for a, b in zip(driven(), before,
                                                                     strict=True)), 10.0)
        for rover in driven():
            kin = rover.kinematics
            # turning on the spot: wheel 1 (front left, centre (l, d) from the body
            # centre) moves along (-d, l) * yaw; Eq. 18's arctan gives the steering angle
            # atan(l / -d) = -atan(0.35 / 0.22) = -1.0096 rad (El-Dorado's l: -0.8491)
            out = kin.command(np.eye(3), np.zeros(kin.table.n_joints), 0.0, 0.5,
                              normals="body")
            assert out.delta[0] == pytest.approx(-math.atan(L_OTHER / D), abs=1e-9)
        ik = nodes[0]
        assert ik._solver.rover.drives_like(DrivenRover.from_model(
            rover_from_urdf_text(_longer_eldorado())))
    finally:
        ex.shutdown()
        for n in (*nodes, pub_node):
            n.destroy_node()
