"""Run specs, results, graph parameters, sweep grids and result tables (no ROS runs)."""

from __future__ import annotations

import io
import json
from pathlib import Path

import pytest

from slipctl.experiments.engine.graph_params import (
    ParamsFileError,
    graph_parameters,
    merge,
    node_overrides,
    read_params_file,
)
from slipctl.experiments.engine.progress import Progress
from slipctl.experiments.engine.result import RunMetrics, RunResult
from slipctl.experiments.engine.spec import RunSpec, RunSpecError
from slipctl.experiments.engine.sweep import SweepError, load_sweep, sweep_from_mapping
from slipctl.experiments.engine.table import ResultTable
from slipctl.paths import config_dir

BUMPY = "bumped_unsymmetrical"


def test_spec_round_trip_and_key() -> None:
    s = RunSpec(terrain=f"{BUMPY}?h_scale=2.0&grade_deg=5", method="m3", seed=2,
                overrides={"velocity_compensator.kd": 0.0, "path_follower.lookahead": 0.4})
    assert s.terrain == f"{BUMPY}?grade_deg=5&h_scale=2" and s.method == "M3"
    assert s.overrides == (("path_follower.lookahead", 0.4), ("velocity_compensator.kd", 0.0))
    again = RunSpec.from_dict(json.loads(json.dumps(s.to_dict())))
    assert again == s
    # the key names what the run is, not where it runs
    assert s.placed(bag="/x.mcap", domain_id=5).key == s.key
    assert RunSpec(terrain=BUMPY, method="M3", seed=3).key != RunSpec(
        terrain=BUMPY, method="M3", seed=2).key
    assert "?" not in s.label and "=" not in s.label


@pytest.mark.parametrize(("data", "message"), [
    ({"terrain": "flat", "method": "M1", "speed": 1}, "unknown run spec field(s) 'speed'"),
    ({"method": "M1"}, "lacks 'terrain'"),
    ({"terrain": "flat?h_scale", "method": "M1"}, "is not key=value"),
    ({"terrain": "flat", "method": "M1", "v_d": -1}, "v_d = -1 must be finite and > 0"),
    ({"terrain": "flat", "method": "M1", "overrides": {"kd": 1}}, "'kd' is not 'node_name"),
    ({"terrain": "flat", "method": "M1", "seed": -2}, "seed = -2"),
])
def test_bad_specs_are_refused(data: dict[str, object], message: str) -> None:
    with pytest.raises(RunSpecError) as info:
        RunSpec.from_dict(data)
    assert message in str(info.value)


def test_result_row_round_trip() -> None:
    spec = RunSpec(terrain="random_rough?rms=0.03", method="M2", seed=1,
                   overrides={"velocity_compensator.kd": 0.0}, bag="/b.mcap")
    r = RunResult(spec=spec, status="ok", metrics=RunMetrics(
        effective_work=200.0, time=13.0, slip_mean_per_wheel=(0.1, 0.2, 0.3, 0.4),
        true_slip_mean=0.25), sim_time=20.0, wall_time=10.0, bag="/b.mcap", host="h")
    row = r.to_row()
    # tidy: spec fields, derived terrain and parameter columns, metrics, run facts
    assert row["terrain_preset"] == "random_rough" and row["terrain.rms"] == 0.03
    assert row["param.velocity_compensator.kd"] == 0.0 and row["slip_mean_w3"] == 0.3
    assert row["real_time_factor"] == pytest.approx(2.0)
    assert RunResult.from_row(json.loads(json.dumps(row))) == r


def test_graph_parameters_come_from_the_params_files() -> None:
    files = {name: read_params_file(config_dir() / name)
             for name in ("controller.yaml", "experiment.yaml")}
    # the params file the executables use triggers on /odom; the lockstep graph says
    # cmd_vel in its own file, with the reason beside it
    assert files["controller.yaml"]["velocity_compensator"]["trigger"] == "odom"
    assert files["experiment.yaml"]["velocity_compensator"]["trigger"] == "cmd_vel"
    spec = RunSpec(terrain=BUMPY, method="M2", v_d=0.3, x_end=3.0,
                   overrides={"velocity_compensator.kd": 0, "sim_bridge.t_max": 10.0})
    p = graph_parameters(spec)
    assert p["velocity_compensator"]["trigger"] == "cmd_vel"
    assert p["velocity_compensator"]["kp"] == files["controller.yaml"][
        "velocity_compensator"]["kp"]
    # an integer override of a float parameter becomes a float (ROS refuses int for double)
    assert p["velocity_compensator"]["kd"] == 0.0
    assert isinstance(p["velocity_compensator"]["kd"], float)
    assert p["wheel_command_mux"]["method"] == "M2"
    assert p["path_follower"]["speed"] == 0.3
    assert p["path_follower"]["path_length"] == pytest.approx(3.0 + 1.0)
    assert p["sim_bridge"]["terrain"] == BUMPY and p["sim_bridge"]["t_max"] == 10.0
    assert p["sim_bridge"]["mode"] == "lockstep"
    names = {q.name: q.value for q in node_overrides(p, "velocity_compensator")}
    assert names["use_sim_time"] is True and names["trigger"] == "cmd_vel"


