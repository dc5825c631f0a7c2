"""The live pose differentiator (slipctl.core.inputs.pose_rate) on real-world stamps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slipctl.core.inputs.pose_rate import PoseDifferentiator, PoseRateParams
from slipctl.core.validation import ParameterError
from test.support.jitter import recorded_times


def _yaw_q(yaw: float) -> np.ndarray:
    return np.array([0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)])


def _run(d: PoseDifferentiator, t: np.ndarray, true: np.ndarray, pos, yaw) -> list:
    out = []
    for tk, tt in zip(t, true, strict=True):
        m, _ = d.update(float(tk), pos(tt), _yaw_q(yaw(tt)))
        if m is not None:
            out.append(m)
    return out


def test_jittered_stamps_exact_for_a_line_bounded_for_a_parabola() -> None:
    """Stamps with the timing of a real 169 Hz mocap stream (bunched, gaps, repeats,
    swaps), no noise.  A straight line at (0.2, 0.1) m/s with yaw 0.3 t: the
    least-squares slope is exact whatever the spacing, so v_world = (0.2, 0.1) to
    rounding.  With an acceleration a = 0.1 m/s^2 along x: the slope at the mean time
    is off by a/2 * m3/m2 <= a/2 * window = 5 mm/s (pose_rate docstring)."""
    rng = np.random.default_rng(2)
    _, stamps = recorded_times(30.0, rng, bursts_per_min=0.0)
    for accel, tol in ((0.0, 1e-9), (0.1, 0.5 * 0.1 * 0.1)):
        d = PoseDifferentiator()
        out = _run(d, stamps, stamps,
                   lambda t, a=accel: np.array([0.2 * t + 0.5 * a * t * t, 0.1 * t, 0.0]),
                   lambda t: 0.3 * t)
        assert d.counts["merged"] > 0 and d.counts["late"] > 0      # repeats and swaps
        assert d.counts["outliers"] == 0 and d.counts["jumps"] == 0
        assert len(out) > 0.9 * 30 * 169 * 0.9
        tm = np.array([m.stamp for m in out])
        assert np.all(np.diff(tm) > 0.0)                          # strictly increasing
        vw = np.stack([np.array(m.R) @ m.v_body for m in out])
        assert np.max(np.abs(vw[:, 0] - (0.2 + accel * tm))) < tol
        assert np.max(np.abs(vw[:, 1] - 0.1)) < 1e-9
        # the attitude line is not exact (rotation entries are not linear in t): the
        # mean of cos over +-0.05 s of yaw at 0.3 rad/s is off by ~(0.3 * 0.05)^2 / 6
        wz = np.array([m.w_body[2] for m in out])
        np.testing.assert_allclose(wz, 0.3, atol=1e-3)
        yaw = np.array([math.atan2(m.R[1, 0], m.R[0, 0]) for m in out])
        np.testing.assert_allclose(np.unwrap(yaw), 0.3 * tm, atol=1e-3)


def test_outliers_are_rejected_and_a_persistent_jump_restarts_the_track() -> None:
    """1 cm/s straight line at 170 Hz, 0.5 mm noise; one 0.25 m outlier, then at t = 3 s
    a 0.3 m jump that stays: the first jump_window (0.1 s, 17 samples) of the new track
    is rejected, then the track restarts and the speed is right again."""
    rng = np.random.default_rng(4)
    t = np.arange(0.0, 5.0, 1 / 170)
    p = np.stack([0.1 * t, np.zeros_like(t), np.zeros_like(t)], axis=1)
    p += rng.normal(0.0, 5e-4, p.shape)
    p[200] += [0.25, 0.0, 0.0]
    p[t >= 3.0] += [0.3, 0.0, 0.0]
    d = PoseDifferentiator()
    out = []
    for tk, pk in zip(t, p, strict=True):
        m, _ = d.update(float(tk), pk, _yaw_q(0.0))
        if m is not None:
            out.append(m)
    assert d.counts["jumps"] == 1
    # the single outlier plus the new track's samples before the jump is believed
    assert 1 + 16 <= d.counts["outliers"] <= 1 + 18
    v = np.array([m.v_body[0] for m in out])
    # 17 samples over 0.1 s, 0.5 mm noise: slope noise ~ 0.5e-3 * sqrt(12 / 17) / 0.1
    # = 4 mm/s; never the 0.25 m or 0.3 m steps (tens of m/s)
    assert np.max(np.abs(v - 0.1)) < 0.03
    assert np.median(v) == pytest.approx(0.1, abs=1e-3)


def test_a_pause_restarts_and_old_late_samples_are_dropped() -> None:
    d = PoseDifferentiator(PoseRateParams(window=0.1, max_gap=0.25))
    for k in range(30):
        d.update(k * 0.01, np.array([0.01 * k, 0.0, 0.0]), _yaw_q(0.0))
    assert d.update(0.05, np.zeros(3), _yaw_q(0.0))[1] == "dropped late"   # 0.24 s old
    assert d.update(1.0, np.zeros(3), _yaw_q(0.0))[1] == "gap"
    # a new pose (an exact repeat of the last one would be a held pose, 'held')
    assert d.update(1.01, np.array([0.001, 0.0, 0.0]), _yaw_q(0.0))[1] == "filling"
    assert (d.counts["gaps"], d.counts["dropped_late"]) == (1, 1)


def test_bad_settings_are_refused_with_the_value() -> None:
    with pytest.raises(ParameterError, match="window"):
        PoseRateParams(window=0.0)
