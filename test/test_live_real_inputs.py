"""The live slip estimator on what a real rover sends (issue 21 item 5): wheel speeds in
motor rpm through a gear, and encoders that send positions only (NaN velocity, as a
ros2_control joint without a velocity interface gives)."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from slipctl.core.inputs.joints import JointHistory
from slipctl.core.offline.wheel_slip import WheelSpeedScale
from slipctl.core.rover.preset import load_rover
from slipctl.nodes.slip_estimator import SlipEstimatorNode
from test.rosutil import Collector, make_executor, ros_context, spin_for, spin_until

ROVER = load_rover()
GEAR = 25.0


@pytest.fixture
def ctx() -> Iterator[Context]:
    with ros_context() as c:
        yield c


def test_joint_position_slope() -> None:
    h = JointHistory(horizon=2.0)
    for k in range(11):
        h.update(("w",), [0.3 * k * 0.02 + 1.0], [float("nan")], [], 5.0 + k * 0.02)
    # positions on a line of slope 0.3 rad/s: the least-squares slope is exact
    assert h.slope(("w",), 5.1, 0.05).values[0] == pytest.approx(0.3, abs=1e-9)
    assert h.slope(("w",), 9.0, 0.05).missing == ("w",)     # no sample near


def test_position_only_encoders_in_motor_rpm_give_the_slip(ctx: Context) -> None:
    est = SlipEstimatorNode(context=ctx, parameter_overrides=[
        Parameter("wheel_speed_unit", value="rpm"), Parameter("gear_ratio", value=GEAR)])
    probe = Node("probe", context=ctx)
    slips = Collector(probe, Float64MultiArray, "/slip_estimator/slip")
    odom_pub = probe.create_publisher(Odometry, "/odom", 10)
    js_pub = probe.create_publisher(JointState, "/joint_states", 10)
    ex = make_executor(ctx, est, probe)
    v, omega = 0.08, 0.1 / ROVER.wheel.r_s              # body, wheel [rad/s]
    unit = WheelSpeedScale("rpm", GEAR).factor            # wheel rad/s per recorded unit
    t0 = probe.get_clock().now().nanoseconds * 1e-9
    for k in range(60):
        t = t0 + 0.02 * k
        stamp = probe.get_clock().now().to_msg()
        stamp.sec, stamp.nanosec = int(t), round((t % 1.0) * 1e9) % 1_000_000_000
        o = Odometry()
        o.header.stamp = stamp
        o.pose.pose.orientation.w = 1.0
        o.twist.twist.linear.x = v
        odom_pub.publish(o)
        j = JointState()
        j.header.stamp = stamp
        j.name = [*ROVER.wheel_joints, *ROVER.steering_joints, *ROVER.rocker_joints]
        # wheel angle omega * t, in the recorded unit; no velocities at all
        j.position = [omega * 0.02 * k / unit] * 4 + [0.0] * 6
        j.velocity = [math.nan] * 10
        js_pub.publish(j)
        spin_for(ex, 0.02)
    assert spin_until(ex, lambda: len(slips.msgs) >= 5)
    # Eq. 3, driving: s = (0.1 - 0.08) / 0.1 = 0.2 for every wheel on flat ground
    np.testing.assert_allclose(slips.msgs[-1].data, [0.2] * 4, atol=1e-3)
