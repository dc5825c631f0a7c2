"""Experiment plumbing: the run command's JSON, Table 3 aggregation and findings."""

from __future__ import annotations

import json

import pytest

from slipctl.cli.main import main
from slipctl.experiments.engine.result import RunMetrics, RunResult
from slipctl.experiments.engine.spec import RunSpec, RunSpecError
from slipctl.experiments.studies.table3 import aggregate, findings, format_table


@pytest.mark.slow
def test_run_command_json(capfd: pytest.CaptureFixture[str], tmp_path: object) -> None:
    # the run uses ROS_DOMAIN_ID: the domain test/conftest.py claimed for this session
    bag = f"{tmp_path}/r.mcap"
    code = main(["experiment", "run", "--terrain", "flat", "--method", "M1", "--x-end", "0.7",
                 "--x-from", "0.3", "--x-to", "0.6", "--bag", bag, "--json", "--quiet"])
    data = json.loads(capfd.readouterr().out)   # capfd: pybullet needs a real fd
    assert code == 0 and data["status"] == "ok", data
    assert data["error"] is None, data["error"]
    for key in ("terrain", "seed", "method", "effective_work", "time", "mean_speed", "v_d",
                "bag"):
        assert key in data
    assert data["bag"] == bag
    # 0.3 m at about v_d (1 - s) with s ~ 0.07 on flat ground: about 1.6 s
    assert data["time"] == pytest.approx(0.3 / (0.2 * (1 - 0.07)), rel=0.1)


def test_bad_run_spec_is_refused() -> None:
    with pytest.raises(RunSpecError, match="method 'M9'"):
        RunSpec(terrain="flat", method="M9")
    with pytest.raises(RunSpecError, match="x_from"):
        RunSpec(terrain="flat", method="M1", x_from=3.0, x_to=2.0)


def _run(terrain: str, method: str, work: float, time: float, speed: float,
         spread: float, seed: int | None = None) -> RunResult:
    return RunResult(spec=RunSpec(terrain=terrain, method=method, seed=seed),
                     status="ok", metrics=RunMetrics(effective_work=work, time=time,
                                                     mean_speed=speed, slip_spread=spread,
                                                     slip_mae=0.02))


def test_table3_aggregation_and_findings() -> None:
    runs = [_run("t", "M1", 100.0, 10.0, 0.15, 0.05, 1), _run("t", "M1", 110.0, 12.0, 0.14,
                                                              0.07, 2),
            _run("t", "M2", 95.0, 10.5, 0.15, 0.01, 1), _run("t", "M2", 97.0, 11.5, 0.15,
                                                             0.01, 2),
            _run("t", "M3", 100.0, 8.0, 0.199, 0.01, 1), _run("t", "M3", 102.0, 8.4, 0.198,
                                                              0.02, 2)]
    agg = aggregate(runs)
    # mean and sample std over the two seeds: M1 work (100 + 110)/2 = 105, std 7.07
    assert agg["t"]["M1"]["effective_work"].mean == pytest.approx(105.0)
    assert agg["t"]["M1"]["effective_work"].std == pytest.approx(7.0711, rel=1e-4)
    checks = {f.statement: f.holds for f in findings(agg, 0.2)}
    assert checks["t: M3 time <= 0.85 x M1 time"]          # 8.2 / 11 = 0.745
    assert checks["t: M2 energy not above M1 energy"]      # 96 < 105
    assert checks["t: M3 mean speed within 5 % of v_d"]
    table = format_table(agg)
    assert "| t | M3/M1 | 0.962 |" in table                 # 101 / 105