def test_params_file_reader(tmp_path: Path) -> None:
    f = tmp_path / "p.yaml"
    f.write_text("/a:\n  ros__parameters:\n    x: 1.0\n/**:\n  ros__parameters:\n    y: 2\n")
    data = read_params_file(f)
    assert data == {"a": {"x": 1.0}, "/**": {"y": 2}}
    assert {q.name for q in node_overrides(merge([data]), "a")} == {"x", "y"}
    f.write_text("a:\n  x: 1\n")
    with pytest.raises(ParamsFileError, match="entry 'a' is not 'NODE: ros__parameters"):
        read_params_file(f)


def test_sweep_grid_expansion() -> None:
    sweep = sweep_from_mapping({
        "name": "t", "base": {"v_d": 0.25},
        "grids": [{"terrain": [{"preset": BUMPY, "h_scale": [1, 2], "grade_deg": 3}, "flat"],
                   "method": ["M1", "M3"], "seed": [1, 2],
                   "overrides": {"velocity_compensator.kd": [0.0, 2.0]}},
                  {"terrain": "flat", "method": "M1", "seed": 1,
                   "overrides": [{"velocity_compensator.kd": 0.0}]}]})
    # 3 terrains x 2 methods x 2 seeds x 2 kd = 24; the second grid repeats one of them
    assert len(sweep.runs) == 24
    assert {s.terrain for s in sweep.runs} == {
        f"{BUMPY}?grade_deg=3&h_scale=1", f"{BUMPY}?grade_deg=3&h_scale=2", "flat"}
    assert all(s.v_d == 0.25 for s in sweep.runs)
    placed = sweep.placed(Path("/bags"))
    assert len({s.bag for s in placed}) == 24


@pytest.mark.parametrize(("data", "message"), [
    ({"grid": {"terain": ["flat"]}}, "'terain' is not a run field"),
    ({"grid": {"terrain": ["flat?h_scale=2"], "method": "M1"}},
     "'h_scale' does not apply to a 'flat' terrain"),
    ({"grid": {"terrain": ["moon"], "method": "M1"}}, "unknown preset 'moon'"),
    ({"grid": {"terrain": ["flat"], "method": "M1", "soil": "mud"}}, "unknown soil 'mud'"),
    ({"grid": {"terrain": "flat"}, "grids": []}, "either 'grid'"),
    ({"grids": [{"terrain": "flat", "method": "M9"}]}, "grid 1: method 'M9'"),
    ({"grid": {"terrain": "flat", "method": "M1"}, "extra": 1}, "unknown key(s) extra"),
])
def test_bad_sweeps_are_refused(data: dict[str, object], message: str) -> None:
    with pytest.raises(SweepError) as info:
        sweep_from_mapping(data)
    assert message in str(info.value)


def test_severity_study_spec() -> None:
    sweep = load_sweep(config_dir() / "sweeps" / "severity.yaml")
    by: dict[str, set[str]] = {}
    for s in sweep.runs:
        by.setdefault(s.terrain.split("?")[0], set()).add(s.terrain)
    # >= 5 severities of each family, plus grades; every method on every terrain and seed
    assert len([t for t in by[BUMPY] if "h_scale" in t]) >= 5
    assert len([t for t in by["random_rough"] if "rms" in t]) >= 5
    assert len(by["flat"]) >= 5
    assert {s.method for s in sweep.runs} == {"M1", "M2", "M3"}
    assert {s.seed for s in sweep.runs if s.terrain.startswith("random")} == {1, 2, 3}


def _result(terrain: str, method: str, status: str = "ok", seed: int | None = None
            ) -> RunResult:
    return RunResult(spec=RunSpec(terrain=terrain, method=method, seed=seed), status=status,
                     metrics=RunMetrics(time=10.0, effective_work=100.0), wall_time=1.0)


