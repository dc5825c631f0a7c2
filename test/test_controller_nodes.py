"""Controller nodes, in-process: each publishes the right thing from synthetic inputs,
bad inputs never reach the driver, and stale odometry stops the wheels."""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from geometry_msgs.msg import Twist, TwistStamped, Vector3
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool

from slipctl.core.control.modes import TargetSet
from slipctl.core.rover.rover_file import default_rover
from slipctl.nodes.inverse_kinematics import InverseKinematicsNode
from slipctl.nodes.slip_estimator import SlipEstimatorNode
from slipctl.nodes.velocity_compensator import VelocityCompensatorNode
from slipctl.nodes.wheel_command_mux import WheelCommandMuxNode
from slipctl.ros.convert import (
    WATCHDOG,
    command_tag,
    decode_targets,
    encode_targets,
    make_twist_stamped,
    stamp_ns,
)
from slipctl.ros.topics import STEERING_COMMANDS as STEER_TOPIC
from slipctl.ros.topics import WHEEL_COMMANDS as WHEEL_TOPIC
from test.rosutil import Collector, make_executor, ros_context, spin_for, spin_until

ROVER = default_rover()
R_S = ROVER.wheel.r_s


@pytest.fixture
def ctx() -> Iterator[Context]:
    with ros_context() as c:
        yield c


@dataclass
class Driver:
    """Publishes what a rover driver publishes, with chosen values."""

    node: Node
    v_body: float = 0.08
    wheel_omega: float = 0.1 / R_S

    def __post_init__(self) -> None:
        self.odom = self.node.create_publisher(Odometry, "/odom", 10)
        self.joints = self.node.create_publisher(JointState, "/joint_states", 10)
        self.imu = self.node.create_publisher(Imu, "/imu/data", 10)
        self.cmd = self.node.create_publisher(Twist, "/cmd_vel", 10)
        self.cmd_c = self.node.create_publisher(TwistStamped, "/cmd_vel_compensated", 10)
        self.stamp = self.node.get_clock().now().to_msg()

    def publish_state(self) -> None:
        stamp = self.stamp = self.node.get_clock().now().to_msg()
        o = Odometry()
        o.header.stamp = stamp
        o.pose.pose.orientation.w = 1.0
        o.twist.twist.linear.x = self.v_body
        self.odom.publish(o)
        j = JointState()
        j.header.stamp = stamp
        j.name = [*ROVER.wheel_joints, *ROVER.steering_joints, *ROVER.roles.passive_joints]
        j.position = [0.0] * 10
        j.velocity = [self.wheel_omega] * 4 + [0.0] * 6
        j.effort = [0.0] * 10
        self.joints.publish(j)
        imu = Imu()
        imu.header.stamp = stamp
        imu.orientation.w = 1.0
        self.imu.publish(imu)

    def publish_cmd(self, v: float, yaw_rate: float = 0.0, compensated: bool = False) -> None:
        if compensated:      # stamped with the odometry sample it answers
            self.cmd_c.publish(make_twist_stamped(v, yaw_rate, stamp_ns(self.stamp)))
            return
        t = Twist()
        t.linear.x, t.angular.z = v, yaw_rate
        self.cmd.publish(t)


