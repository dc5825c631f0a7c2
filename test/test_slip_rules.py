"""The live slip estimator applies the offline rules (issue 29 item 2):
slipctl.core.control.slip_rules (standstill, turning in place, motion gaps, a slow
wheel) and, through slipctl.core.control.slip_tracking, the trusted slips of the
constructed hold recordings (test/support/mocap_holds.py) against the true slips,
against `bag slip`'s estimate of the same samples (slipctl.core.offline.wheel_slip)
and between two plays that differ as two live plays do."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slipctl.core.control.slip_rules import SlipRules
from slipctl.core.offline.trajectory import motion_from_poses
from slipctl.core.offline.wheel_slip import estimate_slip
from slipctl.core.validation import ParameterError
from test.support import live_feed, mecanum, mocap_holds

HALF = 0.17                       # the mecanum robot's half track [m]
STILL = (0.0, 0.0, 0.0)


def _judge(rules: SlipRules, t: float, v: tuple[float, float, float] = (0.3, 0.0, 0.0),
           w: tuple[float, float, float] = STILL, u: float = 0.31, s: float = 0.03,
           v_lon: float = 0.3):  # type: ignore[no-untyped-def]
    return rules.judge(t, v, w, [s] * 4, [v_lon] * 4, [u] * 4)


def test_a_moving_sample_is_kept() -> None:
    got = _judge(SlipRules(4, HALF), 1.0)
    assert got.reason == "" and got.kept.all()
    np.testing.assert_array_equal(got.slip, [0.03] * 4)


def test_standstill_and_a_wheel_spinning_under_a_body_at_rest() -> None:
    rules = SlipRules(4, HALF)
    got = _judge(rules, 1.0, v=STILL, u=0.0, s=0.0, v_lon=0.0)
    assert got.reason == "standstill" and not got.kept.any() and np.isnan(got.slip).all()
    # the body at rest, the wheels turning at 0.1 m/s: slip 1, kept (as offline)
    got = _judge(rules, 1.01, v=STILL, u=0.1, s=1.0, v_lon=0.0)
    assert got.reason == "" and got.kept.all()


def test_turning_in_place() -> None:
    rules = SlipRules(4, HALF)
    # 0.05 m/s ahead while turning at 0.5 rad/s: the turn gives 0.5 * 0.17 = 0.085 m/s at
    # the half track, more than the body speed: a turn radius 0.1 m under 0.17 m
    got = _judge(rules, 1.0, v=(0.05, 0.0, 0.0), w=(0.0, 0.0, 0.5))
    assert got.reason == "turning in place" and not got.kept.any()
    # 0.1 m/s at the same rate: radius 0.2 m, over the half track: kept
    assert _judge(rules, 1.01, v=(0.1, 0.0, 0.0), w=(0.0, 0.0, 0.5)).reason == ""
    # the radius can be set (bag slip's --min-turn-radius)
    assert _judge(SlipRules(4, HALF, min_turn_radius=0.3), 1.0, v=(0.1, 0.0, 0.0),
                  w=(0.0, 0.0, 0.5)).reason == "turning in place"


def test_a_motion_gap_a_restart_and_a_slow_wheel() -> None:
    rules = SlipRules(4, HALF)
    assert _judge(rules, 1.0).reason == ""
    assert _judge(rules, 1.09).reason == ""          # 90 ms: within max_gap 0.1 s
    assert _judge(rules, 1.25).reason == "motion gap"  # 160 ms since the previous sample
    rules.reset()                                     # a filter restart: no gap after it
    assert _judge(rules, 3.0).reason == ""
    # one wheel under v_min on both speeds: that wheel alone left out
    got = rules.judge(3.01, (0.3, 0.0, 0.0), STILL, [0.03] * 4, [0.3, 0.3, 0.01, 0.3],
                      [0.31, 0.31, 0.015, 0.31])
    assert got.reason == "" and list(got.kept) == [True, True, False, True]
    st = rules.status
    # 5 samples: one motion gap (1/5 = 20 %); wheel 2 kept in 3 of them, the others 4
    assert st.estimates == 5 and dict(st.excluded) == {"motion gap": pytest.approx(0.2)}
    assert st.kept_per_wheel == (4, 4, 3, 4) and st.medians == pytest.approx((0.03,) * 4)
    d = st.to_dict()
    assert d["excluded motion gap"] == "20.0 %" and d["wheel 0 median"] == "0.0300"
    with pytest.raises(ParameterError, match="max_gap"):
        SlipRules(4, HALF, max_gap=0.0)


def test_no_kept_sample_is_said_not_as_a_number() -> None:
    rules = SlipRules(2, HALF)
    rules.judge(0.0, STILL, STILL, [0.0, 0.0], [0.0, 0.0], [0.0, 0.0])
    assert all(math.isnan(m) for m in rules.status.medians)
    assert rules.status.to_dict()["wheel 1 median"] == "n/a"


def _offline(run: dict[str, object]) -> np.ndarray:
    """`bag slip`'s per-wheel medians of ``run`` (its clock offset estimated)."""
    m = motion_from_poses(run["t_pose"], run["p"], run["q"], 0.2)  # type: ignore[arg-type]
    res = estimate_slip(mecanum.description(), run["t_enc"],  # type: ignore[arg-type]
                        run["enc"] / mecanum.GEAR, m)  # type: ignore[operator]
    return np.array([st.median for st in res.stats])


