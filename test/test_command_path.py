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


def _moving(p: CommandPath, omega: list[float], t_end: float = 0.30) -> None:
    """Run ``p`` at 100 Hz up to ``t_end`` [s] until its output is ``omega`` (within
    alpha_max 10 rad/s^2: 0.3 s reach 3 rad/s)."""
    for k in range(round(t_end / 0.01) + 1):
        out = p.run(omega, np.zeros(4), 0.01 * k)
    assert out.omega == pytest.approx(omega)


def test_a_commanded_standstill_winds_down_by_the_stamps_then_holds_zeros() -> None:
    p = path()
    p.stop_deceleration = 5.0
    _moving(p, [2.0, 1.0, -1.0, 2.0])
    # the fastest wheel (2 rad/s) down at 5 rad/s^2: zeros after 2 / 5 = 0.4 s, every
    # wheel in proportion (1 - t / 0.4); the first call (no stamp) only begins
    assert p.wind_down(100.0, None) == pytest.approx([2.0, 1.0, -1.0, 2.0])
    seen = []
    for k in range(1, 60):
        out = p.wind_down(100.0, None, 0.30 + 0.01 * k)   # the steady clock stands
        if out is None:
            break
        seen.append(out)
        assert out == pytest.approx(np.array([2.0, 1.0, -1.0, 2.0]) * (1 - 0.01 * k / 0.4))
    # 39 periods on the way (0.01 ... 0.39 s), zeros at the 40th: 0.4 s
    assert len(seen) == 39
    # at most 5 rad/s^2 x 0.01 s = 0.05 rad/s less a period, never against the travel
    steps = np.abs(np.diff(np.array([[2.0, 1.0, -1.0, 2.0], *seen]), axis=0))
    assert steps.max() <= 0.05 + 1e-12
    # held: the next wind-down starts from zeros and is there at once
    assert p.wind_down(100.0, None, 0.71) is None
    # and the next command ramps from standstill (alpha_max 10: 0.1 rad/s a period)
    assert p.run(np.full(4, 1.0), np.zeros(4), 0.72).omega == pytest.approx(np.zeros(4))
    assert p.run(np.full(4, 1.0), np.zeros(4), 0.73).omega == pytest.approx(np.full(4, 0.1))


def test_the_watchdog_winds_down_on_the_steady_clock_without_targets() -> None:
    p = path()
    p.stop_deceleration = 10.0
    _moving(p, [1.0] * 4)
    # no targets (the inverse kinematics stopped), a real rover (no simulated clock):
    # the watchdog's steady ticks every 0.05 s count; 1 rad/s at 10 rad/s^2 is 0.1 s
    assert p.wind_down(50.0, None) == pytest.approx(np.ones(4))
    assert p.wind_down(50.05, None) == pytest.approx(np.full(4, 0.5))
    assert p.wind_down(50.10, None) is None


def test_under_sim_time_the_ticks_count_the_simulated_clock_unless_it_stands() -> None:
    p = path()
    p.stop_deceleration = 1.0
    _moving(p, [1.0] * 4)
    # 1 rad/s at 1 rad/s^2: 1 s to zero, omega = 1 - elapsed
    assert p.wind_down(50.0, 0.30) == pytest.approx(np.ones(4))
    # a slow simulator: 0.5 s of steady time, 0.02 s of simulated time: 0.02 s count
    assert p.wind_down(50.5, 0.32) == pytest.approx(np.full(4, 0.98))
    # its clock still for 0.05 s: a slow period, not (yet) a standing clock (0.25 s)
    assert p.wind_down(50.55, 0.32) == pytest.approx(np.full(4, 0.98))
    # still for 0.30 s >= CLOCK_STANDS: it stands, the whole 0.30 s count, then more
    assert p.wind_down(50.80, 0.32) == pytest.approx(np.full(4, 0.68))
    assert p.wind_down(50.90, 0.32) == pytest.approx(np.full(4, 0.58))
    # targets stamped with the standing time add nothing; the further count rules
    assert p.wind_down(50.91, 0.32, 0.32) == pytest.approx(np.full(4, 0.58))
    # the clock moves again (0.01 s), then stands for good: zero 0.57 s of steady later
    assert p.wind_down(50.95, 0.33) == pytest.approx(np.full(4, 0.57))
    assert p.wind_down(51.50, 0.33) == pytest.approx(np.full(4, 0.02))
    assert p.wind_down(51.55, 0.33) is None


def test_a_wind_down_gives_way_to_the_law_and_to_a_stamp_back() -> None:
    p = path()
    p.stop_deceleration = 10.0
    _moving(p, [1.0] * 4)
    p.wind_down(0.0, None)
    assert p.wind_down(0.0, None, 0.35) == pytest.approx(np.full(4, 0.5))
    # the standstill ends: the law ramps on from 0.5 rad/s (alpha_max 10: +0.1 a period)
    assert p.run(np.full(4, 1.0), np.zeros(4), 0.36).omega == pytest.approx(np.full(4, 0.6))
    # a new wind-down from there; a stamp that goes back ends it: zeros
    p.wind_down(0.0, None)
    assert p.wind_down(0.0, None, 0.10) is None
    assert p.run(np.full(4, 1.0), np.zeros(4), 0.11).omega == pytest.approx(np.zeros(4))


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
