"""The live slip estimator on what a real rover sends (issue 21 item 5): wheel speeds in
motor rpm through a gear, and encoders that send positions only (NaN velocity, as a
ros2_control joint without a velocity interface gives)."""

from __future__ import annotations

import json
import math
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from slipctl.core.inputs.joints import JointHistory
from slipctl.core.inputs.wheel_speed import WheelSpeedScale
from slipctl.core.rover.rover_file import default_rover
from slipctl.nodes.slip_estimator import SlipEstimatorNode
from test.rosutil import Collector, make_executor, ros_context, spin_for, spin_until
from test.support import recorded_rover

ROVER = default_rover()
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
        j.name = [*ROVER.wheel_joints, *ROVER.steering_joints, *ROVER.roles.passive_joints]
        # wheel angle omega * t, in the recorded unit; no velocities at all
        j.position = [omega * 0.02 * k / unit] * 4 + [0.0] * 6
        j.velocity = [math.nan] * 10
        js_pub.publish(j)
        spin_for(ex, 0.02)
    assert spin_until(ex, lambda: len(slips.msgs) >= 5)
    # Eq. 3, driving: s = (0.1 - 0.08) / 0.1 = 0.2 for every wheel on flat ground
    np.testing.assert_allclose(slips.msgs[-1].data, [0.2] * 4, atol=1e-3)



def _joint_state(stamp: object, omega: float) -> JointState:
    j = JointState()
    j.header.stamp = stamp
    j.name = [*ROVER.wheel_joints, *ROVER.steering_joints, *ROVER.roles.passive_joints]
    j.position = [0.0] * 10
    j.velocity = [omega] * 4 + [0.0] * 6
    return j


def test_visual_odometry_twist_and_a_bad_one(ctx: Context) -> None:
    """motion_type twist: a TwistStamped on /odom, body frame, the rover taken level."""
    est = SlipEstimatorNode(context=ctx, parameter_overrides=[
        Parameter("motion_type", value="twist")])
    probe = Node("probe", context=ctx)
    slips = Collector(probe, Float64MultiArray, "/slip_estimator/slip")
    tw_pub = probe.create_publisher(TwistStamped, "/odom", 10)
    js_pub = probe.create_publisher(JointState, "/joint_states", 10)
    ex = make_executor(ctx, est, probe)
    v, omega = 0.08, 0.1 / ROVER.wheel.r_s
    for k in range(40):
        stamp = probe.get_clock().now().to_msg()
        tw = TwistStamped()
        tw.header.stamp = stamp
        tw.twist.linear.x = v if k != 20 else math.inf      # one bad message: dropped
        tw_pub.publish(tw)
        js_pub.publish(_joint_state(stamp, omega))
        spin_for(ex, 0.02)
    assert spin_until(ex, lambda: len(slips.msgs) >= 5)
    # Eq. 3, driving: s = (0.1 - 0.08) / 0.1 = 0.2, every published estimate finite
    np.testing.assert_allclose(slips.msgs[-1].data, [0.2] * 4, atol=1e-3)
    assert all(np.all(np.isfinite(m.data)) for m in slips.msgs)


def test_a_bad_pose_is_dropped_and_said(ctx: Context) -> None:
    est = SlipEstimatorNode(context=ctx, parameter_overrides=[
        Parameter("motion_type", value="pose")])
    said: list[str] = []
    est._log.warn = lambda key, text: said.append(text) or True  # type: ignore[method-assign]
    for q, pos in (((0.0, 0.0, 0.0, 1.0), (math.nan, 0.0, 0.0)),
                   ((0.0, 0.0, 0.0, 2.0), (0.0, 0.0, 0.0))):
        m = PoseStamped()
        m.header.stamp = est.get_clock().now().to_msg()
        m.pose.position.x, m.pose.position.y, m.pose.position.z = pos
        (m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z,
         m.pose.orientation.w) = q
        est._on_motion(serialize_message(m))
    assert len(said) == 2 and "pose is not finite" in said[0]
    assert "pose orientation" in said[1] and not est._tracker.pending
    assert est._intake.poses.counts["samples"] == 0


# ------------------------------------------------------------- a recording, live and offline


@pytest.fixture(scope="module")
def recorded_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("recorded") / "eldorado_mocap"
    recorded_rover.write_recorded_bag(d)
    return d