@pytest.mark.slow
@pytest.mark.parametrize(("seed", "fraction"), [(1, 0.01), (4, 0.05)])
def test_live_on_the_hold_recording_agrees_with_the_truth_and_offline(
        seed: int, fraction: float) -> None:
    run = mocap_holds.run(seed, fraction, duration=30.0)
    live = live_feed.feed(run)
    # the per-sample slip carries the encoder noise, 0.05 rad/s on r = 0.0485 m, 2.4 mm/s
    # on a driven speed of ~0.3 m/s: ~0.8 %, ~0.4 % after the 0.1 s filter; the median
    # of ~3700 kept samples, correlated over ~0.1 s (~300 independent), is good to
    # 1.25 * 0.004 / sqrt(300) = 3e-4; 0.003 is ten times that (the issue asks 0.01)
    med = live.medians()
    np.testing.assert_allclose(med, mecanum.SLIPS, atol=0.003)
    np.testing.assert_allclose(med, _offline(run), atol=0.003)
    # the status' running medians are the same samples' (the last 5000 at most)
    np.testing.assert_allclose(live.tracker.status.medians, med, atol=1e-9)
    # the rules at work: ~14 % standstill (2 s at rest at each end of 30 s, the ramps),
    # where /slip carries the filter's 0; none of those zeros is trusted
    assert np.mean(live.slip == 0.0) > 0.1 and not np.any(live.trusted == 0.0)
    share = np.isnan(live.trusted).mean(axis=0)
    assert np.all((share > 0.1) & (share < 0.3)), share
    assert dict(live.tracker.status.excluded)["standstill"] == pytest.approx(0.14, abs=0.03)


@pytest.mark.slow
def test_two_plays_give_the_same_medians() -> None:
    run = mocap_holds.run(4, 0.05, duration=30.0)
    a = live_feed.feed(run)
    # the second play: the joint states up to 20 ms late, 1 % of all messages lost
    b = live_feed.feed(run, joint_delay=0.02, drop=0.01, seed=3)
    assert len(b.slip) < len(a.slip)
    # pairing by stamp makes the arrival order irrelevant; the lost 1 % moves a median
    # of ~3700 samples by about 0.01 * its spread (~0.004): 4e-5; the issue asks 0.005
    np.testing.assert_allclose(a.medians(), b.medians(), atol=0.005)
    np.testing.assert_allclose(a.medians(), b.medians(), atol=5e-4)


def test_a_veto_excludes_the_sample_and_must_be_a_reason() -> None:
    rules = SlipRules(4, HALF)
    got = rules.judge(1.0, (0.3, 0.0, 0.0), STILL, [0.03] * 4, [0.3] * 4, [0.31] * 4,
                      veto="pose held")
    assert got.reason == "pose held" and not got.kept.any()
    assert dict(rules.status.excluded) == {"pose held": 1.0}
    with pytest.raises(ParameterError, match="veto"):
        rules.judge(1.01, (0.3, 0.0, 0.0), STILL, [0.03] * 4, [0.3] * 4, [0.31] * 4,
                    veto="bored")


@pytest.mark.slow
def test_a_stream_held_most_of_its_time_is_not_trusted() -> None:
    # the tracker solves one pose in four and repeats it: held 3 intervals in 4 (75 %)
    run = mocap_holds.run(5, 0.0, duration=20.0, solved_every=4)
    live = live_feed.feed(run)
    # the recent held share (time constant 2 s) passes 0.5 after 2 ln(0.75 / 0.25) =
    # 2.2 s of stream; from then on nothing is trusted, though estimates go on from
    # the one pose in four (~42 Hz) with /slip as before (the mux's input)
    assert live.problems.get("pose-held", 0) > 0
    assert len(live.slip) > 300
    trusted_after = np.isfinite(live.trusted[len(live.trusted) // 4:])
    assert not trusted_after.any()
    assert dict(live.tracker.status.excluded)["pose held"] > 0.7
