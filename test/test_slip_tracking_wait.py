"""The odometry's wait for its joint samples in the live slip estimate
(slipctl.core.control.slip_tracking, slipctl.core.inputs.chain_joints.OdometryWait;
issue 29 item 2 under load): bounded by the joint history's horizon in time, every
sample dropped counted and said; joint states that come late, in bursts, give the
estimates of prompt ones; a wheel that sends velocity is never given the slope of its
positions (the cause of the -0.07..-0.12 medians of a thinned joint stream)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from slipctl.core.control.slip_estimation import SlipEstimate
from slipctl.core.control.slip_tracking import SlipTracker, SlipTracking
from slipctl.core.errors import Problem
from slipctl.core.health import Level
from slipctl.core.inputs.odometry import OdomSample
from slipctl.core.inputs.plausibility import InputLimits
from slipctl.core.rover.driven import DrivenRover
from slipctl.core.rover.rover_file import default_rover

ROVER = DrivenRover.from_model(default_rover())
LIMITS = InputLimits()
SETTINGS = SlipTracking(tau=0.0, v_min=0.01, sync_tolerance=0.02, rate_window=0.1,
                        restart_gap=0.5)
NAN = float("nan")


def odom(t: float, v: float = 0.08) -> OdomSample:
    return OdomSample(position=(0.0, 0.0, 0.0), quaternion=(0.0, 0.0, 0.0, 1.0),
                      R=np.eye(3), v_body=(v, 0.0, 0.0), w_body=(0.0, 0.0, 0.0), stamp=t,
                      stamp_ns=round(t * 1e9))


def joints(t: float, omega: float = 0.1 / ROVER.r_s, position: float = 0.0,
           velocity: bool = True) -> tuple[Any, ...]:
    """One joint-state message at ``t`` [s]: the wheels at ``omega`` [rad/s] (or only
    their ``position`` [rad], velocity NaN), the chain joints at 0."""
    wheels, chain = ROVER.wheel_joints, ROVER.chain_joints
    pos = [position] * len(wheels) + [0.0] * len(chain)
    vel = [omega if velocity else NAN] * len(wheels) + [0.0] * len(chain)
    return wheels + chain, pos, vel, [], t


def split(results: Any) -> tuple[list[SlipEstimate], list[Problem]]:
    got = list(results)
    return ([g for g in got if isinstance(g, SlipEstimate)],
            [g for g in got if isinstance(g, Problem)])


def test_a_full_wait_counts_and_says_its_drops() -> None:
    t = SlipTracker(ROVER, SETTINGS, LIMITS, joint_history=0.5, max_waiting=3)
    list(t.add_joints(*joints(0.9)))
    said: list[Problem] = []
    for k in range(5):                     # 1.00 .. 1.04 s: none has its joints yet
        est, probs = split(t.add_odometry(odom(1.0 + 0.01 * k)))
        assert not est
        said += probs
    # 5 queued, 3 may wait: the 4th and the 5th push out the two oldest (1.00, 1.01 s)
    assert [p.key for p in said] == ["wait-overflow"] * 2
    assert "1.000 s dropped" in said[0].text and "overflow 2" in said[1].text
    assert t.pending == 3
    status = t.status
    assert dict(status.dropped)["overflow"] == 2 and status.dropped_recent == 2
    assert status.level()[0] is Level.WARN and "2 odometry samples dropped" in status.level()[1]
    assert status.to_dict()["odometry dropped overflow"] == "2"
    # the three left (1.02, 1.03, 1.04 s) each get their estimate from a joint sample
    # at their stamp
    got = [e for k in (2, 3, 4) for e in split(t.add_joints(*joints(1.0 + 0.01 * k)))[0]]
    assert len(got) == 3 and t.pending == 0
    # given up: odometry at 2.0 s, the encoders silent, odometry on to 2.6 s (> 0.5 s
    # of horizon ahead): 2.0 s is dropped ("no joints"), counted with the overflows
    list(t.add_odometry(odom(2.0)))
    _, probs = split(t.add_odometry(odom(2.6)))
    assert [p.key for p in probs] == ["no-joints"]
    assert "overflow 2, no joints 1" in probs[0].text
    assert dict(t.status.dropped) == {"overflow": 2, "no joints": 1, "mismatch": 0}
    assert t.status.dropped_recent == 3
    # 10.1 s of odometry later (the drops at 1.00-2.6 s older than 12.7 - 10 s) they are
    # no longer recent: the trust is OK again (the counts stay)
    list(t.add_odometry(odom(12.7)))
    assert t.status.dropped_recent == 0 and t.status.level()[0] is Level.OK
    assert dict(t.status.dropped)["no joints"] == 2     # 2.6 s given up at 12.7 s too


def run(late: bool) -> list[SlipEstimate]:
    """4 s of odometry at 100 Hz and joint states at 50 Hz, speeds varying (the body
    0.1 + 0.05 sin(pi t) m/s, the wheels' r_s omega 1.25 times that: slip 0.2; the body
    speed wobbles +-3 % at 7.3 Hz, or the odometry would be taken for slip-blind), through
    a filter (tau 0.2 s), delivered in stamp order (``late`` False) or with the joint
    states held back and sent in bursts: those of each 0.25 s sent together 0.5 s after
    the burst's last stamp (up to 0.75 s late, the odometry 75 samples ahead of them)."""
    settings = SlipTracking(tau=0.2, v_min=0.01, sync_tolerance=0.02, rate_window=0.1,
                            restart_gap=0.5)
    t = SlipTracker(ROVER, settings, LIMITS, joint_history=1.0)
    msgs: list[tuple[float, int, Any]] = []
    for k in range(400):
        s = 0.01 * k + 0.003
        wobble = 1.0 + 0.03 * math.sin(2 * math.pi * 7.3 * s)   # the ground's own
        msgs.append((s, 1, odom(s, (0.1 + 0.05 * math.sin(math.pi * s)) * wobble)))
    for k in range(200):
        s = 0.02 * k
        v = 0.1 + 0.05 * math.sin(math.pi * s)
        when = (math.floor(s / 0.25) + 1) * 0.25 + 0.5 if late else s
        msgs.append((when, 0, joints(s, 1.25 * v / ROVER.r_s)))
    msgs.sort(key=lambda m: (m[0], m[1]))
    out: list[SlipEstimate] = []
    for _, kind, m in msgs:
        est, probs = split(t.add_odometry(m) if kind else t.add_joints(*m))
        assert not [p for p in probs if p.key != "no-joints"], probs
        out += est
    assert dict(t.status.dropped)["overflow"] == 0
    return out


