"""The wheel targets of one compensated command without ROS
(slipctl.core.control.wheel_targets): the inverse kinematics node's core."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slipctl.core.control.modes import TargetSet
from slipctl.core.control.wheel_targets import TargetRules, WheelTargetSolver
from slipctl.core.errors import DomainError
from slipctl.core.inputs.joints import JointHistory
from slipctl.core.inputs.plausibility import InputLimits
from test.test_slip_tracking import ROVER, joints, odom

RULES = TargetRules(steering_limit=10.0, max_odom_lag=0.1, sync_tolerance=0.02)
STAMP = round(1e9)                                 # the command's stamp, 1 s [ns]


def history(t: float = 1.0) -> JointHistory:
    h = JointHistory()
    h.update(*joints(t))
    return h


def solver(rules: TargetRules = RULES) -> WheelTargetSolver:
    return WheelTargetSolver(ROVER, rules, InputLimits())


def test_straight_ahead_every_wheel_drives_at_the_body_speed() -> None:
    got = solver().solve(STAMP, (0.1, 0.0), (0.08, 0.0), odom(1.0), history())
    assert isinstance(got, TargetSet)
    # level ground, no yaw: Eq. 14 gives every wheel centre the body's velocity
    np.testing.assert_allclose(got.v_compensated, [0.1] * 4, atol=1e-12)
    np.testing.assert_allclose(got.v_nominal, [0.08] * 4, atol=1e-12)
    np.testing.assert_allclose(got.delta_compensated, [0.0] * 4, atol=1e-12)
    assert got.v_d == 0.08


def test_the_steering_rule_clips_the_angles_and_keeps_the_speeds() -> None:
    free = solver().solve(STAMP, (0.0, 0.5), (0.0, 0.5), odom(1.0), history())
    clipped = solver(TargetRules(steering_limit=0.5, max_odom_lag=0.1,
                                 sync_tolerance=0.02)).solve(STAMP, (0.0, 0.5), (0.0, 0.5),
                                                             odom(1.0), history())
    assert isinstance(free, TargetSet) and isinstance(clipped, TargetSet)
    # on the spot, El-Dorado II's corner wheels steer to +-atan(l / d) = +-0.849 rad,
    # beyond the 0.5 rad limit: clipped to it, left and right mirrored
    assert abs(free.delta_compensated[0]) == pytest.approx(0.8491, abs=1e-4)
    np.testing.assert_allclose(clipped.delta_compensated, [-0.5, 0.5, -0.5, 0.5])
    np.testing.assert_allclose(clipped.v_compensated, free.v_compensated, rtol=1e-12)


def test_slip_angles_are_subtracted_only_while_compensated() -> None:
    rules = TargetRules(steering_limit=10.0, max_odom_lag=0.1, sync_tolerance=0.02,
                        compensate_slip_angle=True)
    s = solver(rules)
    s.set_slip_angles(np.full(4, 0.1))
    got = s.solve(STAMP, (0.1, 0.0), (0.1, 0.0), odom(1.0), history())
    assert isinstance(got, TargetSet)
    # Eq. 18: the heading turned by -beta, the speed along it v cos(beta)
    np.testing.assert_allclose(got.delta_compensated, [-0.1] * 4, atol=1e-12)
    np.testing.assert_allclose(got.v_compensated, [0.1 * math.cos(0.1)] * 4, rtol=1e-9)
    s.configure(RULES, InputLimits())                # compensation off: beta forgotten
    assert s.slip_angles.tolist() == [0.0] * 4


def test_implausible_slip_angles_are_refused_and_the_last_kept() -> None:
    s = solver()
    s.set_slip_angles(np.full(4, 0.2))
    with pytest.raises(DomainError, match="slip angles"):
        s.set_slip_angles(np.array([0.0, 0.0, 4.0, 0.0]))     # beyond pi
    assert s.slip_angles.tolist() == [0.2] * 4


@pytest.mark.parametrize(("odom_at", "joints_at", "reason"), [
    (None, 1.0, "no odometry sample at or before the command's stamp"),
    (0.8, 1.0, "odometry stale: 0.200 s old"),           # 1.0 - 0.8 > max_odom_lag 0.1
    (1.0, 0.9, "joint angles unavailable"),              # 0.1 s away: beyond 0.02 s
])
def test_no_targets_say_why(odom_at: float | None, joints_at: float, reason: str) -> None:
    got = solver().solve(STAMP, (0.1, 0.0), (0.1, 0.0),
                         None if odom_at is None else odom(odom_at), history(joints_at))
    assert isinstance(got, str) and reason in got


def test_a_wheel_at_rest_keeps_the_last_steering_angle() -> None:
    s = solver()
    turning = s.solve(STAMP, (0.0, 0.5), (0.0, 0.5), odom(1.0), history())
    stopped = s.solve(STAMP, (0.0, 0.0), (0.0, 0.0), odom(1.0), history())
    assert isinstance(turning, TargetSet) and isinstance(stopped, TargetSet)
    # no motion: no heading to steer to, the last compensated angle holds
    np.testing.assert_allclose(stopped.delta_compensated, turning.delta_compensated)
