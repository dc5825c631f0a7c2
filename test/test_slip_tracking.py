"""The live slip estimate of one rover without ROS (slipctl.core.control.slip_tracking):
the slip estimator node's pairing, restarts and filter, and the pose stream's intake
(slipctl.core.inputs.odometry.PoseIntake)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from slipctl.core.control.slip_estimation import SlipEstimate
from slipctl.core.control.slip_tracking import SlipTracker, SlipTracking
from slipctl.core.errors import DomainError, Problem
from slipctl.core.inputs.odometry import OdomSample, PoseIntake
from slipctl.core.inputs.plausibility import InputLimits
from slipctl.core.inputs.pose_rate import BodyMotion, PoseRateParams
from slipctl.core.rover.driven import DrivenRover
from slipctl.core.rover.rover_file import default_rover

ROVER = DrivenRover.from_model(default_rover())
LIMITS = InputLimits()
SETTINGS = SlipTracking(tau=0.0, v_min=0.01, sync_tolerance=0.02, rate_window=0.1,
                        restart_gap=0.5)
V = 0.08                       # body speed [m/s]
OMEGA = 0.1 / ROVER.r_s        # every wheel's r_s * omega = 0.1 m/s


def odom(t: float, v: float = V) -> OdomSample:
    return OdomSample(position=(0.0, 0.0, 0.0), quaternion=(0.0, 0.0, 0.0, 1.0),
                      R=np.eye(3), v_body=(v, 0.0, 0.0), w_body=(0.0, 0.0, 0.0), stamp=t,
                      stamp_ns=round(t * 1e9))


def joints(t: float, omega: float = OMEGA) -> tuple[Any, ...]:
    """One joint-state message of the rover at ``t`` [s]: the wheels at ``omega``
    [rad/s], the rockers and the steering at 0."""
    names = ROVER.wheel_joints + ROVER.chain_joints
    velocity = [omega] * len(ROVER.wheel_joints) + [0.0] * len(ROVER.chain_joints)
    return names, [0.0] * len(names), velocity, [], t


def tracker(settings: SlipTracking = SETTINGS) -> SlipTracker:
    return SlipTracker(ROVER, settings, LIMITS, joint_history=0.5)


def estimates(results: Any) -> list[SlipEstimate]:
    return [r for r in results if isinstance(r, SlipEstimate)]


def test_an_odometry_sample_with_its_joints_gives_eq3() -> None:
    t = tracker()
    assert list(t.add_joints(*joints(1.0))) == []          # no odometry yet
    got = estimates(t.add_odometry(odom(1.0)))
    # level ground, straight ahead, no filter: Eq. 3 driving, s = (0.1 - 0.08) / 0.1
    assert len(got) == 1
    np.testing.assert_allclose(got[0].slip, [0.2] * 4, atol=1e-9)
    np.testing.assert_allclose(got[0].slip_angle, [0.0] * 4, atol=1e-9)


def test_odometry_waits_for_joint_samples_at_or_after_its_stamp() -> None:
    t = tracker()
    t.add_joints(*joints(0.99))
    assert list(t.add_odometry(odom(1.0))) == [] and t.pending == 1
    got = estimates(t.add_joints(*joints(1.01)))           # 0.01 s away: within 0.02
    assert len(got) == 1 and t.pending == 0


def test_odometry_far_ahead_of_the_encoders_is_given_up_with_the_reason() -> None:
    t = tracker()
    t.add_joints(*joints(0.5))                             # the encoders stopped at 0.5 s
    assert list(t.add_odometry(odom(1.0))) == []
    # 0.6 s later, beyond the 0.5 s joint history: the first sample is given up
    got = list(t.add_odometry(odom(1.6)))
    assert len(got) == 1 and isinstance(got[0], Problem)
    assert got[0].key == "no-joints" and got[0].text.startswith("no slip estimate: ")
    assert "wheel_1_joint" in got[0].text and "1.000 s" in got[0].text
    assert t.pending == 1


def test_a_repeated_stamp_is_skipped_and_one_that_goes_back_restarts_the_filter() -> None:
    t = tracker(SlipTracking(tau=1.0, v_min=0.01, sync_tolerance=0.02, rate_window=0.1,
                             restart_gap=0.5))
    t.add_joints(*joints(1.0))
    assert len(estimates(t.add_odometry(odom(1.0)))) == 1
    assert list(t.add_odometry(odom(1.0))) == []            # the same stamp again
    t.add_joints(*joints(1.1, omega=0.2 / ROVER.r_s))
    filtered = estimates(t.add_odometry(odom(1.1)))[0]
    # filtered: r_s*omega moved a = 1 - exp(-0.1) = 0.095 of the way from 0.1 to 0.2
    a = 1.0 - math.exp(-0.1)
    assert filtered.surface_speed[0] == pytest.approx(0.1 + a * 0.1, rel=1e-9)
    t.add_joints(*joints(0.5, omega=0.2 / ROVER.r_s))       # the source restarted
    got = list(t.add_odometry(odom(0.5)))
    assert isinstance(got[0], Problem) and got[0].key == "restart-back"
    assert "slip filter restarted" in got[0].text
    # restarted: the filter starts from the new values, s = (0.2 - 0.08) / 0.2
    assert isinstance(got[1], SlipEstimate)
    np.testing.assert_allclose(got[1].slip, [0.6] * 4, atol=1e-9)


def test_the_speed_factor_scales_the_encoders_to_rad_per_s() -> None:
    t = tracker(SlipTracking(tau=0.0, v_min=0.01, sync_tolerance=0.02, rate_window=0.1,
                             restart_gap=0.5, speed_factor=0.5))
    t.add_joints(*joints(1.0, omega=2.0 * OMEGA))          # twice the value, half the unit
    np.testing.assert_allclose(estimates(t.add_odometry(odom(1.0)))[0].slip, [0.2] * 4,
                               atol=1e-9)


def test_bad_settings_are_refused_before_anything_changes() -> None:
    t = tracker()
    with pytest.raises(DomainError, match="tau"):
        t.configure(SlipTracking(tau=-1.0, v_min=0.01, sync_tolerance=0.02,
                                 rate_window=0.1, restart_gap=0.5), LIMITS)
    assert t.settings is SETTINGS


def test_a_new_rover_forgets_the_waiting_samples() -> None:
    t = tracker()
    t.add_odometry(odom(1.0))
    t.use_rover(ROVER)
    assert t.pending == 0 and not t.joints.names


def test_malformed_joint_states_raise_at_once() -> None:
    names, position, velocity, effort, stamp = joints(1.0)
    with pytest.raises(DomainError, match="values"):
        tracker().add_joints(names, position[:-1], velocity, effort, stamp)


# ------------------------------------------------------------------ the pose intake


def pose_intake() -> PoseIntake:
    def convert(msg: Any, limits: InputLimits) -> Any:
        if msg is None:
            raise DomainError("pose is not finite: position (nan, 0, 0)")
        return msg

    def to_sample(motion: BodyMotion, limits: InputLimits) -> OdomSample:
        sample = odom(motion.stamp, float(motion.v_body[0]))
        return sample

    return PoseIntake(convert, to_sample, LIMITS, PoseRateParams(window=0.1))


def test_a_pose_stream_gives_its_velocity_at_the_window_mean_time() -> None:
    intake = pose_intake()
    got = []
    for k in range(12):                                    # 100 Hz, 0.3 m/s along x
        t = 1.0 + 0.01 * k
        got.append(intake.take((round(t * 1e9), (0.3 * t, 0.0, 0.0), (0, 0, 0, 1.0)), t))
    samples = [g.sample for g in got if g.sample is not None]
    assert samples and all(g.problem is None for g in got)  # filling: no reason given
    # the line through the window: its slope 0.3 m/s, stamped at the window's mean time
    assert samples[-1].v_body[0] == pytest.approx(0.3, rel=1e-9)
    assert samples[-1].stamp < 1.11


def test_a_refused_pose_and_a_gap_come_back_as_reasons() -> None:
    intake = pose_intake()
    bad = intake.take(None, 1.0)
    assert bad.sample is None and bad.problem is not None
    assert bad.problem.key == "pose" and "pose dropped: pose is not finite" in bad.problem.text
    intake.take((round(1e9), (0.0, 0.0, 0.0), (0, 0, 0, 1.0)), 1.0)
    # the same pose again 1 s later: a held repeat (slipctl.core.inputs.holds), dropped
    # without a line (a hold is said only when it covers most of the time)
    held = intake.take((round(2e9), (0.0, 0.0, 0.0), (0, 0, 0, 1.0)), 2.0)
    assert held.sample is None and held.problem is None
    gap = intake.take((round(3e9), (1e-3, 0.0, 0.0), (0, 0, 0, 1.0)), 3.0)  # 1 s > 0.25
    assert gap.problem is not None and gap.problem.key == "pose-gap"
    assert "so far: samples 3, held 1, gaps 1" in gap.problem.text


def test_a_pose_stream_held_most_of_its_time_is_said() -> None:
    intake = pose_intake()
    said = []
    for k in range(400):                 # 100 Hz, 4 s; solved one sample in five
        t = 1.0 + 0.01 * k
        x = 0.3 * (1.0 + 0.01 * (k - k % 5))
        got = intake.take((round(t * 1e9), (x, 0.0, 0.0), (0, 0, 0, 1.0)), t)
        if got.problem is not None:
            said.append((t, got.problem))
    # held 4 intervals in 5 (80 %, over 50 %): said from 2 s on (HELD_SAY_AFTER), with
    # every held sample after that (ProblemLog throttles the line by its key)
    assert said and said[0][0] == pytest.approx(3.01, abs=0.011)
    assert {p.key for _, p in said} == {"pose-held"}
    assert "held (the same pose repeated with fresh stamps) for 80 %" in said[-1][1].text


def test_a_pose_stamped_ahead_of_the_clock_is_refused() -> None:
    got = pose_intake().take((round(5e9), (0.0, 0.0, 0.0), (0, 0, 0, 1.0)), 1.0)
    assert got.problem is not None and "ahead of the clock" in got.problem.text


def test_wheel_odometry_is_said_once_live() -> None:
    # the odometry a fixed 0.8 of the wheels' r_s * omega at every sample: slip-blind
    # (issue 29 item 7); said once when 50 moving samples are in, not again
    t = tracker()
    said: list[Problem] = []
    for k in range(120):
        stamp = 1.0 + 0.02 * k
        list(t.add_joints(*joints(stamp)))
        said += [r for r in t.add_odometry(odom(stamp)) if isinstance(r, Problem)]
    assert [p.key for p in said] == ["slip-blind"]
    assert "cannot see slip" in said[0].text and "\n" not in said[0].text
    assert t.blind.blind and t.blind.residual < 1e-6
    # a body speed that changes while the wheels do not: not slip-blind
    u = tracker()
    for k in range(120):
        stamp = 1.0 + 0.02 * k
        list(u.add_joints(*joints(stamp)))
        list(u.add_odometry(odom(stamp, V * (1 + 0.2 * math.sin(k / 5)))))
    assert not u.blind.blind and u.blind.residual > 0.05
