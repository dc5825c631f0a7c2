"""The experiment engine's ``rover`` (``--rover FILE``): specs, graph parameters, the run's
config, result rows for any number of wheels, the command line; no closed-loop run here
(test/test_rovers_closed_loop.py runs them)."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from slipctl.cli.main import main
from slipctl.core.rover.rover_file import RoverFileError, load_rover_file
from slipctl.experiments.engine.graph_params import graph_parameters
from slipctl.experiments.engine.result import RunMetrics, RunResult
from slipctl.experiments.engine.rover import ROVER_NODES, rover_argument, rover_limits
from slipctl.experiments.engine.soil import run_config
from slipctl.experiments.engine.spec import RunSpec, RunSpecError
from slipctl.experiments.engine.sweep import SweepError, check_runnable
from slipctl.experiments.studies.rovers import RoversReport
from slipctl.paths import config_dir

SHIPPED = config_dir() / "rovers"


def test_no_rover_keeps_the_keys_of_the_runs_before_rover_files() -> None:
    # the key of this spec before RunSpec had a rover field (computed on f2358f1): a
    # resumed table keeps its finished El-Dorado II runs
    spec = RunSpec(terrain="bumped_unsymmetrical", method="M1")
    assert spec.rover is None
    assert spec.key == "6214d120d75d7c5b"
    other = RunSpec(terrain="bumped_unsymmetrical", method="M1", rover="rocker_bogie6")
    assert other.key != spec.key
    assert other.label == "rocker_bogie6_bumped_unsymmetrical_M1"
    assert RunSpec.from_dict(other.to_dict()) == other


def test_a_bad_rover_field_is_refused() -> None:
    with pytest.raises(RunSpecError, match="rover = ''"):
        RunSpec(terrain="flat", method="M1", rover="")


def test_the_graph_drives_the_rover_file_with_its_own_limits() -> None:
    p = graph_parameters(RunSpec(terrain="flat", method="M3", rover="rocker_bogie6"))
    path = str((SHIPPED / "rocker_bogie6.yaml").resolve())
    for node in ROVER_NODES:
        assert p[node]["rover"] == path, node
    lim = rover_limits("rocker_bogie6")
    # the URDF's: wheel joints 8 rad/s and 3 N*m, steering joints +-1.2 rad; not the
    # params files' El-Dorado II values (15 N*m, 3 rad/s)
    assert lim == {"omega_max": 8.0, "t_max": 3.0, "steering_limit": pytest.approx(1.2)}
    assert p["sim_bridge"]["t_max"] == 3.0
    assert p["wheel_command_mux"]["omega_max"] == 8.0
    assert p["inverse_kinematics"]["steering_limit"] == pytest.approx(1.2)
    # an override still wins
    p = graph_parameters(RunSpec(terrain="flat", method="M3", rover="skid4",
                                 overrides={"wheel_command_mux.omega_max": 4.0}))
    assert p["wheel_command_mux"]["omega_max"] == 4.0


def test_without_a_rover_the_graph_is_as_before() -> None:
    p = graph_parameters(RunSpec(terrain="flat", method="M3"))
    assert p["sim_bridge"]["rover"] == "" and p["slip_estimator"]["rover"] == ""
    assert "rover" not in p["inverse_kinematics"] and "rover" not in p["wheel_command_mux"]
    assert p["sim_bridge"]["t_max"] == 15.0 and p["wheel_command_mux"]["omega_max"] == 3.0


def test_a_ratio_run_gives_the_rover_to_the_bridge_alone() -> None:
    p = graph_parameters(RunSpec(terrain="slope_9", method="RATIO", rover="skid4"))
    assert p["sim_bridge"]["rover"].endswith("skid4.yaml")
    assert "rover" not in p.get("inverse_kinematics", {})


def test_ratio_commander_layout_of_any_rover() -> None:
    from slipctl.experiments.engine.runner import _ratio_layout

    assert _ratio_layout(None) == {}
    # rocker_bogie6: wheels fl, ml, rl, rr, mr, fr at x = 0.267, 0, -0.267, -0.267, 0,
    # 0.267 m: the corners ahead of the mean x (0) are the front ones; 4 steered corners
    assert _ratio_layout("rocker_bogie6") == {
        "front": (True, False, False, False, False, True), "n_steering": 4}
    assert _ratio_layout("skid4")["n_steering"] == 0


def test_a_run_on_another_soil_reads_a_copy_of_the_rover_file() -> None:
    with run_config("dry_sand_ding2015", "skid4") as (_, rover):
        assert rover is not None
        data = yaml.safe_load(Path(rover).read_text())["rover"]
        assert data["soil"] == "dry_sand_ding2015"
        assert Path(data["urdf"]).is_absolute()
        model = load_rover_file(rover)
        assert model.soil.name == "dry_sand_ding2015"
        assert model.wheel_joints == load_rover_file(SHIPPED / "skid4.yaml").wheel_joints
    assert not Path(rover).exists()
    with run_config(None, "skid4") as (_, rover):
        assert rover == str((SHIPPED / "skid4.yaml").resolve())
    with run_config(None, None) as (_, rover):
        assert rover is None


def test_rover_argument_names_the_shipped_rovers() -> None:
    assert rover_argument("skid4") == "skid4"
    assert rover_argument(str(SHIPPED / "skid4.yaml")) == "skid4"
    with pytest.raises(RoverFileError, match=r"'nope'.*eldorado2, rocker_bogie6, skid4"):
        rover_argument("nope")


def test_a_bad_rover_file_is_refused_on_the_command_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("rover: {name: x}\n")
    for argv in (["experiment", "run", "--rover", str(bad)],
                 ["experiment", "compare", "--rover", str(bad), "--out", str(tmp_path)],
                 ["experiment", "sweep", "--rover", str(bad), "--out", str(tmp_path)],
                 ["experiment", "rovers", "--rovers", f"skid4,{bad}"]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert str(bad) in err and "'urdf' is missing" in err, (argv, err)
        assert "Traceback" not in err


def test_write_docs_with_a_rover_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["experiment", "table3", "--rover", "skid4", "--write-docs"]) == 2
    assert "--write-docs" in capsys.readouterr().err


def test_a_sweep_refuses_a_missing_rover_file() -> None:
    with pytest.raises(SweepError, match=r"no_such_rover\.yaml"):
        check_runnable(RunSpec(terrain="flat", method="M1", rover="no_such_rover.yaml"))


def test_result_rows_carry_every_wheel() -> None:
    for per in ((0.1, 0.2, 0.3, 0.4), (0.1, 0.2, 0.3, 0.4, 0.5, 0.6), None):
        r = RunResult(spec=RunSpec(terrain="flat", method="M1", rover="rocker_bogie6"),
                      status="ok", metrics=RunMetrics(slip_mean_per_wheel=per))
        row = r.to_row()
        # four columns at least (El-Dorado II's tables), one per wheel beyond
        assert sum(k.startswith("slip_mean_w") for k in row) == max(4, len(per or ()))
        back = RunResult.from_row(row)
        assert back.metrics.slip_mean_per_wheel == per
        assert back.spec.rover == "rocker_bogie6"
    # a 4-wheel row in a table that also holds 6-wheel rows: w5, w6 empty
    row = RunResult(spec=RunSpec(terrain="flat", method="M1"), status="ok",
                    metrics=RunMetrics(slip_mean_per_wheel=(0.1, 0.2, 0.3, 0.4))).to_row()
    row.update(slip_mean_w5=None, slip_mean_w6=None)
    assert RunResult.from_row(row).metrics.slip_mean_per_wheel == (0.1, 0.2, 0.3, 0.4)


def test_rovers_table_has_a_row_per_rover_and_method() -> None:
    runs = [RunResult(spec=RunSpec(terrain="bumped_unsymmetrical", method=m, rover=r),
                      status="ok", metrics=RunMetrics(mean_speed=0.19, slip_spread=0.01,
                                                      effective_work=w, time=7.0))
            for r in ("skid4", "eldorado2") for m, w in (("M1", 100.0), ("M3", 90.0))]
    rep = RoversReport(terrain="bumped_unsymmetrical", v_d=0.2, runs=runs,
                       fluctuation={runs[0].spec.key: 0.0123}, wall_time=1.0)
    lines = rep.table().splitlines()
    assert len(lines) == 2 + 4
    assert lines[2].startswith("| skid4 | M1 | 0.1900 | 0.0123 | 0.0100 | 100.0 | 7.00 | 1.000")
    assert "| eldorado2 | M3 |" in lines[5] and "| n/a |" in lines[5]
    assert "| 0.900 |" in lines[5]             # M3 work over M1 work of the same rover


def test_severity_analysis_takes_the_runs_rover() -> None:
    from slipctl.experiments.studies.severity import analyse

    def run(rover: str | None) -> RunResult:
        return RunResult(spec=RunSpec(terrain="bumped_unsymmetrical", method="M1",
                                      rover=rover), status="ok",
                         metrics=RunMetrics(true_slip_mean=0.1, time=10.0,
                                            effective_work=100.0))
    # the slip at which M3 needs omega_max to hold v_d, Eq. 3: s = 1 - v_d / (omega r_s);
    # El-Dorado II: 1 - 0.2 / (3.0 * 0.097) = 0.313; rocker_bogie6 (its URDF's 8 rad/s,
    # r_s 0.0775 m): 1 - 0.2 / (8.0 * 0.0775) = 0.677
    assert analyse([run(None)]).slip_limit == pytest.approx(1 - 0.2 / (3.0 * 0.097), abs=1e-3)
    assert analyse([run("rocker_bogie6")]).slip_limit == pytest.approx(
        1 - 0.2 / (8.0 * 0.0775), abs=1e-3)
