"""Motion capture that holds its last pose (issue 29 item 1): the hold rule
(slipctl.core.inputs.holds) sample by sample and on a whole track, the pose track
not split by the catch-ups, and the slip recovered on the constructed recordings of
test/support/mocap_holds.py (holds of 30-150 ms covering 1 and 5 % of the time,
catch-ups up to 8 cm, the recorded jitter) through the core and through `bag slip`."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from slipctl.core.errors import DomainError
from slipctl.core.inputs.holds import HoldError, HoldRule, HoldTracker, find_holds
from slipctl.core.offline.trajectory import motion_from_poses
from slipctl.core.offline.wheel_slip import estimate_slip
from slipctl.core.validation import ParameterError
from test.support import mecanum, mocap_holds


def _line(n: int = 200, rate: float = 170.0, v: float = 0.5) -> tuple[np.ndarray, ...]:
    """A straight track at ``v`` [m/s] along x, 0.3 mm of noise, level attitude."""
    rng = np.random.default_rng(0)
    t = np.arange(n) / rate
    p = np.stack([v * t, np.zeros(n), np.full(n, 0.05)], axis=1) + rng.normal(0, 3e-4, (n, 3))
    q = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    return t, p, q


def _hold(p: np.ndarray, q: np.ndarray, a: int, b: int) -> None:
    """Samples a+1 .. b-1 repeat sample a (a hold ending at sample b)."""
    p[a + 1:b] = p[a]
    q[a + 1:b] = q[a]


def test_the_rule_drops_exact_repeats_and_keeps_the_catch_up() -> None:
    t, p, q = _line()
    _hold(p, q, 50, 68)            # 17 repeats: 100 ms at 170 Hz
    _hold(p, q, 120, 126)
    h = find_holds(t, p, q)
    expected = np.zeros(len(t), bool)
    expected[51:68] = expected[121:126] = True
    np.testing.assert_array_equal(h.held, expected)
    assert h.runs == 2
    # held time: the intervals ending at a held sample, 17 + 5 of them at 1/170 s
    assert h.held_time == pytest.approx(22 / 170.0)
    assert h.fraction == pytest.approx(22 / 199)
    assert h.longest == pytest.approx(17 / 170.0)
    # the catch-up: from sample 50 to 68, 18 intervals at 0.5 m/s (noise 0.3 mm)
    assert h.largest_step == pytest.approx(0.5 * 18 / 170.0, abs=2e-3)
    assert "2 holds" in h.describe() and h.to_dict()["held_samples"] == 22


def test_sample_by_sample_is_the_whole_track_rule() -> None:
    t, p, q = _line()
    _hold(p, q, 30, 40)
    tr = HoldTracker()
    live = [tr.held(float(ti), pi, qi) for ti, pi, qi in zip(t, p, q, strict=True)]
    h = find_holds(t, p, q)
    np.testing.assert_array_equal(live, h.held)
    assert (tr.runs, tr.held_count) == (h.runs, int(h.held.sum()))
    assert tr.fraction == pytest.approx(h.fraction)


def test_the_tolerance_and_the_attitude() -> None:
    t, p, q = _line(10)
    p[4] = p[3] + [5e-6, 0.0, 0.0]          # within 1e-5 m: a repeat
    p[7] = p[6] + [5e-5, 0.0, 0.0]          # 5e-5 m: a new measurement (not at rest)
    assert list(np.flatnonzero(find_holds(t, p, q).held)) == [4]
    q2 = q.copy()
    q2[4] = [0.0, 0.0, np.sin(1e-3), np.cos(1e-3)]   # turned 2 mrad: not a repeat
    assert not find_holds(t, p, q2).held.any()
    assert find_holds(t, p, None).held[4]             # position only
    # a stamp not later than the newest is never a hold
    tr = HoldTracker()
    assert not tr.held(1.0, (0, 0, 0)) and not tr.held(1.0, (0, 0, 0))
    assert tr.held(1.01, (0, 0, 0))
    with pytest.raises(ParameterError, match=r"holds\.tolerance"):
        HoldRule(tolerance=-1.0)


def test_a_track_held_most_of_its_time_is_refused_in_one_line() -> None:
    t, p, q = _line(400)
    for a in range(0, 400, 5):              # solved at 34 Hz, published at 170 Hz
        _hold(p, q, a, min(a + 5, 400))
    h = find_holds(t, p, q)
    assert h.fraction == pytest.approx(0.8, abs=0.01)       # 4 of every 5 intervals
    with pytest.raises(HoldError, match=r"^/pose: the pose is held .* for 80 % of the "
                       r"track .* over 50 %") as exc:
        motion_from_poses(t, p, q, 0.2, source="/pose")
    assert "\n" not in str(exc.value) and isinstance(exc.value, DomainError)


def test_the_catch_up_does_not_split_the_track_and_the_velocity_is_kept() -> None:
    t, p, q = _line(600)
    for a in (100, 250, 400):
        _hold(p, q, a, a + 25)              # 147 ms holds: 7.4 cm catch-ups at 0.5 m/s
    m = motion_from_poses(t, p, q, 0.2)
    assert m.glitches is not None and m.glitches.jump_times == ()
    assert m.holds is not None and m.holds.runs == 3
    # the local lines through the kept samples: 0.5 m/s within the noise's slope
    inner = (m.t > 0.2) & (m.t < m.t[-1] - 0.2)
    np.testing.assert_allclose(m.v_body[inner, 0], 0.5, atol=0.02)
    # without the rule, each catch-up is a jump: the track is split three times
    raw = motion_from_poses(t, p, q, 0.2, holds=None)
    assert raw.glitches is not None and len(raw.glitches.jump_times) == 3


@pytest.mark.parametrize("fraction", [0.01, 0.05])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_slip_recovered_on_the_hold_recordings(seed: int, fraction: float) -> None:
    r = mocap_holds.run(seed, fraction)
    m = motion_from_poses(r["t_pose"], r["p"], r["q"], 0.2)  # type: ignore[arg-type]
    h, g = m.holds, m.glitches
    assert h is not None and g is not None
    assert h.fraction == pytest.approx(fraction, abs=0.006)
    assert h.longest <= mocap_holds.MAX_HOLD + 0.01 and h.largest_step > 0.04
    assert g.jump_times == ()                 # no catch-up is a jump
    res = estimate_slip(mecanum.description(), r["t_enc"],  # type: ignore[arg-type]
                        r["enc"] / mecanum.GEAR, m)  # type: ignore[operator]
    for st, truth in zip(res.stats, mecanum.SLIPS, strict=True):
        assert st.median == pytest.approx(truth, abs=0.01), (st, truth)
    assert res.clock_offset == pytest.approx(mecanum.OFFSET, abs=5e-3)
    assert res.trust is not None and res.trust.believable, res.trust.warnings


def _description(tmp_path):  # type: ignore[no-untyped-def]
    desc = tmp_path / "mecanum4.yaml"
    desc.write_text(yaml.safe_dump(mecanum.description_yaml()))
    return desc


def test_bag_slip_on_a_hold_recording(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    from slipctl.cli.main import main

    bag = tmp_path / "holds.mcap"
    r = mocap_holds.write_bag(bag, 4, 0.05)
    argv = ["bag", "slip", str(bag), "--description", str(_description(tmp_path)),
            "--gear-ratio", "300"]
    assert main([*argv, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["holds"]["held_fraction"] == pytest.approx(0.05, abs=0.006)
    assert d["holds"]["held_samples"] >= 0.97 * r["held"]  # type: ignore[operator]
    assert d["glitches"]["jumps"] == 0 and d["trust"]["believable"]
    for (joint, s), truth in zip(d["wheels"].items(), mecanum.SLIPS, strict=True):
        assert s["median"] == pytest.approx(truth, abs=0.01), joint
    assert main(argv) == 0
    assert "held poses dropped" in capsys.readouterr().out


def test_bag_slip_on_a_track_held_most_of_the_time(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    from slipctl.cli.main import main

    bag = tmp_path / "held.mcap"
    mocap_holds.write_bag(bag, 5, 0.0, duration=20.0, solved_every=5)
    argv = ["bag", "slip", str(bag), "--description", str(_description(tmp_path)),
            "--gear-ratio", "300"]
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1
    assert "the pose is held" in err and "no motion from it" in err
