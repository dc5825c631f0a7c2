"""A rover's chain joints at an odometry stamp (slipctl.core.inputs.chain_joints): the one
pairing rule of the inverse kinematics and the slip estimator."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slipctl.core.errors import Problem
from slipctl.core.inputs.chain_joints import ChainJointReader, ChainState, OdometryWait
from slipctl.core.inputs.joints import JointHistory
from slipctl.core.inputs.odometry import OdomSample
from slipctl.core.inputs.plausibility import InputLimits

NAN = math.nan
READER = ChainJointReader("test4", chain_joints=("steer_l", "rocker"), chain_index=(3, 0),
                          n_joints=5, wheel_joints=("w1", "w2"), other_joints=("cam",),
                          tolerance=0.02, limits=InputLimits(max_joint_rate=10.0,
                                                             max_joint_angle=3.0,
                                                             max_wheel_speed=30.0))


def history(*msgs: tuple[float, dict[str, tuple[float, float]]]) -> JointHistory:
    h = JointHistory()
    for t, joints in msgs:
        names = tuple(joints)
        h.update(names, [joints[n][0] for n in names], [joints[n][1] for n in names], [], t)
    return h


def test_angles_and_rates_land_in_their_places() -> None:
    h = history((1.0, {"w1": (0.0, 2.0), "w2": (0.0, 2.5), "steer_l": (0.3, 0.1),
                       "rocker": (-0.1, 0.2)}))
    state = READER.state(h, 1.01)                    # 0.01 s away: within 0.02 s
    assert isinstance(state, ChainState)
    assert state.q.tolist() == pytest.approx([-0.1, 0.0, 0.0, 0.3, 0.0])
    assert state.q_dot.tolist() == pytest.approx([0.2, 0.0, 0.0, 0.1, 0.0])


def test_the_rate_rule_is_per_joint_a_missing_or_implausible_rate_counts_as_0() -> None:
    # the rule kept: one joint without a rate (NaN) or with an absurd one (50 > 10 rad/s)
    # costs only that joint its rate, never the state
    h = history((1.0, {"w1": (0.0, 2.0), "w2": (0.0, 2.0), "steer_l": (0.3, 50.0),
                       "rocker": (-0.1, NAN)}))
    state = READER.state(h, 1.0)
    assert isinstance(state, ChainState)
    assert state.q_dot.tolist() == [0.0] * 5
    assert state.q[3] == pytest.approx(0.3)


def test_no_state_without_an_angle_near_the_stamp() -> None:
    h = history((1.0, {"w1": (0.0, 2.0), "w2": (0.0, 2.0), "steer_l": (0.3, 0.0),
                       "rocker": (-0.1, 0.0)}))
    p = READER.state(h, 1.05)                        # 0.05 s away: beyond 0.02 s
    assert isinstance(p, Problem) and p.key == "missing-joint angles"
    assert "steer_l, rocker" in p.text and "0.02 s" in p.text


def test_an_implausible_angle_refuses_the_state() -> None:
    h = history((1.0, {"w1": (0.0, 2.0), "w2": (0.0, 2.0), "steer_l": (4.0, 0.0),
                       "rocker": (-0.1, 0.0)}))
    p = READER.state(h, 1.0)
    assert isinstance(p, Problem) and p.key == "implausible-joints"
    assert "joint angles" in p.text


def test_joints_of_another_rover_are_named() -> None:
    h = history((1.0, {"fl": (0.0, 2.0), "cam": (0.0, 0.0)}))
    p = READER.state(h, 1.0)
    assert isinstance(p, Problem) and p.level == "error"
    assert "missing joints ['w1', 'w2', 'steer_l', 'rocker']" in p.text
    assert "unexpected joints ['fl']" in p.text       # cam is the rover's: not unexpected


def test_before_any_joint_state_it_waits_and_says_so_not_a_mismatch() -> None:
    # an /odom before the driver's first /joint_states: nothing received is no rover
    # of the wrong joints (it used to read "missing joints [all of them]", an error)
    p = READER.state(JointHistory(), 1.0)
    assert isinstance(p, Problem) and p.key == "no-joints" and p.level == "warn"
    assert "waiting for /joint_states" in p.text and "test4" in p.text


def test_wheel_speeds_from_velocity_or_from_the_slope_of_positions() -> None:
    # w1 sends a velocity (times the factor 0.5); w2 only positions, 1 rad per 0.1 s
    msgs = [(1.0 + 0.01 * k, {"w1": (0.0, 4.0), "w2": (0.1 * k, NAN)}) for k in range(11)]
    h = history(*msgs)
    speeds = READER.wheel_speeds(h, 1.05, rate_window=0.1, factor=0.5)
    # w2: slope 0.1 rad / 0.01 s = 10 (in the driver's unit) times 0.5
    assert speeds == pytest.approx((2.0, 5.0))


def test_implausible_wheel_speeds_are_refused() -> None:
    h = history((1.0, {"w1": (0.0, 40.0), "w2": (0.0, 1.0)}))
    p = READER.wheel_speeds(h, 1.0, rate_window=0.1)
    assert isinstance(p, Problem) and "wheel speeds" in p.text and "+-30" in p.text


def odom(t: float) -> OdomSample:
    return OdomSample(position=(0.0, 0.0, 0.0), quaternion=(0.0, 0.0, 0.0, 1.0),
                      R=np.eye(3), v_body=(0.0, 0.0, 0.0), w_body=(0.0, 0.0, 0.0),
                      stamp=t, stamp_ns=round(t * 1e9))


def test_odometry_waits_for_joint_samples_at_or_after_its_stamp() -> None:
    h = JointHistory(horizon=0.5)
    w = OdometryWait()
    w.add(odom(1.0))
    assert list(w.ready(h, ("a",), "r")) == []                  # no joints yet: wait
    h.update(("a",), [0.0], [0.0], [], 0.99)
    assert list(w.ready(h, ("a",), "r")) == []                  # older than the odometry
    h.update(("a",), [0.0], [0.0], [], 1.01)
    got = list(w.ready(h, ("a",), "r"))
    assert [g.stamp for g in got] == [1.0]                      # type: ignore[union-attr]


def test_odometry_far_ahead_of_the_encoders_is_given_up_with_the_reason() -> None:
    h = JointHistory(horizon=0.5)
    h.update(("x",), [0.0], [0.0], [], 1.0)                      # another rover's joint
    w = OdometryWait()
    for t in (1.0, 1.2, 1.6):                                    # 0.6 s > 0.5 s ahead
        w.add(odom(t))
    got = list(w.ready(h, ("a",), "rover r"))
    assert len(got) == 1 and isinstance(got[0], Problem)
    assert got[0].key == "mismatch" and "fit rover r: missing joints ['a']" in got[0].text
