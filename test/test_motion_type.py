"""One motion input for the whole controller (issue 29 item 5): ``motion_type:=`` of the
inverse kinematics, the velocity compensator and the path follower, as the slip
estimator takes it (slipctl.ros.motion): a motion-capture PoseStamped differentiated
live, a visual-odometry TwistStamped, on /odom."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from slipctl.core.inputs.odometry import OdometryIntake, PoseIntake
from slipctl.core.rover.rover_file import default_rover
from slipctl.nodes.inverse_kinematics import InverseKinematicsNode
from slipctl.nodes.path_follower import PathFollowerNode
from slipctl.nodes.velocity_compensator import VelocityCompensatorNode
from slipctl.ros.convert import decode_targets, make_twist_stamped, stamp_ns
from slipctl.ros.paramspec import NodeParameterError
from test.rosutil import Collector, make_executor, ros_context, spin_for, spin_until

ROVER = default_rover()
V = 0.08                       # the body's speed [m/s]


@pytest.fixture
def ctx() -> Iterator[Context]:
    with ros_context() as c:
        yield c


def test_the_compensator_on_motion_capture(ctx: Context) -> None:
    # the law without its reference filter and ramp (issue 28): the paper's Fig. 8 sum,
    # as test_controller_nodes checks it on odometry
    comp = VelocityCompensatorNode(context=ctx, parameter_overrides=[
        Parameter("motion_type", value="pose"), Parameter("filter_reference", value=False),
        Parameter("ramp_rate", value=0.0)])
    assert isinstance(comp._intake, PoseIntake)
    probe = Node("probe", context=ctx)
    out = Collector(probe, TwistStamped, "/cmd_vel_compensated")
    pose_pub = probe.create_publisher(PoseStamped, "/odom", 10)
    cmd_pub = probe.create_publisher(Twist, "/cmd_vel", 10)
    ex = make_executor(ctx, comp, probe)
    t0 = probe.get_clock().now().nanoseconds
    for _ in range(40):                         # ~50 Hz for 0.8 s, 0.08 m/s along x
        stamp = probe.get_clock().now()
        p = PoseStamped()
        p.header.stamp = stamp.to_msg()
        p.pose.position.x = V * (stamp.nanoseconds - t0) * 1e-9
        p.pose.orientation.w = 1.0
        pose_pub.publish(p)
        c = Twist()
        c.linear.x = 0.1
        cmd_pub.publish(c)
        spin_for(ex, 0.02, step=0.005)
    assert spin_until(ex, lambda: len(out.msgs) >= 5)
    # the differentiated pose: 0.08 m/s (a noise-free line), so as with odometry
    # v_c = v_d + kp (v_d - v) = 0.1 + 10 * 0.02 = 0.3 m/s (test_controller_nodes)
    assert out.msgs[-1].twist.linear.x == pytest.approx(0.3, abs=1e-6)
    # stamped at the pose window's mean time: behind the newest pose, never ahead
    assert stamp_ns(out.msgs[-1].header.stamp) < probe.get_clock().now().nanoseconds


def test_the_inverse_kinematics_on_visual_odometry(ctx: Context) -> None:
    ik = InverseKinematicsNode(context=ctx, parameter_overrides=[
        Parameter("motion_type", value="twist")])
    assert isinstance(ik._intake, OdometryIntake) and ik._intake.what == "twist"
    probe = Node("probe", context=ctx)
    out = Collector(probe, Float64MultiArray, "/inverse_kinematics/wheel_targets")
    tw_pub = probe.create_publisher(TwistStamped, "/odom", 10)
    js_pub = probe.create_publisher(JointState, "/joint_states", 10)
    cmd_pub = probe.create_publisher(Twist, "/cmd_vel", 10)
    cc_pub = probe.create_publisher(TwistStamped, "/cmd_vel_compensated", 10)
    ex = make_executor(ctx, ik, probe)
    for _ in range(20):
        stamp = probe.get_clock().now().to_msg()
        tw = TwistStamped()
        tw.header.stamp = stamp
        tw.twist.linear.x = V
        tw_pub.publish(tw)
        j = JointState()
        j.header.stamp = stamp
        j.name = [*ROVER.wheel_joints, *ROVER.steering_joints, *ROVER.roles.passive_joints]
        j.position = [0.0] * 10
        j.velocity = [0.0] * 10
        js_pub.publish(j)
        c = Twist()
        c.linear.x = 0.1
        cmd_pub.publish(c)
        spin_for(ex, 0.01)
        cc_pub.publish(make_twist_stamped(0.15, 0.0, stamp_ns(stamp)))
        spin_for(ex, 0.01)
    assert spin_until(ex, lambda: len(out.msgs) >= 3)
    tm = decode_targets(out.msgs[-1])
    # straight and level (a twist carries no attitude: taken level): every wheel at the
    # body's commanded speed, unsteered, as with odometry (test_controller_nodes)
    assert tm.ok and tm.targets is not None
    np.testing.assert_allclose(tm.targets.v_nominal, [0.1] * 4, atol=1e-9)
    np.testing.assert_allclose(tm.targets.v_compensated, [0.15] * 4, atol=1e-9)
    np.testing.assert_allclose(tm.targets.delta_compensated, 0.0, atol=1e-9)


def test_the_path_follower_takes_a_pose_and_refuses_a_twist(ctx: Context) -> None:
    pf = PathFollowerNode(context=ctx, parameter_overrides=[
        Parameter("motion_type", value="pose")])
    assert isinstance(pf._intake, PoseIntake)
    assert pf.describe_parameter("motion_type").read_only
    pf.destroy_node()
    # a twist has no position to follow a path by: refused, naming the choices
    with pytest.raises(NodeParameterError, match="motion_type"):
        PathFollowerNode(context=ctx, parameter_overrides=[
            Parameter("motion_type", value="twist")])