def test_table_streams_and_resumes(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                   ) -> None:
    a, b = _result(f"{BUMPY}?h_scale=2", "M1"), _result("random_rough?rms=0.02", "M2", seed=3)
    c = _result("flat", "M3", status="killed")
    table = ResultTable(tmp_path)
    assert table.start([a.spec, b.spec, c.spec], resume=False) == {}
    for r in (a, b, c):
        table.add(r)
    table.close()
    header = (tmp_path / "runs.csv").read_text().splitlines()[0].split(",")
    assert {"terrain.h_scale", "terrain.rms", "status", "error", "bag", "wall_time",
            "effective_work", "true_slip_mean"} <= set(header)
    # a run killed while its line was written leaves a damaged last line: skipped, said
    with table.jsonl.open("a") as fh:
        fh.write('{"key": "abc", "sta')
    again = ResultTable(tmp_path)
    done = again.start([a.spec, b.spec, c.spec], resume=True)
    # finished runs are reused; the killed one will run again
    assert set(done) == {a.spec.key, b.spec.key}
    assert done[b.spec.key] == b
    assert "skipped 1 unreadable line" in capsys.readouterr().err
    again.close()
    assert len((tmp_path / "runs.csv").read_text().splitlines()) == 1 + 3


def test_plain_progress_lines_have_an_eta() -> None:
    out = io.StringIO()
    p = Progress("t", stream=out, bar=False)
    p.start(3, skipped=1)
    p.update(_result("flat", "M1"))
    p.update(_result("flat", "M2", status="error"))
    p.close()
    lines = out.getvalue().splitlines()
    assert lines[0] == "t: 3 runs (1 already done)"
    assert lines[1].startswith("[1/3] flat_M1: ok (time 10.00 s") and "ETA" in lines[1]
    assert lines[2].startswith("[2/3] flat_M2: error")


def test_a_run_on_another_soil_simulates_a_copy_of_the_default_rover() -> None:
    from slipctl.core.rover.rover_file import default_rover, load_rover_file
    from slipctl.core.validation import ParameterError
    from slipctl.experiments.engine.graph_params import graph_parameters
    from slipctl.experiments.engine.soil import run_config

    spec = RunSpec(terrain="flat", method="M2", soil="dry_sand_ding2015")
    with run_config(spec.soil, None) as (folder, rover):
        assert folder == config_dir() and rover is not None
        copy = load_rover_file(rover)
        # El-Dorado II's rover file with the run's soil, nothing else changed
        assert copy.soil.name.lower() == "dry_sand_ding2015"
        assert copy.urdf_path == default_rover().urdf_path
        assert copy.wheel_joints == default_rover().wheel_joints
        assert copy.mass == pytest.approx(default_rover().mass)
        params = graph_parameters(spec, folder, rover)
        # the simulator plays the copy; the controller nodes keep their default rover
        assert params["sim_bridge"]["rover"] == rover
        assert "rover" not in params["inverse_kinematics"]
    assert not Path(rover).exists()
    assert default_rover().soil.name == "lunar_regolith_sim_ishigami2007_fig7cal"
    with run_config(None, None) as (_, rover):
        assert rover is None                # the default rover on its own soil
    with pytest.raises(ParameterError, match="unknown soil 'mud'"), run_config("mud", None):
        pass


def test_an_override_naming_no_parameter_is_refused() -> None:
    import os

    from slipctl.experiments.engine.runner import RunError, run_closed_loop

    spec = RunSpec(terrain="flat", method="M1", overrides={"velocity_compensator.kdd": 1.0},
                   domain_id=int(os.environ["ROS_DOMAIN_ID"]))
    with pytest.raises(RunError, match="node 'velocity_compensator' has no parameter 'kdd'"):
        run_closed_loop(spec)
    with pytest.raises(RunError, match="the graph has no node 'compensator'"):
        run_closed_loop(RunSpec(terrain="flat", method="M1", overrides={"compensator.kd": 1.0},
                                domain_id=int(os.environ["ROS_DOMAIN_ID"])))


def test_a_run_leaves_the_process_logger_levels_as_they_were() -> None:
    import os

    from rclpy.logging import get_logger_level

    from slipctl.experiments.engine.runner import GRAPH_NODES, RunError, run_closed_loop

    before = {n: get_logger_level(n) for n in GRAPH_NODES}
    with pytest.raises(RunError):
        run_closed_loop(RunSpec(terrain="flat", method="M1", overrides={"compensator.kd": 1.0},
                                domain_id=int(os.environ["ROS_DOMAIN_ID"])))
    assert {n: get_logger_level(n) for n in GRAPH_NODES} == before