def test_joint_states_half_a_second_late_in_bursts_give_the_prompt_estimates() -> None:
    prompt, late = run(late=False), run(late=True)
    # pairing by stamp: every odometry sample gets the same joint samples whenever they
    # come, so the same estimates in the same order (a queue of 64 dropped 11 of each
    # 75 waiting here); the last ones lack a joint sample after them: given up alike
    assert len(prompt) == len(late) >= 390
    np.testing.assert_allclose(np.array([e.slip for e in late]),
                               np.array([e.slip for e in prompt]), atol=1e-12)
    # and the right slip: 1 - 1/1.25 = 0.2, within the filter's lag on a varying speed
    assert np.median([e.slip for e in prompt]) == pytest.approx(0.2, abs=0.005)


def test_a_wheel_that_sends_velocity_is_not_given_the_slope_of_its_positions() -> None:
    # the driver sends velocity and zero positions; a joint sample lost: the odometry at
    # 1.05 s is 0.05 s from both neighbours (tolerance 0.02): no speed, no estimate (it
    # was the slope of the zero positions, 0 rad/s: a slip of -1 taken as good)
    t = SlipTracker(ROVER, SETTINGS, LIMITS, joint_history=0.5)
    list(t.add_joints(*joints(1.0)))
    list(t.add_odometry(odom(1.05)))
    est, probs = split(t.add_joints(*joints(1.1)))
    assert not est and [p.key for p in probs] == ["missing-wheel speeds"]


def test_position_only_encoders_wait_for_their_whole_rate_window() -> None:
    # positions on a line, 0.1 / r_s rad/s (r_s omega = 0.1 m/s), every 0.01 s; the rate
    # window 0.1 s: the odometry at 1.0 s waits for the samples to 1.05 s, then the
    # slope over 0.95-1.05 s is exact: s = (0.1 - 0.08) / 0.1 = 0.2
    t = SlipTracker(ROVER, SETTINGS, LIMITS, joint_history=0.5)
    rate = 0.1 / ROVER.r_s
    for k in range(90, 101):
        list(t.add_joints(*joints(0.01 * k, position=rate * 0.01 * k, velocity=False)))
    assert not split(t.add_odometry(odom(1.0)))[0]
    got: list[SlipEstimate] = []
    for k in range(101, 106):
        assert not got                                     # until 1.05 s
        got += split(t.add_joints(*joints(0.01 * k, position=rate * 0.01 * k,
                                          velocity=False)))[0]
    assert len(got) == 1
    np.testing.assert_allclose(got[0].slip, [0.2] * 4, atol=1e-9)


def test_max_rate_estimates_by_the_stamps() -> None:
    # odometry every 0.006 s (~169 Hz), max_rate 100 Hz: one taken, those less than
    # 0.01 s after it skipped, so every other one (0.012 s apart): 50 of 100
    t = SlipTracker(ROVER, SlipTracking(tau=0.0, v_min=0.01, sync_tolerance=0.02,
                                        rate_window=0.1, restart_gap=0.5, max_rate=100.0),
                    LIMITS, joint_history=0.5)
    got: list[SlipEstimate] = []
    for k in range(100):
        s = 1.0 + 0.006 * k
        got += split(t.add_joints(*joints(s)))[0]
        got += split(t.add_odometry(odom(s)))[0]
    assert len(got) == 50 and t.skipped == 50
    assert dict(t.status.dropped)["overflow"] == 0       # skipped is not dropped
    with pytest.raises(ValueError, match="max_rate"):
        SlipTracking(tau=0.0, v_min=0.01, sync_tolerance=0.02, rate_window=0.1,
                     restart_gap=0.5, max_rate=-1.0)


def test_a_joint_sends_velocity_while_a_kept_sample_has_one() -> None:
    from slipctl.core.inputs.joints import JointHistory

    h = JointHistory(horizon=0.5)
    assert not h.sends("w", "velocity")                   # no sample
    h.update(("w",), [0.0], [NAN], [], 1.0)
    assert not h.sends("w", "velocity") and h.sends("w", "position")
    h.update(("w",), [0.0], [2.0], [], 1.1)
    h.update(("w",), [0.0], [NAN], [], 1.5)
    assert h.sends("w", "velocity")                       # 1.1 s is kept (horizon 0.5 s)
    h.update(("w",), [0.0], [NAN], [], 1.7)               # 1.1 s pruned (< 1.7 - 0.5)
    assert not h.sends("w", "velocity")
    h.update(("w",), [0.0], [3.0], [], 1.8)
    h.update(("w",), [0.0], [NAN], [], 0.2)               # went back: the source restarted
    assert not h.sends("w", "velocity")
