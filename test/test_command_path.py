"""The mux's command path after the law (slipctl.core.control.command_path): guard,
steering rule and rate limiter, without rclpy."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slipctl.core.control.command_path import CommandPath, saturate_steering, steering_limits
from slipctl.core.control.modes import RateLimits

LIMITS = RateLimits(omega_max=3.0, alpha_max=10.0)


def path(n: int = 4, s: int = 4, limit: float = 0.5, gap: float = 0.25) -> CommandPath:
    return CommandPath(n, s, LIMITS, limit, gap)


def test_the_ramp_advances_by_the_stamps_and_restarts_after_a_pause() -> None:
    p = path()
    # the first stamp starts the ramp: no step yet, the output stays 0
    assert p.run(np.full(4, 2.0), np.zeros(4), 1.0).omega == pytest.approx(np.zeros(4))
    # 0.01 s later: alpha_max * dt = 10 * 0.01 = 0.1 rad/s
    assert p.run(np.full(4, 2.0), np.zeros(4), 1.01).omega == pytest.approx(np.full(4, 0.1))
    assert p.run(np.full(4, 2.0), np.zeros(4), 1.02).omega == pytest.approx(np.full(4, 0.2))
    # a pause of 0.3 s > restart_gap 0.25 s: the ramp starts again from standstill
    assert p.run(np.full(4, 2.0), np.zeros(4), 1.32).omega == pytest.approx(np.zeros(4))
    # a larger gap lets the same pause through as one step: 10 * 0.3 = 3 -> capped 2.0
    p.restart_gap = 1.0
    p.run(np.full(4, 2.0), np.zeros(4), 2.0)
    assert p.run(np.full(4, 2.0), np.zeros(4), 2.3).omega == pytest.approx(np.full(4, 2.0))


def test_a_stop_zeros_at_once_and_the_next_command_ramps_from_standstill() -> None:
    p = path()
    for k in range(30):
        p.run(np.full(4, 1.0), np.zeros(4), 0.01 * k)
    assert p.run(np.full(4, 1.0), np.zeros(4), 0.30).omega == pytest.approx(np.ones(4))
    assert p.stop() == pytest.approx(np.zeros(4))
    assert p.run(np.full(4, 1.0), np.zeros(4), 0.31).omega == pytest.approx(np.zeros(4))
    assert p.run(np.full(4, 1.0), np.zeros(4), 0.32).omega == pytest.approx(np.full(4, 0.1))


def test_a_non_finite_wheel_command_is_refused_with_zeros_and_an_error() -> None:
    p = path()
    p.run(np.ones(4), np.zeros(4), 0.0)
    out = p.run([1.0, math.nan, 1.0, 1.0], np.zeros(4), 0.01)
    assert out.omega == pytest.approx(np.zeros(4))       # the guard's zeros, ramped
    assert [(q.key, q.level) for q in out.problems] == [("non-finite", "error")]


def test_steering_beyond_the_limit_is_saturated_with_a_warning() -> None:
    p = path(limit=0.5)
    out = p.run(np.zeros(4), [0.2, -0.9, 0.7, 0.0], 0.0)
    assert out.steer == pytest.approx([0.2, -0.5, 0.5, 0.0])
    assert [(q.key, q.level) for q in out.problems] == [("steering-limit", "warn")]
    assert "clipped to +-0.5 rad" in out.problems[0].text
    # within the limit: passed as is, nothing to say
    out = p.run(np.zeros(4), [0.1, 0.2, 0.3, 0.4], 0.01)
    assert out.steer == pytest.approx([0.1, 0.2, 0.3, 0.4]) and out.problems == ()


def test_a_malformed_steering_vector_holds_the_last_angles() -> None:
    p = path()
    p.run(np.zeros(4), [0.1, 0.1, 0.1, 0.1], 0.0)
    out = p.run(np.zeros(4), [0.3, math.inf, 0.3, 0.3], 0.01)
    assert out.steer == pytest.approx(np.full(4, 0.1))
    assert [(q.key, q.level) for q in out.problems] == [("steering", "error")]


def test_new_rate_limits_keep_the_ramp_where_it_is() -> None:
    p = path()
    p.run(np.full(4, 3.0), np.zeros(4), 0.0)
    for k in range(1, 6):
        p.run(np.full(4, 3.0), np.zeros(4), 0.01 * k)       # 5 steps of 0.1 rad/s
    p.limits = RateLimits(omega_max=3.0, alpha_max=100.0)
    # from 0.5 rad/s, one step of 100 * 0.01 = 1 rad/s
    assert p.run(np.full(4, 3.0), np.zeros(4), 0.06).omega == pytest.approx(np.full(4, 1.5))


def test_the_steering_limit_is_the_parameter_capped_by_the_joints() -> None:
    assert steering_limits(0.8) == 0.8
    assert steering_limits(0.8, [0.5, 1.0]) == pytest.approx([0.5, 0.8])
    d, over = saturate_steering([0.6, -0.9], steering_limits(0.8, [0.5, 1.0]))
    assert over and d == pytest.approx([0.5, -0.8])
    d, over = saturate_steering([0.1, -0.2], 0.8)
    assert not over and d == pytest.approx([0.1, -0.2])


def test_a_skid_steer_has_an_empty_steering_command() -> None:
    out = CommandPath(4, 0, LIMITS, steering_limits(0.5, []), 0.25).run(
        np.ones(4), np.zeros(0), 0.0)
    assert out.steer.shape == (0,) and out.problems == ()


def test_the_joints_own_limits_cap_the_parameters() -> None:
    p = CommandPath(2, 2, LIMITS, 0.5, 0.25, joint_omega_max=2.0, joint_steering=[0.3, 1.0])
    p.set_limits(omega_max=3.0, alpha_max=1e4, steering_limit=0.8)
    # omega_max min(3, 2) = 2 rad/s; steering min(0.8, [0.3, 1.0]) = [0.3, 0.8] rad
    assert p.limits.omega_max == 2.0
    p.run(np.full(2, 5.0), np.zeros(2), 0.0)
    out = p.run(np.full(2, 5.0), [0.5, -0.9], 0.01)
    assert out.omega == pytest.approx([2.0, 2.0]) and out.steer == pytest.approx([0.3, -0.8])