def drive(ex: SingleThreadedExecutor, driver: Driver, seconds: float, v_d: float | None = None,
          period: float = 0.02) -> None:
    """Publish state (and /cmd_vel) every ``period`` for ``seconds``, spinning between."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        driver.publish_state()
        if v_d is not None:
            driver.publish_cmd(v_d)
        spin_for(ex, period, step=0.005)


def test_slip_estimator_publishes_eq3_slip(ctx: Context) -> None:
    est = SlipEstimatorNode(context=ctx)
    probe = Node("probe", context=ctx)
    slips = Collector(probe, Float64MultiArray, "/slip_estimator/slip")
    driver = Driver(probe)      # body 0.08 m/s, wheels r_s*omega = 0.1 m/s
    ex = make_executor(ctx, est, probe)
    drive(ex, driver, 0.5)
    assert spin_until(ex, lambda: len(slips.msgs) >= 5)
    # Eq. 3 driving branch: s = (0.1 - 0.08)/0.1 = 0.2 for every wheel on flat ground
    np.testing.assert_allclose(slips.msgs[-1].data, [0.2] * 4, atol=1e-6)


def test_slip_estimator_is_finite_at_standstill(ctx: Context) -> None:
    est = SlipEstimatorNode(context=ctx)
    probe = Node("probe", context=ctx)
    slips = Collector(probe, Float64MultiArray, "/slip_estimator/slip")
    driver = Driver(probe, v_body=0.0, wheel_omega=0.0)
    ex = make_executor(ctx, est, probe)
    drive(ex, driver, 0.3)
    assert spin_until(ex, lambda: len(slips.msgs) >= 3)
    assert list(slips.msgs[-1].data) == [0.0] * 4


def test_compensator_feedforward_plus_p(ctx: Context) -> None:
    # the law before issue 28 (raw v_d in the error, no ramp): the paper's Fig. 8 sum
    comp = VelocityCompensatorNode(context=ctx, parameter_overrides=[
        Parameter("filter_reference", value=False), Parameter("ramp_rate", value=0.0)])
    probe = Node("probe", context=ctx)
    out = Collector(probe, TwistStamped, "/cmd_vel_compensated")
    driver = Driver(probe)          # measured 0.08 m/s, constant: no derivative term
    ex = make_executor(ctx, comp, probe)
    drive(ex, driver, 0.4, v_d=0.1)
    assert spin_until(ex, lambda: len(out.msgs) >= 5)
    # v_c = v_d + kp*(v_d - v) = 0.1 + 10*0.02 = 0.3 m/s (below v_max = 0.5)
    assert out.msgs[-1].twist.linear.x == pytest.approx(0.3, abs=1e-6)
    # stamped with the odometry sample it stepped on
    assert stamp_ns(out.msgs[-1].header.stamp) <= stamp_ns(driver.stamp)


def test_compensator_starts_bumpless_by_default(ctx: Context) -> None:
    comp = VelocityCompensatorNode(context=ctx)
    probe = Node("probe", context=ctx)
    out = Collector(probe, TwistStamped, "/cmd_vel_compensated")
    driver = Driver(probe)          # measured 0.08 m/s, v_d 0.1 m/s
    ex = make_executor(ctx, comp, probe)
    drive(ex, driver, 0.3, v_d=0.1)
    moving = [m.twist.linear.x for m in out.msgs if m.twist.linear.x != 0.0]
    assert moving
    # the first command starts from the measured 0.08 m/s: feedforward before the first
    # step gives exactly 0.08; a first step of dt ramps the reference by 0.5 dt (at most
    # to 0.1) and moves the twice-filtered reference by kp a^2 0.02, a = dt/(0.5 + dt):
    # 0.1056 m/s at dt = 0.1 s.  The law before gave 0.1 + 10 * 0.02 = 0.3 m/s.
    assert 0.08 - 1e-6 <= moving[0] <= 0.11
    # and it rises with the filter: after t = 0.3 s of drive the filtered reference has
    # gone 1 - exp(-t/0.5)(1 + t/0.5) = 0.122 of the 0.02 gap, v_c 0.1 + 10 * 0.0024
    assert max(moving) <= 0.13


def test_compensator_passthrough_when_disabled(ctx: Context) -> None:
    comp = VelocityCompensatorNode(context=ctx,
                                   parameter_overrides=[Parameter("enabled", value=False)])
    probe = Node("probe", context=ctx)
    out = Collector(probe, TwistStamped, "/cmd_vel_compensated")
    ex = make_executor(ctx, comp, probe)
    drive(ex, Driver(probe), 0.3, v_d=0.1)
    assert spin_until(ex, lambda: len(out.msgs) >= 3)
    assert out.msgs[-1].twist.linear.x == pytest.approx(0.1)


def test_ik_straight_on_flat_ground(ctx: Context) -> None:
    ik = InverseKinematicsNode(context=ctx)
    probe = Node("probe", context=ctx)
    out = Collector(probe, Float64MultiArray, "/inverse_kinematics/wheel_targets")
    driver = Driver(probe)
    ex = make_executor(ctx, ik, probe)
    for _ in range(20):
        driver.publish_state()
        driver.publish_cmd(0.1)
        spin_for(ex, 0.01)
        driver.publish_cmd(0.15, compensated=True)
        spin_for(ex, 0.01)
    assert spin_until(ex, lambda: len(out.msgs) >= 3)
    tm = decode_targets(out.msgs[-1])
    assert tm.ok and tm.targets is not None
    t = tm.targets
    # straight, level, rockers at 0: every wheel rolls at the body speed, unsteered
    np.testing.assert_allclose(t.v_nominal, [0.1] * 4, atol=1e-9)
    np.testing.assert_allclose(t.v_compensated, [0.15] * 4, atol=1e-9)
    np.testing.assert_allclose(t.delta_nominal, 0.0, atol=1e-9)
    np.testing.assert_allclose(t.delta_compensated, 0.0, atol=1e-9)
    assert t.v_d == pytest.approx(0.1)
    assert out.msgs[-1].layout.dim[0].label.split(",")[0] == "v_nominal"


def test_ik_turning_gives_ackermann_angles(ctx: Context) -> None:
    ik = InverseKinematicsNode(context=ctx)
    probe = Node("probe", context=ctx)
    out = Collector(probe, Float64MultiArray, "/inverse_kinematics/wheel_targets")
    driver = Driver(probe)
    ex = make_executor(ctx, ik, probe)
    v, w = 0.1, 0.2

    def targets() -> Any:
        return decode_targets(out.msgs[-1]).targets if out.msgs else None

    # inputs until the IK answers with targets (bounded: 500 rounds of 0.02 s)
    for _ in range(500):
        driver.publish_state()
        driver.publish_cmd(v, w)
        driver.publish_cmd(v, w, compensated=True)
        spin_for(ex, 0.02)
        if len(out.msgs) >= 3 and targets() is not None:
            break
    t = targets()
    assert t is not None
    l, d = 0.25, 0.22                   # El-Dorado II's URDF: wheel 1 at (l, d, -h)
    # wheel 1 (front left, at x = l, y = d): velocity (v - w*d, w*l): delta = atan(w l/(v - w d))
    assert t.delta_nominal[0] == pytest.approx(math.atan2(w * l, v - w * d), abs=1e-6)
    assert t.v_nominal[0] == pytest.approx(math.hypot(v - w * d, w * l), abs=1e-6)


class MuxRig:
    """A mux with a probe that feeds it inputs and records its commands."""

    def __init__(self, ctx: Context, method: str = "M2", **params: object) -> None:
        overrides = [Parameter("method", value=method)] + [
            Parameter(k, value=v) for k, v in params.items()]
        self.mux = WheelCommandMuxNode(context=ctx, parameter_overrides=overrides)
        self.probe = Node("probe", context=ctx)
        self.wheels = Collector(self.probe, Float64MultiArray, WHEEL_TOPIC)
        self.steer = Collector(self.probe, Float64MultiArray, STEER_TOPIC)
        self.targets = self.probe.create_publisher(Float64MultiArray,
                                                   "/inverse_kinematics/wheel_targets", 10)
        self.slip = self.probe.create_publisher(Float64MultiArray, "/slip_estimator/slip", 10)
        self.driver = Driver(self.probe)
        self.ex = make_executor(ctx, self.mux, self.probe)

    def step(self, targets: list[float] | Float64MultiArray, v_d: float = 0.1, n: int = 1,
             slip: list[float] | None = None) -> None:
        """Publish ``n`` periods of targets (a row list of 16 + v_d, or a raw message)."""
        for _ in range(n):
            if slip is not None:
                self.slip.publish(Float64MultiArray(data=slip))
            spin_for(self.ex, 0.005)
            if isinstance(targets, Float64MultiArray):
                msg = targets
            else:
                msg = encode_targets(target_set(targets, v_d),
                                     self.probe.get_clock().now().nanoseconds)
            self.targets.publish(msg)
            spin_for(self.ex, 0.02)


def target_set(rows: list[float], v_d: float) -> TargetSet:
    a = np.asarray(rows, dtype=float)
    return TargetSet(v_nominal=a[0:4], v_compensated=a[4:8], delta_nominal=a[8:12],
                     delta_compensated=a[12:16], v_d=v_d)


TARGETS = [0.10, 0.12, 0.08, 0.10,  0.20, 0.22, 0.18, 0.20,  0.0, 0.0, 0.0, 0.0,
           0.05, -0.05, 0.05, -0.05]


@pytest.mark.parametrize(("method", "expected"), [
    ("M1", [0.1 / R_S] * 4),                                   # v_d / r_s for all
    ("M2", [v / R_S for v in TARGETS[0:4]]),                   # nominal IK v_i / r_s
    ("M3", [v / R_S for v in TARGETS[4:8]]),                   # compensated IK v_i / r_s
    ("SLIP_FF", [v / (R_S * (1 - 0.25)) for v in TARGETS[0:4]]),  # Eq. 12, s = 0.25
])
def test_mux_laws(ctx: Context, method: str, expected: list[float]) -> None:
    rig = MuxRig(ctx, method, alpha_max=10000.0)
    rig.step(TARGETS, n=10, slip=[0.25] * 4)
    assert rig.wheels.msgs, "mux published nothing"
    np.testing.assert_allclose(rig.wheels.msgs[-1].data, expected, rtol=1e-9)
    steer = TARGETS[12:16] if method == "M3" else TARGETS[8:12]
    np.testing.assert_allclose(rig.steer.msgs[-1].data, steer)


def test_mux_method_switch_at_run_time(ctx: Context) -> None:
    rig = MuxRig(ctx, "M2", alpha_max=10000.0)
    rig.step(TARGETS, n=5)
    assert rig.mux.set_parameters([Parameter("method", value="M3")])[0].successful
    rig.step(TARGETS, n=5)
    np.testing.assert_allclose(rig.wheels.msgs[-1].data, [v / R_S for v in TARGETS[4:8]])
    refused = rig.mux.set_parameters([Parameter("method", value="M4")])[0]
    assert not refused.successful and "M4" in refused.reason


def test_mux_limits_speed_and_acceleration(ctx: Context) -> None:
    rig = MuxRig(ctx, "M1", omega_max=1.5, alpha_max=5.0)
    rig.step(TARGETS, v_d=1.0, n=30)            # v_d/r_s = 10.3 rad/s, far above 1.5
    cmds = np.array([m.data for m in rig.wheels.msgs])
    assert np.all(np.abs(cmds) <= 1.5 + 1e-12)
    assert np.max(cmds) == pytest.approx(1.5)   # reached the speed limit in ~0.75 s
    # from 0 at the first answer, at most 5 rad/s^2 x the time since, counted as the
    # limiter counts it: by the stamps of the targets each command answers (its tag).
    # Not by the receive times: a stall of this process between two of the rig's steps
    # (a 90 ms gap of the stamps, in a serial fast tier) is a larger step of the limiter
    # while the receive times bunch
    tags = [command_tag(m) for m in rig.wheels.msgs]
    answers = np.array([t not in (None, WATCHDOG) for t in tags])
    stamps = np.array([t if a else 0 for t, a in zip(tags, answers, strict=True)]) * 1e-9
    assert answers.sum() >= 20
    first = int(np.argmax(answers))
    assert np.all(cmds[:first] == 0.0)          # the watchdog's zeros before any targets
    rising = answers & (cmds[:, 0] < 1.5)
    assert np.all(cmds[rising, 0] <= 5.0 * (stamps[rising] - stamps[first]) + 1e-9)


@pytest.mark.parametrize("bad", [
    [math.nan] * 16, [math.inf] + [0.1] * 15, [0.1] * 15, [0.1] * 17, [],
])
def test_mux_never_forwards_bad_targets(ctx: Context, bad: list[float]) -> None:
    # a 2 s input timeout: a loaded machine must not let the watchdog's stop in
    rig = MuxRig(ctx, "M2", alpha_max=10000.0, input_timeout=2.0)
    rig.step(TARGETS, n=3)
    before = len(rig.wheels.msgs)
    last = list(rig.wheels.msgs[-1].data)
    rig.step(Float64MultiArray(data=bad), n=3)
    for m in rig.wheels.msgs:
        assert len(m.data) == 4 and all(math.isfinite(x) for x in m.data)
    # no new command came from the bad targets: the last good one is held, or the
    # watchdog stops the wheels (zero), never anything made from the bad values
    assert all(list(m.data) in (last, [0.0] * 4) for m in rig.wheels.msgs[before:])


def test_mux_refuses_non_finite_slip(ctx: Context) -> None:
    rig = MuxRig(ctx, "SLIP_FF", alpha_max=10000.0, input_timeout=1.0)
    rig.step(TARGETS, n=5, slip=[0.25] * 4)
    rig.step(TARGETS, n=5, slip=[0.25, math.nan, 0.25, 0.25])   # within the 1 s timeout
    assert rig.wheels.msgs
    for m in rig.wheels.msgs:
        assert all(math.isfinite(x) for x in m.data)
    # the NaN estimates were dropped, not read as s = 0: Eq. 12 with the last good s = 0.25
    np.testing.assert_allclose(rig.wheels.msgs[-1].data,
                               [v / (R_S * (1 - 0.25)) for v in TARGETS[0:4]], rtol=1e-9)


def test_mux_slip_ff_stops_on_stale_slip(ctx: Context) -> None:
    rig = MuxRig(ctx, "SLIP_FF", alpha_max=10000.0, input_timeout=0.2)
    rig.step(TARGETS, n=3, slip=[0.25] * 4)
    assert max(rig.wheels.msgs[-1].data) > 0.0
    rig.step(TARGETS, n=15)       # targets and state keep coming, slip estimates do not
    assert max(abs(x) for x in rig.wheels.msgs[-1].data) == 0.0


def test_mux_refuses_impossible_limits_and_keeps_its_state(ctx: Context) -> None:
    # a 2 s input timeout: a loaded machine must not let the watchdog's stop in
    rig = MuxRig(ctx, "M2", alpha_max=10000.0, input_timeout=2.0)
    bad = rig.mux.set_parameters([Parameter("omega_max", value=0.0)])[0]
    assert not bad.successful and "omega_max" in bad.reason
    rig.step(TARGETS, n=3)
    np.testing.assert_allclose(rig.wheels.msgs[-1].data, [v / R_S for v in TARGETS[0:4]])


def test_compensator_refuses_empty_saturation_band(ctx: Context) -> None:
    comp = VelocityCompensatorNode(context=ctx)
    assert comp.set_parameters([Parameter("v_max", value=0.0)])[0].successful
    # each value is inside its own range, but v_min = v_max = 0 leaves no output band
    res = comp.set_parameters([Parameter("v_min", value=0.0)])[0]
    assert not res.successful and "v_min" in res.reason
    assert comp.get_parameter("v_min").value == pytest.approx(-0.5)


def test_missing_targets_stop_the_wheels(ctx: Context) -> None:
    timeout, period = 0.2, 0.05
    rig = MuxRig(ctx, "M2", alpha_max=10000.0, input_timeout=timeout,
                 watchdog_period=period)
    rig.step(TARGETS, n=10)
    assert max(rig.wheels.msgs[-1].data) > 0.0
    t_stop = time.monotonic()
    # the targets stop (the IK has no odometry): the watchdog must stop the wheels
    spin_for(rig.ex, 0.6)
    zero_at = next(t for m, t in zip(rig.wheels.msgs, rig.wheels.times, strict=True)
                   if t > t_stop and max(abs(x) for x in m.data) == 0.0)
    # stops once the input is older than the timeout, at the next watchdog tick
    assert zero_at - t_stop < timeout + period + 0.1
    assert all(max(abs(x) for x in m.data) == 0.0
               for m, t in zip(rig.wheels.msgs, rig.wheels.times, strict=True) if t > zero_at)


def test_a_standstill_winds_the_wheels_down_and_an_estop_stops_them_at_once(
        ctx: Context) -> None:
    # 4 rad/s^2: the way down (0.31 s) longer than a stall of a loaded test process (a
    # serial fast tier once took 1.18 rad/s to zero in one step at 10 rad/s^2: the ramp
    # counts the steady time that passed, as it must)
    decel, period = 4.0, 0.05
    # a 2 s input timeout: a loaded machine must not let the watchdog's stale stop in
    rig = MuxRig(ctx, "M2", alpha_max=10000.0, stop_deceleration=decel,
                 watchdog_period=period, input_timeout=2.0)
    cmd = rig.probe.create_publisher(Twist, "/cmd_vel", 10)
    client = rig.probe.create_client(SetBool, "/wheel_command_mux/estop")
    assert client.wait_for_service(timeout_sec=10.0)
    rig.step(TARGETS, n=5)
    start = np.array(rig.wheels.msgs[-1].data)
    np.testing.assert_allclose(start, [v / R_S for v in TARGETS[0:4]])     # M2
    before, t_ask = len(rig.wheels.msgs), time.monotonic()
    cmd.publish(Twist())                                     # zero: asks for a standstill
    rig.step(TARGETS, n=40)                                  # the targets keep coming
    vals = np.array([m.data for m in rig.wheels.msgs[before:]])
    times = np.array(rig.wheels.times[before:])
    stopped = np.flatnonzero(np.all(vals == 0.0, axis=1))
    assert stopped.size, "the wheels never reached zero"
    # the fastest wheel (0.12 / r_s = 1.24 rad/s) at 4 rad/s^2 takes 0.31 s; zeros
    # within that plus one watchdog period after the wind-down's first step (0.2 s
    # slack for delivery and the rig's steps on a loaded machine).  Timed from the first
    # slower command, not from the request: the zero Twist is read at the mux's next
    # period, which a loaded machine delays (0.386 s from the request against 0.374 s
    # once at load 12)
    duration = float(np.max(start)) / decel
    slower = np.flatnonzero(np.any(vals < start - 1e-12, axis=1))
    assert slower.size and slower[0] <= stopped[0]
    assert times[stopped[0]] - times[slower[0]] < duration + period + 0.2
    assert times[stopped[0]] > t_ask
    way = vals[:stopped[0]]
    # not zeros at once: on the way down, every wheel in proportion to where it was,
    # never up and never against the travel; then zeros held while the standstill stands
    assert np.any((way.max(axis=1) > 0.0) & (way.max(axis=1) < 0.9 * start.max()))
    assert np.all(np.diff(vals, axis=0) <= 1e-12) and np.all(vals >= 0.0)
    np.testing.assert_allclose(way / start, np.repeat(way[:, :1] / start[0], 4, axis=1),
                               rtol=1e-9)
    assert np.all(vals[stopped[0]:] == 0.0)
    # a command again: the law runs (alpha_max 10^4: back at once); an e-stop is zeros
    # at once, the first command after the call, no wind-down
    cmd.publish(Twist(linear=Vector3(x=0.1)))
    rig.step(TARGETS, n=5)
    np.testing.assert_allclose(rig.wheels.msgs[-1].data, start)
    before = len(rig.wheels.msgs)
    fut = client.call_async(SetBool.Request(data=True))
    assert spin_until(rig.ex, fut.done)
    assert rig.wheels.msgs[before:] and list(rig.wheels.msgs[before].data) == [0.0] * 4


def test_estop_latches_until_released(ctx: Context) -> None:
    rig = MuxRig(ctx, "M2", alpha_max=10000.0)
    client = rig.probe.create_client(SetBool, "/wheel_command_mux/estop")
    assert client.wait_for_service(timeout_sec=10.0)
    rig.step(TARGETS, n=5)
    fut = client.call_async(SetBool.Request(data=True))
    assert spin_until(rig.ex, fut.done)
    assert fut.result().success
    rig.step(TARGETS, n=5)
    assert max(abs(x) for x in rig.wheels.msgs[-1].data) == 0.0
    fut = client.call_async(SetBool.Request(data=False))
    assert spin_until(rig.ex, fut.done)
    rig.step(TARGETS, n=5)
    assert max(rig.wheels.msgs[-1].data) > 0.0
