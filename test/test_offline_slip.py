"""Offline motion and slip maths (core/trajectory, core/offline_slip), no bags."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slipctl.core.inputs.wheel_speed import WheelSpeedError, WheelSpeedScale
from slipctl.core.offline.description import RoverDescription, WheelDescription
from slipctl.core.offline.trajectory import (
    GlitchFilter,
    TrajectoryError,
    find_glitches,
    local_linear,
    motion_from_poses,
    motion_from_twists,
    path_length,
)
from slipctl.core.offline.wheel_slip import (
    OfflineSlipError,
    SlipSettings,
    estimate_clock_offset,
    estimate_slip,
    wheel_travel,
)
from test import foreign


def test_local_linear_is_exact_for_lines_and_centred_for_parabolas() -> None:
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(0.0, 10.0, 500))
    val, slope = local_linear(t, 3.0 - 0.5 * t, 0.4)
    np.testing.assert_allclose(val, 3.0 - 0.5 * t, atol=1e-9)
    np.testing.assert_allclose(slope, -0.5, atol=1e-9)
    # the derivative of t^2 is 2t at every sample, also where rounding makes the window
    # one sample lopsided: the line's slope (the derivative at the window's mean time)
    # is moved to the sample with the slope's rate of change, exact for a parabola
    tu = np.arange(0.0, 10.0, 0.01)
    _, s2 = local_linear(tu, tu**2, 0.2)
    np.testing.assert_allclose(s2[20:-20], 2 * tu[20:-20], atol=1e-6)
    # segments do not mix: a step between two segments leaves both slopes 1
    seg = (tu >= 5.0).astype(np.int64)
    _, s3 = local_linear(tu, tu + 10.0 * seg, 0.5, seg)
    np.testing.assert_allclose(s3, 1.0, atol=1e-9)


def test_wheel_speed_scales() -> None:
    # 60 motor rpm through 1:1 is one revolution per second: 2 pi rad/s
    assert WheelSpeedScale("rpm").factor * 60.0 == pytest.approx(2 * math.pi)
    # 1000 ticks/s, 500 ticks per motor revolution, 2 motor revolutions per wheel one
    assert WheelSpeedScale("ticks", 2.0, 500.0).factor * 1000.0 == pytest.approx(2 * math.pi)
    assert WheelSpeedScale("rad/s", 4.0).factor == 0.25
    # the scale is an input of the live estimator too (core.inputs), so its own error
    with pytest.raises(WheelSpeedError, match="not one of rad/s, rpm, ticks"):
        WheelSpeedScale("deg/s")
    with pytest.raises(WheelSpeedError, match="ticks_per_rev > 0"):
        WheelSpeedScale("ticks")


def test_glitches_outliers_and_jumps() -> None:
    t = np.arange(0.0, 10.0, 1 / 170)
    p = np.stack([0.3 * t, np.zeros_like(t), np.zeros_like(t)], axis=1)
    p += np.random.default_rng(1).normal(0.0, 5e-4, p.shape)
    out = [300, 301, 900]
    p[out] += [0.0, 0.2, 0.0]
    p[1200:] += [0.5, 0.0, 0.0]  # persistent: 0.5 m in one 5.9 ms step is 85 m/s
    g, seg = find_glitches(t, p, None, GlitchFilter())
    assert np.flatnonzero(g.rejected).tolist() == out
    assert g.jump_times == (pytest.approx(t[1200]),)
    assert seg.max() == 1 and g.count == 4
    m = motion_from_poses(t, p, np.tile([0.0, 0.0, 0.0, 1.0], (len(t), 1)), 0.2)
    # the jump is not travel: 10 s at 0.3 m/s (minus one sample period) of path
    assert path_length(m, t[0], t[-1]) == pytest.approx(0.3 * (t[-1] - t[0]), rel=2e-3)
    np.testing.assert_allclose(np.median(m.v_body[:, 0]), 0.3, atol=1e-3)


def test_poses_on_a_circle_give_the_body_twist() -> None:
    R, v = 1.5, 0.4
    t = np.arange(0.0, 30.0, 1 / 170)
    th = v / R * t
    p = np.stack([R * np.sin(th), R * (1 - np.cos(th)), np.zeros_like(t)], axis=1)
    q = np.stack([np.zeros_like(t), np.zeros_like(t), np.sin(th / 2), np.cos(th / 2)], axis=1)
    m = motion_from_poses(t, p, q, 0.2)
    inner = slice(50, -50)
    # heading along the path: v_body = (v, 0, 0), yaw rate v / R; curvature error of a
    # 0.2 s line on a 1.5 m circle ~ (omega h)^2 / 6 ~ 1e-5 relative
    np.testing.assert_allclose(m.v_body[inner, 0], v, rtol=1e-4)
    np.testing.assert_allclose(m.v_body[inner, 1:], 0.0, atol=1e-4)
    np.testing.assert_allclose(m.w_body[inner, 2], v / R, rtol=1e-4)
    # the polyline of one full turn, 2 pi R, of the smoothed positions: the local
    # mean over +-h = 0.1 s pulls a circle in by about (omega h)^2 / 6 = 1.2e-4
    full = 2 * math.pi * R / v
    assert path_length(m, 0.0, full) == pytest.approx(2 * math.pi * R, rel=2e-4)
    tw = motion_from_twists(t, np.tile([v, 0, 0], (len(t), 1)), np.zeros((len(t), 3)))
    assert path_length(tw, 1.0, 3.0) == pytest.approx(2 * v)
    with pytest.raises(TrajectoryError, match="not strictly increasing"):
        motion_from_twists(t[::-1], tw.v_body, tw.w_body)


def _rover() -> RoverDescription:
    return RoverDescription("scout", tuple(WheelDescription(n, tuple(p))
                                           for n, p in zip(foreign.WHEELS, foreign.POSITIONS,
                                                           strict=True)),
                            foreign.RADIUS, foreign.RADIUS)


def test_closed_loop_slips_offset_and_path_are_recovered() -> None:
    rng = np.random.default_rng(3)
    tr = foreign.truth()
    te, rpm = foreign.encoder_samples(tr, rng)
    tm, p, q, glitch_times = foreign.mocap_samples(tr, rng)
    m = motion_from_poses(tm, p, q, 0.2)
    g = m.glitches
    assert g is not None and g.count == 8  # 3 single outliers + a burst of 4 + 1 jump
    stamp = foreign.T0 + foreign.OFFSET
    singles, burst, jump = glitch_times[:3], glitch_times[3], glitch_times[4]
    assert {round(x - stamp, 6) for x in g.rejected_times} >= {
        round(x, 6) for x in [*singles, burst]}
    assert g.jump_times == (pytest.approx(stamp + jump),)
    omega = rpm * WheelSpeedScale("rpm", foreign.GEAR).factor
    res = estimate_slip(_rover(), te, omega, m)
    assert res.offset_source == "estimated"
    assert res.clock_offset == pytest.approx(foreign.OFFSET, abs=2e-3)
    for st, s in zip(res.stats, foreign.SLIPS, strict=True):
        assert st.median == pytest.approx(s, abs=0.01), st
        assert st.p05 < s < st.p95
    # rest at both ends (2 s each plus the ramps' first and last ~0.3 s under v_min);
    # besides, at most the encoder sample that falls between the two pose samples of
    # the split (5.9 ms against 20 ms between encoder samples) is a motion gap
    reasons = [e.reason for e in res.excluded]
    assert [r for r in reasons if r != "motion gap"] == ["standstill", "standstill"]
    for e in res.excluded:
        if e.reason == "motion gap":
            assert e.t_to - e.t_from < 0.03
            assert e.t_from + res.clock_offset == pytest.approx(stamp + jump, abs=0.03)
    loop = path_length(m, m.t[0], m.t[-1])
    assert loop == pytest.approx(foreign.ellipse_perimeter(), rel=0.01)
    # a wrong given offset (0.137 s off) biases the slips where the speed changes
    off = estimate_slip(_rover(), te, omega, m, settings=SlipSettings(clock_offset=0.0))
    assert off.offset_source == "given"
    assert max(abs(a.mean - b.mean) for a, b in zip(off.stats, res.stats, strict=True)) > 1e-3


def test_exclusions_standstill_turning_in_place_gaps_and_a_stuck_wheel() -> None:
    desc = _rover()
    t = np.arange(0.0, 12.0, 0.02)
    v = np.where(t < 4.0, 0.3, 0.0)           # drive, then stand and turn in place
    wz = np.where((t >= 6.0) & (t < 9.0), 0.5, 0.0)
    tw = np.stack([v, 0 * t, 0 * t], axis=1)
    w = np.stack([0 * t, 0 * t, wz], axis=1)
    keep = ~((t > 2.0) & (t < 2.5))            # motion samples missing: a gap
    m = motion_from_twists(t[keep], tw[keep], w[keep])
    v_lon = wheel_travel(tw, w, desc.positions)
    omega = v_lon / (desc.shearing_radius * (1 - 0.1))
    omega[(t >= 10.0), 0] = 2.0                # wheel 1 spins while the body stands: s = 1
    res = estimate_slip(desc, t, omega, m, settings=SlipSettings(
        window=0.0, clock_offset=0.0))
    reasons = [(e.reason, round(e.t_from, 2), round(e.t_to, 2)) for e in res.excluded]
    assert ("motion gap", 2.02, 2.48) in reasons
    assert any(r == "turning in place" and a == 6.0 for r, a, _ in reasons)
    assert any(r == "standstill" and a == 4.0 for r, a, _ in reasons)
    stuck = res.slip[t >= 10.0, 0]
    assert np.all(stuck == 1.0) and res.kept[t >= 10.0, 0].all()  # not hidden
    driving = (t < 2.0)
    np.testing.assert_allclose(res.slip[driving], 0.1, atol=1e-9)


def test_clock_offset_search_range_and_given() -> None:
    desc = _rover()
    t = np.arange(0.0, 40.0, 0.02)
    v = 0.3 + 0.1 * np.sin(2 * math.pi * t / 6.0)
    m = motion_from_twists(t + 0.25, np.stack([v, 0 * t, 0 * t], 1), np.zeros((len(t), 3)))
    u = np.tile(v[:, None], (1, 4))
    fit = estimate_clock_offset(t, u, m, desc.positions, None, 1.0)
    assert fit.offset == pytest.approx(0.25, abs=1e-3) and fit.correlation > 0.999
    assert fit.found and fit.why == ""
    # the true lag outside a +-0.2 s search: the best lag is at the end, not found
    near = estimate_clock_offset(t, u, m, desc.positions, None, 0.2)
    assert not near.found and "widen --max-offset" in near.why
    with pytest.raises(OfflineSlipError, match="window"):
        SlipSettings(window=-1.0)


def test_skid_steer_effective_track_removes_the_turning_bias() -> None:
    """A skid-steered rover turning: its wheel speeds fit a track 1.6 x the geometric
    one (the wheels scrub); with that effective track the constant slip is recovered,
    with the geometric one the inner and outer wheels read biased slips."""
    import dataclasses

    desc = _rover()
    eff = dataclasses.replace(desc, effective_track=1.6 * desc.track)
    t = np.arange(0.0, 30.0, 0.02)
    v = 0.3 + 0.05 * np.sin(2 * math.pi * t / 7.0)
    wz = 0.3 * np.sin(2 * math.pi * t / 11.0)
    tw = np.stack([v, 0 * t, 0 * t], axis=1)
    w = np.stack([0 * t, 0 * t, wz], axis=1)
    m = motion_from_twists(t, tw, w)
    v_lon = wheel_travel(tw, w, eff.travel_positions)
    omega = v_lon / (desc.shearing_radius * (1 - 0.1))
    # window 0: the samples themselves, so the constructed slip is exact
    ok = estimate_slip(eff, t, omega, m, settings=SlipSettings(window=0.0, clock_offset=0.0))
    for st in ok.stats:
        assert st.median == pytest.approx(0.1, abs=1e-6) and st.iqr < 1e-6
    geo = estimate_slip(desc, t, omega, m, settings=SlipSettings(window=0.0, clock_offset=0.0))
    assert max(st.iqr for st in geo.stats) > 0.02      # the turning shows as slip
