"""Issue 28, a start without a lurch: the start/step/stop figures of a run
(slipctl.experiments.studies.start_step) on synthetic traces, the speed schedule, and
one closed-loop start of El-Dorado II on flat ground through the whole graph."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from slipctl.experiments.engine.schedule import ScheduleError, SpeedSchedule
from slipctl.experiments.studies.start_step import (
    REFERENCE_MARGIN,
    SCHEDULE,
    START_X,
    Trace,
    figures,
    reference_duration,
)


def _trace(v_m: np.ndarray, dt: float = 0.01, commands: np.ndarray | None = None) -> Trace:
    t = 100.0 + dt * np.arange(v_m.size)          # a simulated clock that does not start at 0
    x = np.concatenate([[0.0], np.cumsum(v_m[:-1] * dt)])
    # wheel commands of a 0.1 m wheel, never against the travel (the mux's standstill)
    cmd = np.column_stack([np.maximum(v_m, 0.0) / 0.1] * 2) if commands is None else commands
    v_d = np.array([SCHEDULE.speed_at(s - t[0]) for s in t])
    return Trace(t=t, v_d=v_d, v_c=v_d, v_m=v_m, x=x, t_cmd=t, commands=cmd)


def test_the_schedule_holds_each_step_and_refuses_a_bad_one() -> None:
    s = SpeedSchedule(((0, 0.2), (6, 0.1), (10, 0.2), (14, 0.0)))
    assert [s.speed_at(t) for t in (0.0, 5.99, 6.0, 9.0, 10.0, 13.9, 14.0, 99.0)] == \
        [0.2, 0.2, 0.1, 0.1, 0.2, 0.2, 0.0, 0.0]
    assert s.phases(16.5)[-1] == (14.0, 16.5, 0.0)
    for bad in ((), ((1.0, 0.2),), ((0.0, 0.2), (0.0, 0.1)), ((0.0, float("nan")),)):
        with pytest.raises(ScheduleError):
            SpeedSchedule(bad)


def test_the_figures_of_a_known_trace() -> None:
    # the default schedule on a made-up body speed: a start that overshoots to 0.22
    # (peak 1.1) and dips to 0.16 (floor 0.8) after it had reached 0.19 (0.95 v_d); the
    # step down undershoots 0.1 by 0.004 (4 % of the 0.1 step), the step up passes 0.2
    # by 0.006 (6 %), the stop goes to -0.01 m/s (5 % of 0.2)
    dt = 0.01
    t = dt * np.arange(1650)
    v = np.select([t < 0.5, t < 1.0, t < 1.5, t < 6.0, t < 6.5, t < 10.0, t < 10.5, t < 14.0,
                   t < 14.3],
                  [0.44 * t, 0.22, 0.16, 0.2, 0.096, 0.1, 0.206, 0.2, -0.01], 0.0)
    f = figures(_trace(v))
    assert f.peak == pytest.approx(1.1)
    assert f.floor == pytest.approx(0.8)
    # 0.44 t first reaches 0.19 at t = 0.432 s: the sample at 0.44 s
    assert f.rise == pytest.approx(0.44, abs=1e-6)
    assert f.step_down == pytest.approx(0.04)
    assert f.step_up == pytest.approx(0.06)
    assert f.stop == pytest.approx(0.05)
    # -0.01 m/s for 0.3 s is 3 mm back: less than the 5 mm of a reversal
    assert not f.reversal
    # constant commands over the last 2.5 s of the first phase: no command step
    assert f.command_step_rms == pytest.approx(0.0)
    assert not f.passes(flat=True)
    # 0.6 s at -0.01 m/s (6 mm back) is a reversal, and so is one wheel command < 0
    f = figures(_trace(np.where((t >= 14.0) & (t < 14.6), -0.01, v)))
    assert f.reversal
    cmd = np.column_stack([np.maximum(v, 0.0) / 0.1] * 2)
    cmd[300, 1] = -0.1
    assert figures(_trace(v, commands=cmd)).reversal


def test_a_start_that_never_reaches_095_has_no_floor() -> None:
    t = 0.01 * np.arange(1650)
    f = figures(_trace(np.where(t < 6.0, 0.18, 0.1)))
    assert f.peak == pytest.approx(0.9)
    assert f.floor is None and f.rise is None
    assert not f.passes(flat=True) and f.passes(flat=False) is False


def _bump(x: np.ndarray, at: float) -> np.ndarray:
    """A push of the ground locked to the position: +6 mm/s at x = ``at`` [m], 5 cm wide."""
    return 0.006 * np.exp(-(((x - at) / 0.05) ** 2))


def _reference(v_d: float, bump_at: float, dt: float = 0.01) -> Trace:
    # a run at v_d from standstill over the same ground: a 0.5 m/s^2 rise, then v_d plus
    # the same push at the same x
    t = dt * np.arange(3000)
    v = np.minimum(0.5 * t, v_d)
    x = START_X + np.concatenate([[0.0], np.cumsum(v[:-1] * dt)])
    v = v + _bump(x, bump_at)
    return Trace(t=t, v_d=np.full(t.shape, v_d), v_c=v, v_m=v, x=x, t_cmd=t,
                 commands=np.column_stack([v / 0.1] * 2))


def test_a_steps_own_overshoot_leaves_out_what_the_ground_does_at_that_speed() -> None:
    # The schedule's body speed without overshoot: 0.2, 0.1 from 6 s, 0.2 from 10 s, 0
    # from 14 s; the step up overshoots by 3 mm/s for 0.5 s (3 % of its 0.1 m/s), and
    # 2.5 s after it the ground pushes the body 6 mm/s faster at x_b for a while (6 %).
    dt = 0.01
    t = dt * np.arange(1650)
    v = np.select([t < 6.0, t < 10.0, t < 10.5, t < 14.0], [0.2, 0.1, 0.203, 0.2], 0.0)
    base = _trace(v)
    x = START_X + base.x
    x_b = float(np.interp(12.5, t, x))
    v_m = v + np.where((t >= 10.0) & (t < 14.0), _bump(x, x_b), 0.0)
    tr = Trace(t=base.t, v_d=base.v_d, v_c=base.v_c, v_m=v_m, x=x, t_cmd=base.t_cmd,
               commands=base.commands)
    refs = {0.1: _reference(0.1, x_b), 0.2: _reference(0.2, x_b)}
    f = figures(tr, references=refs)
    # over v_d: the push, 6 mm/s (the 3 mm/s overshoot is over before it): 6 %
    assert f.step_up == pytest.approx(0.06, abs=1e-4)
    # own: the reference has the same push at the same x (x_b = 2.8 + 0.1015 + 0.4 =
    # 3.30 m), so only the 3 mm/s remain (at the overshoot, x <= 2.9 m, the push is 8
    # widths away in both runs: exp(-64) ~ 0)
    assert f.step_up_own == pytest.approx(0.03, abs=1e-6)
    # the step down has neither: 0 both ways (it ends at x = 2.8 m, 10 widths before x_b)
    assert f.step_down == pytest.approx(0.0) and f.step_down_own == pytest.approx(0.0)
    assert f.passes(flat=False)
    # without the references the 6 % decides, and it is over the 5 % target
    g = figures(tr)
    assert g.step_up_own is None and not g.passes(flat=False)
    # a reference too short for the phase's ground measures nothing: the 6 % decides
    short = {v_d: Trace(t=r.t[:700], v_d=r.v_d[:700], v_c=r.v_c[:700], v_m=r.v_m[:700],
                        x=r.x[:700], t_cmd=r.t_cmd[:700], commands=r.commands[:700])
             for v_d, r in refs.items()}
    h = figures(tr, references=short)
    # 7 s at 0.2 m/s reach x = 1.2 + 0.04 + 0.2 * 6.6 = 2.56 m; the step up runs from
    # x = 2.8 m to 3.6 m
    assert h.step_up_own is None and not h.passes(flat=False)


def test_a_reference_runs_past_the_farthest_x_at_its_speed() -> None:
    # the schedule at exactly v_d: x = 1.2 + 0.2 * 6 = 2.4 m at 6 s, 2.8 m at 10 s,
    # 3.6 m at 14 s; the farthest x at 0.1 m/s is 2.8 m (the end of the step down),
    # 1.6 m from the start: 16 s at 0.1 m/s; at 0.2 m/s 3.6 m: 12 s; plus the margin
    dt = 0.01
    t = dt * np.arange(1650)
    v = np.select([t < 6.0, t < 10.0, t < 14.0], [0.2, 0.1, 0.2], 0.0)
    base = _trace(v)
    tr = Trace(t=base.t, v_d=base.v_d, v_c=base.v_c, v_m=v, x=START_X + base.x,
               t_cmd=base.t_cmd, commands=base.commands)
    assert reference_duration(tr, 0.1) == pytest.approx(16.0 + REFERENCE_MARGIN, abs=0.02)
    assert reference_duration(tr, 0.2) == pytest.approx(12.0 + REFERENCE_MARGIN, abs=0.02)
    # a standstill needs no reference run: refused, with the value
    for bad in (0.0, float("nan")):
        with pytest.raises(ScheduleError, match="v_d"):
            reference_duration(tr, bad)


@pytest.mark.slow
def test_el_dorado_ii_starts_on_flat_ground_without_a_lurch(tmp_path: Path) -> None:
    # Issue 28: from standstill at v_d 0.2 m/s the law before peaked at 0.285 m/s (1.42
    # v_d: v_c on its 0.5 m/s limit while the filtered speed lagged, the wheels at their
    # 3 rad/s) and then dipped to 0.156 m/s (0.78).  Now: peak at most 1.05 v_d, and once
    # at 0.95 v_d never below 0.85 v_d.  4 s simulated: the old dip was at 1.4 s.
    from slipctl.experiments.studies.start_step import run_one

    row = run_one(None, "flat", "after", tmp_path / "start.mcap",
                  schedule=SpeedSchedule(((0.0, 0.2),)), after=4.0)
    f = row.figures
    assert f.peak <= 1.05
    assert f.floor is not None and f.floor >= 0.85
    assert not f.reversal
