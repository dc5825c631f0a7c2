"""The severity study's analysis on made-up results whose ratios are known."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from slipctl.core.rover.rover_file import default_rover
from slipctl.core.terramechanics.travel import wheel_speed_for
from slipctl.experiments.engine.result import RunMetrics, RunResult
from slipctl.experiments.engine.spec import RunSpec
from slipctl.experiments.engine.sweep import Sweep
from slipctl.experiments.studies.severity import (
    analyse,
    conditions,
    crossing,
    levels,
    p_law_speed,
    paper_points,
)
from slipctl.experiments.studies.severity_report import plot_severity, severity_markdown
from test.support.figures import lines, points, record_saved, scatters, the_figure, vlines

L = 2.5            # the x0 = 1.5-4 m window [m]
V_D = 0.2


def _runs(grade: float, slip: float, omega_m3: float = 0.0) -> list[RunResult]:
    """M1 at v_d (1 - s); M3 holding v_d; M2 like M1 with 5 % less work."""
    terrain = f"flat?grade_deg={grade:g}"
    v1 = V_D * (1.0 - slip)
    out = []
    for method, speed, work, omega in (("M1", v1, 100.0, 0.0), ("M2", v1, 95.0, 0.0),
                                       ("M3", V_D, 99.0, omega_m3)):
        out.append(RunResult(
            spec=RunSpec(terrain=terrain, method=method), status="ok",
            metrics=RunMetrics(time=L / speed, mean_speed=speed, effective_work=work,
                               true_slip_mean=slip, omega_limit_fraction=omega,
                               torque_limit_fraction=0.0)))
    return out


def test_paper_points_sit_at_the_slip_their_time_ratio_implies() -> None:
    p = paper_points()
    # Table 3: bumped M3 9.52 s against M1 13.26 s, so s = 1 - 9.52/13.26 = 0.282
    assert p["bumped_unsymmetrical"]["slip"] == pytest.approx(1 - 9.52 / 13.26)
    assert p["random_rough"]["time_m3"] == pytest.approx(13.18 / 15.91)
    assert p["random_rough"]["work_m2"] == pytest.approx(401.3 / 434.1)


def test_ratios_crossings_and_limits() -> None:
    runs = [r for g, s in ((2, 0.1), (4, 0.2), (6, 0.3)) for r in _runs(g, s)]
    runs += _runs(8, 0.35, omega_m3=0.4)
    conds = conditions(runs)
    assert len(conds) == 4
    for c in conds:
        # M3 holds v_d: M3/M1 time = v_M1 / v_d = 1 - s
        assert c.time_m3 == pytest.approx(1.0 - c.slip)
        assert c.work_m2 == pytest.approx(0.95) and c.work_m3 == pytest.approx(0.99)
    assert conds[-1].at_limit == ("M3 omega_max",)
    lv = levels(conds)
    # M3/M1 time falls linearly, 0.9 at s = 0.1 and 0.8 at s = 0.2: 0.83 at s = 0.17
    hit = crossing(lv, 0.83)
    assert hit is not None and hit[0] == pytest.approx(0.17)
    assert crossing(lv, 0.5) is None


def test_report_statements() -> None:
    runs = [r for g, s in ((2, 0.1), (4, 0.2), (6, 0.3)) for r in _runs(g, s)]
    rep = analyse(runs)
    text = " ".join(rep.statements)
    assert "random M3/M1 time 0.83" in text and "flat at M1 slip 0.17" in text
    assert "bumped M3/M1 time 0.72" in text and "flat at M1 slip 0.28" in text
    md = severity_markdown(rep, Sweep(name="t", runs=tuple(r.spec for r in runs)))
    assert "| flat | grade_deg 4 | 1 | 0.200 | 0.800 | 0.800 | 0.950 | 0.990 | 1.000 | - |" in md


def test_the_slip_limit_is_where_m3_needs_omega_max_to_hold_v_d() -> None:
    runs = _runs(2, 0.1)
    v_d = runs[0].spec.v_d
    rep = analyse(runs)
    # El-Dorado II: r_s = 0.092 + 0.5 * 0.010 m, the mux's omega_max 3 rad/s
    r_s, omega_max = default_rover().wheel.r_s, 3.0
    assert r_s == pytest.approx(0.097)
    # Eq. 12: holding v_d at slip s takes omega = v_d / (r_s (1 - s)); at the limit
    # that is the rover's omega_max, below it less, above it more than the motors give
    assert wheel_speed_for(v_d, rep.slip_limit, r_s) == pytest.approx(omega_max, rel=1e-9)
    assert wheel_speed_for(v_d, rep.slip_limit - 0.01, r_s) < omega_max
    assert wheel_speed_for(v_d, rep.slip_limit + 0.01, r_s) > omega_max
    assert 0.0 < rep.slip_limit < 1.0
    assert (f"with omega_max = {omega_max:g} rad/s M3 can hold v_d only up to "
            f"s = {rep.slip_limit:.3f}") in " ".join(rep.statements)


def test_the_plot_draws_each_condition_against_m1_slip(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    saved = record_saved(monkeypatch)
    runs = [r for g, s in ((2, 0.1), (4, 0.2), (6, 0.3)) for r in _runs(g, s)]
    runs += _runs(8, 0.35, omega_m3=0.4)
    rep = analyse(runs)
    plot_severity(rep, tmp_path / "s.png")
    fig = the_figure(saved, tmp_path / "s.png")
    panels = dict(zip(("time_m3", "speed_m3", "work_m2", "work_m3"), fig.axes[:4],
                      strict=True))
    slips = np.array([0.1, 0.2, 0.3])
    # _runs: M3/M1 time = 1 - s (M3 holds v_d), M3 speed / v_d = 1, M2/M1 and M3/M1
    # work 95/100 and 99/100.  In the s = 0.35 condition M3 is at omega_max: that point
    # is hollow on the three panels that compare M3, filled on the M2/M1 one
    expected = {"time_m3": 1.0 - slips, "speed_m3": np.ones(3), "work_m2": np.full(3, 0.95),
                "work_m3": np.full(3, 0.99)}
    paper = paper_points()
    for attr, ax in panels.items():
        assert ax.get_xlabel() == "M1 mean slip over x0 = 1.5-4 m [-]"
        drawn = scatters(ax)
        filled = points(drawn, label="flat", filled=True)
        hollow = points(drawn, filled=False)
        if attr == "work_m2":   # M1 and M2 at no limit: s = 0.35 filled like the others
            np.testing.assert_allclose(filled, np.c_[[*slips, 0.35], np.full(4, 0.95)],
                                       atol=1e-12)
            assert not len(hollow)
        else:
            np.testing.assert_allclose(filled, np.c_[slips, expected[attr]], atol=1e-12)
            # the s = 0.35 one: M3 time 1 - 0.35, speed v_d, work 99/100
            at_limit = {"time_m3": 0.65, "speed_m3": 1.0, "work_m3": 0.99}[attr]
            np.testing.assert_allclose(hollow, [[0.35, at_limit]], atol=1e-12)
        assert rep.slip_limit in [pytest.approx(x) for x in vlines(ax)]
        stars = points(drawn, label="", filled=True)
        if attr == "speed_m3":  # Table 3 gives no speeds
            assert not len(stars)
        else:                   # the paper's Table 3 points
            want = sorted((p["slip"], p[attr]) for p in paper.values())
            np.testing.assert_allclose(sorted(map(tuple, stars.tolist())), want, rtol=1e-12)
    one_minus_s = lines(panels["time_m3"])["1 - s (M3 holds v_d)"]
    np.testing.assert_allclose(one_minus_s[:, 1], 1.0 - one_minus_s[:, 0], atol=1e-12)
    assert one_minus_s[-1, 0] >= 0.35       # the line spans the conditions drawn


def test_proportional_law_speed() -> None:
    # v = (v_d + k_p (v_d - v)) (1 - s): at s = 0.3, k_p = 10: v / v_d = 1 - 0.3 / 8
    assert p_law_speed(0.3, 10.0) == pytest.approx(0.9625)
    assert p_law_speed(0.0, 10.0) == 1.0