def _live_slips(bag: Path, rate: float) -> tuple[np.ndarray, dict[str, int]]:
    """Play ``bag`` into the estimator (motion capture on /robot/pose, encoders on
    /wheel_states, remapped as ``-r /odom:=/robot/pose -r /joint_states:=/wheel_states``),
    in-process on one executor; returns every published slip (n, 4) and the pose
    differentiator's counts."""
    from slipctl.nodes.player import Player

    with ros_context() as ctx:
        est = SlipEstimatorNode(context=ctx, cli_args=[
            "--ros-args", "-r", f"/odom:={recorded_rover.POSE_TOPIC}",
            "-r", f"/joint_states:={recorded_rover.JOINT_TOPIC}"], parameter_overrides=[
            Parameter("motion_type", value="pose"),
            Parameter("wheel_speed_unit", value="rpm"),
            Parameter("gear_ratio", value=recorded_rover.GEAR)])
        probe = Node("probe", context=ctx)
        slips = Collector(probe, Float64MultiArray, "/slip_estimator/slip", depth=1000)
        player = Player(context=ctx, parameter_overrides=[
            Parameter("bag", value=str(bag)), Parameter("rate", value=rate),
            Parameter("start_delay", value=1.0), Parameter("clock", value=False)])
        ex = make_executor(ctx, est, probe, player)
        # bounded: the bag's duration over the rate, plus the start and some slack
        end = time.monotonic() + recorded_rover.DURATION / rate + 20.0
        while not player.done.is_set() and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        spin_for(ex, 0.5)
        counts = dict(est._intake.poses.counts)
        done = player.done.is_set()
        for n in (player, probe, est):
            n.destroy_node()
        ex.shutdown()
    assert done, "playback did not finish in time"
    return np.array([m.data for m in slips.msgs]), counts


@pytest.mark.slow
def test_live_slips_from_motion_capture_agree_with_bag_slip(
        recorded_bag: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from slipctl.cli.main import main

    assert main(["bag", "slip", str(recorded_bag), "--wheel-speed-unit", "rpm",
                 "--gear-ratio", str(recorded_rover.GEAR), "--json"]) == 0
    offline = json.loads(capsys.readouterr().out)["wheels"]
    # half speed: the estimator and the player share one executor thread (a loaded CI
    # machine fell behind the 169 Hz poses at full speed: stale encoder samples)
    live, counts = _live_slips(recorded_bag, rate=0.5)
    # the estimator reports exactly 0 for a wheel at standstill (docs/safety.md); the
    # bag tools exclude those windows: compare the moving samples
    moving = live[~np.all(live == 0.0, axis=1)]
    assert len(moving) > 1000          # ~12.5 s moving at ~169 Hz, minus glitches
    # the recording's glitches (test/support/recorded_rover.py): 2 single outliers, a
    # burst of 4, one persistent jump; its repeats merged, its swapped samples reordered
    assert counts["jumps"] == 1 and counts["outliers"] >= 6
    assert counts["merged"] > 0 and counts["late"] > 0
    med = np.median(moving, axis=0)
    print("live medians", med, "offline", [offline[j]["median"] for j in ROVER.wheel_joints])
    for k, joint in enumerate(ROVER.wheel_joints):
        assert med[k] == pytest.approx(offline[joint]["median"], abs=0.01), joint
        assert med[k] == pytest.approx(recorded_rover.SLIPS[k], abs=0.01), joint


def test_an_integer_gear_ratio_on_the_command_line_is_taken(ctx: Context) -> None:
    """``-p gear_ratio:=25`` is read as an INTEGER by rclpy; a floating-point
    parameter takes it as 25.0 instead of refusing the type."""
    est = SlipEstimatorNode(context=ctx, cli_args=[
        "--ros-args", "-p", "gear_ratio:=25", "-p", "wheel_speed_unit:=rpm"])
    assert est._params["gear_ratio"] == 25.0 and isinstance(est._params["gear_ratio"], float)
    # rpm through 25:1: 2 pi / 60 / 25 wheel rad/s per motor rpm
    assert est._speed_factor == pytest.approx(2 * math.pi / 60 / 25, rel=1e-12)
    assert est.get_parameter("gear_ratio").value == 25.0
