"""The one odometry intake (slipctl.core.inputs.odometry), without rclpy."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from slipctl.core.errors import DomainError
from slipctl.core.inputs.odometry import OdometryHistory, OdometryIntake, OdomSample
from slipctl.core.inputs.plausibility import InputLimits

LIMITS = InputLimits(max_body_speed=2.0, max_position=100.0, max_stamp_lead=1.0,
                     max_position_jump=0.5)


def sample(t: float, x: float = 0.0, v: float = 0.1) -> OdomSample:
    return OdomSample(position=(x, 0.0, 0.0), quaternion=(0.0, 0.0, 0.0, 1.0), R=np.eye(3),
                      v_body=(v, 0.0, 0.0), w_body=(0.0, 0.0, 0.0), stamp=t,
                      stamp_ns=round(t * 1e9))


def unreadable(_msg: Any) -> OdomSample:
    raise DomainError("odometry is not finite: position (nan, 0, 0)")


def test_a_good_sample_is_taken() -> None:
    got = OdometryIntake(lambda m: m, LIMITS).take(sample(1.0), now=1.0)
    assert got.sample is not None and got.problem is None and not got.went_back


def test_an_unreadable_message_comes_back_as_a_reason_not_an_exception() -> None:
    got = OdometryIntake(unreadable, LIMITS).take(b"", now=1.0)
    assert got.sample is None
    assert got.problem is not None and got.problem.key == "odom"
    assert got.problem.text == ("odometry dropped: odometry is not finite: position "
                                "(nan, 0, 0)")


@pytest.mark.parametrize(("s", "match"), [
    (sample(1.0, v=3.0), "odometry linear velocity"),           # beyond 2 m/s
    (sample(1.0, x=1e3), "odometry position"),                  # beyond 100 m
    (sample(1.0, v=math.nan), "odometry linear velocity"),      # not finite
    (sample(2.5), "ahead of the clock"),                        # 1.5 s > 1 s lead
])
def test_implausible_samples_are_refused_with_the_reason(s: OdomSample, match: str) -> None:
    got = OdometryIntake(lambda m: m, LIMITS, what="odometry").take(s, now=1.0)
    assert got.sample is None and got.problem is not None and match in got.problem.text


def test_a_stamp_that_goes_back_is_taken_and_flagged() -> None:
    intake = OdometryIntake(lambda m: m, LIMITS)
    assert not intake.take(sample(1.0), now=1.0).went_back
    assert not intake.take(sample(1.1), now=1.1).went_back
    got = intake.take(sample(0.5), now=1.1)
    assert got.sample is not None and got.went_back


def test_the_gate_refuses_a_jump_until_it_persists() -> None:
    intake = OdometryIntake(lambda m: m, LIMITS, gate=True)
    assert intake.take(sample(1.0, x=0.0), now=1.0).sample is not None
    # 0.01 s later 5 m away: beyond 2 m/s * 0.01 s + 0.5 m
    got = intake.take(sample(1.01, x=5.0), now=1.01)
    assert got.sample is None and got.problem is not None and got.problem.key == "jump"
    # the PositionGate's persist (5) agreeing samples: the relocalisation is accepted
    results = [intake.take(sample(1.01 + 0.01 * k, x=5.0), now=2.0).sample is not None
               for k in range(1, 5)]
    assert results == [False, False, False, True]


def test_new_limits_apply_to_the_next_sample() -> None:
    intake = OdometryIntake(lambda m: m, LIMITS)
    assert intake.take(sample(1.0, v=1.5), now=1.0).sample is not None
    intake.limits = InputLimits(max_body_speed=1.0)
    assert intake.take(sample(1.1, v=1.5), now=1.1).sample is None


def test_a_command_is_paired_with_its_own_sample_or_waits_for_it() -> None:
    h = OdometryHistory(maxlen=4)
    assert h.at(10**9) is None
    assert not h.request(10**9, "cmd@1.0")             # no sample yet: it waits
    assert h.add(sample(0.99)) is None                 # an older sample: still waiting
    assert h.add(sample(1.0)) == "cmd@1.0"             # its own sample: handed back
    assert h.request(round(0.995e9), "cmd@0.995")      # its sample is in: paired now,
    at = h.at(round(0.995e9))                          # with the newest at or before it
    assert at is not None and at.stamp == pytest.approx(0.99)
    assert not h.request(round(1.005e9), "cmd@1.005")  # newer than every sample: waits
    h.add(sample(0.5), went_back=True)                 # the source restarted
    assert h.at(round(0.99e9)) is not None and h.at(round(0.99e9)).stamp == 0.5  # type: ignore[union-attr]
