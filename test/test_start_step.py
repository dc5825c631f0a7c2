"""Issue 28, a start without a lurch: the start/step/stop figures of a run
(slipctl.experiments.studies.start_step) on synthetic traces, the speed schedule, and
one closed-loop start of El-Dorado II on flat ground through the whole graph."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from slipctl.experiments.engine.schedule import ScheduleError, SpeedSchedule
from slipctl.experiments.studies.start_step import SCHEDULE, Trace, figures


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
