"""One odd message must neither crash the controller nor run it away (issue: crashes
on one message, runaway commands from one implausible sample)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest
from geometry_msgs.msg import TwistStamped
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray

from slipctl.core.control.modes import TargetSet
from slipctl.nodes.wheel_command_mux import WheelCommandMuxNode
from slipctl.ros import topics
from slipctl.ros.convert import encode_targets, time_from_ns
from test.faults.rig import Controller, assert_commands_safe, controller
from test.rosutil import Collector, make_executor, ros_context, spin_for, spin_until


@pytest.fixture
def ctx() -> Iterator[Context]:
    with ros_context() as c:
        yield c


def once(fault: Callable[[Any], Any], at: int, n: int = 1) -> Callable[[Any], Any]:
    """A tamper hook applying ``fault`` to messages ``at`` .. ``at + n - 1`` only."""
    count = [0]

    def hook(msg: Any) -> Any:
        count[0] += 1
        return fault(msg) if at <= count[0] < at + n else msg

    return hook


def v_c_series(rig: Controller) -> Collector:
    return Collector(rig.rover.node, TwistStamped, topics.CMD_VEL_COMPENSATED)


def window(c: Collector, t0: float, t1: float) -> list[float]:
    return [m.twist.linear.x for m, t in zip(c.msgs, c.times, strict=True) if t0 <= t < t1]


def quat_overflow(msg: Any) -> Any:
    (msg.pose.pose.orientation if hasattr(msg, "pose") else msg.orientation).x = 1e300
    return msg


def test_an_overflowing_quaternion_is_dropped_not_fatal(
        ctx: Context, capfd: pytest.CaptureFixture[str]) -> None:
    with controller(ctx, imu=True) as rig:
        rig.rover.tamper["odom"] = once(quat_overflow, 40)       # at ~2 s
        rig.rover.tamper["imu"] = once(quat_overflow, 40)
        rig.spin(4.0)                       # an exception in any callback would end this
        late = rig.rover.commands_after(time.monotonic() - 1.0)
        assert late and max(c.data[0] for c in late) > 1.0     # still driving
        assert_commands_safe(rig.rover.commands)
    err = capfd.readouterr().err
    assert "odometry dropped: odometry orientation" in err and "1e+300" in err
    assert "Traceback" not in err and "RuntimeWarning" not in err


def test_one_absurd_twist_changes_nothing(ctx: Context,
                                          capfd: pytest.CaptureFixture[str]) -> None:
    def spike(msg: Any) -> Any:
        msg.twist.twist.linear.x = 1.0e3        # finite, absurd for a 0.2 m/s rover
        return msg

    with controller(ctx) as rig:
        vc = v_c_series(rig)
        rig.spin(3.0)
        t_fault = time.monotonic()
        rig.rover.tamper["odom"] = once(spike, 1)
        rig.spin(1.5)
        before = window(vc, t_fault - 1.0, t_fault)
        after = window(vc, t_fault, t_fault + 1.5)
        # v_c stays where it was (the sample is refused whole); without the bound it
        # went to v_max = 0.5 and stayed there for over a minute
        assert max(after) <= max(before) + 0.02
        assert_commands_safe(rig.rover.commands)
    assert "outside +-2 m/s" in capfd.readouterr().err


def test_one_absurd_joint_state_leaves_the_slip_estimate_alone(
        ctx: Context, capfd: pytest.CaptureFixture[str]) -> None:
    def spike(msg: Any) -> Any:
        msg.velocity = [1.0e6] * len(msg.name)
        return msg

    with controller(ctx) as rig:
        slips = Collector(rig.rover.node, Float64MultiArray, topics.SLIP)
        rig.spin(4.0)
        t_fault = time.monotonic()
        # 0.1 s of absurd encoder speeds (5 messages): some odometry stamps pair with them
        rig.rover.tamper["joints"] = once(spike, 1, n=5)
        rig.spin(1.0)
        after = [m.data[0] for m, t in zip(slips.msgs, slips.times, strict=True)
                 if t > t_fault]
        # the 0.1 slip of the model, never the -1 an unbounded filter state held
        assert min(after) > -0.1 and np.median(after) == pytest.approx(0.1, abs=0.02)
    assert "wheel speeds (1e+06" in capfd.readouterr().err


def test_absurd_cmd_vel_is_refused_and_logged(ctx: Context,
                                              capfd: pytest.CaptureFixture[str]) -> None:
    with controller(ctx) as rig:
        # 6 s: settled (the compensator's measurement low-pass, two 0.5 s stages, is
        # 99 % through after 3.3 s; the loop around it takes longer)
        rig.spin(6.0)
        recent = [c.data[0] for c in rig.rover.commands_after(time.monotonic() - 1.0)]
        normal, peak = float(np.median(recent)), max(recent)
        t_fault = time.monotonic()

        def absurd(msg: Any) -> Any:
            msg.linear.x = 1.0e3
            msg.angular.z = 50.0
            return msg

        rig.cmd.tamper = absurd
        rig.spin(1.0)
        during = rig.rover.commands_after(t_fault)
        # v_d is refused, then missing (v_d = 0 after input_timeout): never saturating
        # (1000 m/s taken would pin the wheel at omega_max = 3 rad/s); the filtered loop
        # may still creep up by a fraction of a per cent
        assert max(c.data[0] for c in during) <= peak * 1.01
        assert during[-1].data == [0.0] * 4
        rig.cmd.tamper = None
        rig.spin(6.0)                   # back from the stop through the filtered loop
        assert rig.rover.commands[-1].data[0] == pytest.approx(normal, rel=0.1)
    err = capfd.readouterr().err
    assert "/cmd_vel dropped: /cmd_vel linear.x (1000) m/s is outside +-2 m/s" in err


def test_a_stamp_from_the_future_does_not_switch_the_pid_off(
        ctx: Context, capfd: pytest.CaptureFixture[str]) -> None:
    def future(msg: Any) -> Any:
        s = msg.header.stamp
        msg.header.stamp = time_from_ns((s.sec + 86_400) * 1_000_000_000 + s.nanosec)
        return msg

    with controller(ctx) as rig:
        vc = v_c_series(rig)
        rig.spin(6.0)                   # settled (see the absurd /cmd_vel test)
        rig.rover.tamper["odom"] = once(future, 1)
        rig.spin(0.5)
        before = np.median(window(vc, time.monotonic() - 0.3, time.monotonic()))
        rig.rover.slip = 0.3            # the feedback must still answer more slip
        rig.spin(5.0)                   # settled again
        after = np.median(window(vc, time.monotonic() - 0.5, time.monotonic()))
        # P-only: v_c = v_d + kp (v_d - v) with v = v_c (1 - s) at steady state, so
        # v_c = v_d (1 + kp) / (1 + kp (1 - s)): kp = 2, v_d = 0.2, s 0.1 -> 0.3 gives
        # 0.214 -> 0.250 m/s; more slip, lower v, higher v_c
        assert after > before + 0.03
    assert "ahead of the clock" in capfd.readouterr().err


def test_duplicate_joint_names_are_refused(ctx: Context,
                                           capfd: pytest.CaptureFixture[str]) -> None:
    def dup(msg: Any) -> Any:
        msg.name = [msg.name[0], *msg.name[:-1]]
        return msg

    with controller(ctx) as rig:
        rig.rover.tamper["joints"] = dup
        rig.spin(1.0)
        assert_commands_safe(rig.rover.commands)
    assert "joint_states names repeat" in capfd.readouterr().err
    # (a repeated name in the estimator's wheel_joints parameter was refused here; since
    # issue 27 the joints are the rover model's, which refuses a repeated joint itself)


def test_mux_clips_steering_to_its_limit(ctx: Context,
                                         capfd: pytest.CaptureFixture[str]) -> None:
    limit = 0.5
    mux = WheelCommandMuxNode(context=ctx, parameter_overrides=[
        Parameter("method", value="M2"), Parameter("steering_limit", value=limit)])
    probe = Node("probe", context=ctx)
    steer = Collector(probe, Float64MultiArray, topics.STEERING_COMMANDS)
    pub = probe.create_publisher(Float64MultiArray, topics.WHEEL_TARGETS, 10)
    ex = make_executor(ctx, mux, probe)
    assert spin_until(ex, lambda: pub.get_subscription_count() > 0)
    far = np.array([2.0, -2.0, 0.3, math.pi])
    t = TargetSet(v_nominal=np.full(4, 0.1), v_compensated=np.full(4, 0.1),
                  delta_nominal=far, delta_compensated=far, v_d=0.1)
    for _ in range(5):
        pub.publish(encode_targets(t, probe.get_clock().now().nanoseconds))
        spin_for(ex, 0.02)
    assert steer.msgs
    np.testing.assert_allclose(steer.msgs[-1].data, [0.5, -0.5, 0.3, 0.5])
    assert "clipped to +-0.5 rad" in capfd.readouterr().err
