"""The severity study's analysis on made-up results whose ratios are known."""

from __future__ import annotations

from pathlib import Path

import pytest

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


def test_report_statements_and_plot(tmp_path: Path) -> None:
    runs = [r for g, s in ((2, 0.1), (4, 0.2), (6, 0.3)) for r in _runs(g, s)]
    rep = analyse(runs)
    text = " ".join(rep.statements)
    assert "random M3/M1 time 0.83" in text and "flat at M1 slip 0.17" in text
    assert "bumped M3/M1 time 0.72" in text and "flat at M1 slip 0.28" in text
    # the rover: v_d / (r_s omega_max) = 0.2 / (0.097 * 3), so omega_max binds past s = 0.313
    assert rep.slip_limit == pytest.approx(1 - 0.2 / (0.097 * 3.0), rel=1e-6)
    md = severity_markdown(rep, Sweep(name="t", runs=tuple(r.spec for r in runs)))
    assert "| flat | grade_deg 4 | 1 | 0.200 | 0.800 | 0.800 | 0.950 | 0.990 | 1.000 | - |" in md
    plot_severity(rep, tmp_path / "s.png")
    assert (tmp_path / "s.png").stat().st_size > 10000


def test_proportional_law_speed() -> None:
    # v = (v_d + k_p (v_d - v)) (1 - s): at s = 0.3, k_p = 10: v / v_d = 1 - 0.3 / 8
    assert p_law_speed(0.3, 10.0) == pytest.approx(0.9625)
    assert p_law_speed(0.0, 10.0) == 1.0
