"""Slip from recordings with real-world timing (issue 21): jittered, bunched, repeated,
out-of-order stamps and gaps (test/support/jitter.py), on a constructed mecanum run
(test/support/mecanum.py); the clock offset found or refused; the trust figures."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from slipctl.core.offline.clock_offset import MIN_CORRELATION
from slipctl.core.offline.stamps import in_time_order, stamp_stats
from slipctl.core.offline.trajectory import TrajectoryError, motion_from_poses
from slipctl.core.offline.wheel_slip import OfflineSlipError, SlipSettings, estimate_slip
from test.support import mecanum
from test.support.jitter import recorded_times


def test_stamps_sorted_repeats_merged_and_counted() -> None:
    t = np.array([0.0, 0.02, 0.01, 0.02, 0.03])
    y = np.array([0.0, 2.0, 1.0, 4.0, 3.0])
    ts, (ys,) = in_time_order(t, y)
    np.testing.assert_array_equal(ts, [0.0, 0.01, 0.02, 0.03])
    np.testing.assert_array_equal(ys, [0.0, 1.0, 3.0, 3.0])   # (2 + 4) / 2 at t = 0.02
    s = stamp_stats(t)
    assert (s.samples, s.duplicates, s.out_of_order) == (5, 1, 1)
    assert s.median_dt == pytest.approx(0.01)


def test_the_generator_has_the_recorded_timing() -> None:
    _, stamps = recorded_times(59.0, np.random.default_rng(1))
    s = stamp_stats(stamps)
    # issue 21: 6 us .. 0.2 s around a 5.9 ms median, 4 % under 1 ms
    assert s.median_dt == pytest.approx(5.9e-3, abs=0.1e-3)
    assert 0.025 < s.bunched < 0.05 and s.min_dt < 1e-5 and 0.1 < s.max_dt <= 0.2
    assert s.duplicates > 0 and s.out_of_order > 0 and s.gaps > 0


def _run(seed: int, duration: float = mecanum.DURATION, **timing: float):  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(seed)
    te, val = mecanum.encoders(rng, duration)
    tm, p, q = mecanum.poses(rng, duration=duration, **timing)
    m = motion_from_poses(tm, p, q, 0.2)
    return te, val / mecanum.GEAR, m


def test_mecanum_run_with_real_timing_gives_slip_offset_and_no_spurious_splits() -> None:
    te, omega, m = _run(7)
    minutes = (m.t[-1] - m.t[0]) / 60.0
    g = m.glitches
    assert g is not None
    # no jump in the constructed track: every split would be spurious (goal < 5 a minute)
    assert len(g.jump_times) / minutes < 5.0
    res = estimate_slip(mecanum.description(), te, omega, m)
    assert res.offset_source == "estimated"
    assert res.clock_offset == pytest.approx(mecanum.OFFSET, abs=5e-3)
    for stt, truth in zip(res.stats, mecanum.SLIPS, strict=True):
        assert stt.median == pytest.approx(truth, abs=0.01), stt
    tr = res.trust
    assert tr is not None and tr.believable, tr.warnings
    assert tr.correlation > 0.95 and tr.excluded < 0.2 and tr.relative_residual < 0.05


def test_a_real_jump_in_a_jittered_track_still_splits_it_once() -> None:
    rng = np.random.default_rng(4)
    tm, p, q = mecanum.poses(rng, duration=20.0)
    p[tm > tm.min() + 10.0] += [0.3, 0.0, 0.0]
    m = motion_from_poses(tm, p, q, 0.2)
    assert m.glitches is not None and len(m.glitches.jump_times) == 1
    assert m.glitches.jump_times[0] == pytest.approx(tm.min() + 10.0, abs=0.03)


def test_standard_wheels_on_a_mecanum_robot_are_not_believed() -> None:
    te, omega, m = _run(7)
    d = mecanum.description()
    std = dataclasses.replace(d, wheels=tuple(
        dataclasses.replace(w, kind="standard", roller_angle=None) for w in d.wheels))
    # strafing drives the wheels with no heading travel: the speeds do not fit
    with pytest.raises(OfflineSlipError, match=r"clock offset .* not found"):
        estimate_slip(std, te, omega, m)
    res = estimate_slip(std, te, omega, m, settings=SlipSettings(clock_offset=mecanum.OFFSET))
    assert res.trust is not None and not res.trust.believable
    assert res.trust.warning_line().startswith("warning: do not trust this slip: ")


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), late=st.floats(0.0, 0.08),
       bursts=st.floats(0.0, 20.0), gaps=st.floats(0.0, 15.0), dup=st.floats(0.0, 0.02),
       swap=st.floats(0.0, 0.02))
def test_slip_is_recovered_under_any_such_jitter(seed: int, late: float, bursts: float,
                                                 gaps: float, dup: float,
                                                 swap: float) -> None:
    te, omega, m = _run(seed, 25.0, late=late, bursts_per_min=bursts, gaps_per_min=gaps,
                        dup=dup, swap=swap)
    res = estimate_slip(mecanum.description(), te, omega, m)
    # 25 s (not the 59 s of the recording, where 5 ms holds): fewer speed changes
    assert abs(res.clock_offset - mecanum.OFFSET) < 0.01
    for stt, truth in zip(res.stats, mecanum.SLIPS, strict=True):
        assert abs(stt.median - truth) < 0.01, (stt, truth)


def test_bad_inputs_say_what_cannot_be_computed() -> None:
    te, omega, m = _run(7, 20.0)
    d = mecanum.description()
    with pytest.raises(OfflineSlipError, match=r"^no slip: the wheels never turn"):
        estimate_slip(d, te, 0.0 * omega, m)
    far = dataclasses.replace(m, t=m.t + 3600.0)
    with pytest.raises(OfflineSlipError, match="do not overlap within the offset search"):
        estimate_slip(d, te, omega, far)
    # the encoders replaced by noise: no offset fits, no number
    noise = np.random.default_rng(0).normal(0.0, 5.0, omega.shape)
    with pytest.raises(OfflineSlipError, match=f"needs {MIN_CORRELATION:g}"):
        estimate_slip(d, te, noise, m)
    rng = np.random.default_rng(2)
    tm, p, q = mecanum.poses(rng, duration=20.0)
    sparse = slice(None, None, 400)          # ~0.4 Hz against a 0.2 s window
    with pytest.raises(TrajectoryError, match="too sparse for a velocity"):
        motion_from_poses(tm[sparse], p[sparse], q[sparse], 0.2, None)
    noisy = p + rng.normal(0.0, 0.1, p.shape)  # 10 cm: ~0.3 m/s of velocity noise
    with pytest.raises(TrajectoryError, match="too noisy for a velocity"):
        motion_from_poses(tm, noisy, q, 0.2, None)
    assert math.isfinite(m.t[0])


def test_bag_slip_on_the_constructed_recording(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    """The recording as a rosbags bag, through the CLI as a user runs it."""
    import json

    import yaml

    from slipctl.cli.main import main

    bag = tmp_path / "mecanum_run"
    counts = mecanum.write_bag(bag)
    desc = tmp_path / "mecanum4.yaml"
    desc.write_text(yaml.safe_dump(mecanum.description_yaml()))
    argv = ["bag", "slip", str(bag), "--description", str(desc), "--gear-ratio", "300"]
    assert main([*argv, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["time_rules"] == {"/wheel_states": "header stamps",
                               "/optitrack/pose": "header stamps"}
    timing = d["timing"]["/optitrack/pose"]
    assert timing["samples"] == counts["/optitrack/pose"] and timing["out_of_order"] > 0
    assert d["clock_offset"]["value_s"] == pytest.approx(mecanum.OFFSET, abs=5e-3)
    for (joint, s), truth in zip(d["wheels"].items(), mecanum.SLIPS, strict=True):
        assert s["median"] == pytest.approx(truth, abs=0.01), joint
    assert d["trust"]["believable"] and d["warning"] == ""
    assert d["trust"]["track_splits_per_minute"] < 5.0
    # described with standard wheels: refused in one line, no number
    std = mecanum.description_yaml()
    for w in std["rover_description"]["wheels"]:  # type: ignore[index]
        w.pop("kind")
        w.pop("roller_angle")
    desc.write_text(yaml.safe_dump(std))
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and "clock offset" in err and "not found" in err
