"""``slipctl quasistatic``: sweep / solve / dof output, errors and generated files."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from slipctl.cli.main import main
from test.support.figures import lines, record_saved, the_figure


def run_json(capsys: pytest.CaptureFixture[str], argv: list[str]) -> tuple[int, dict]:
    code = main(argv)
    out = capsys.readouterr().out
    return code, json.loads(out)


def test_sweep_json_schema(capsys: pytest.CaptureFixture[str]) -> None:
    code, d = run_json(capsys, ["quasistatic", "sweep", "--slope-deg", "9",
                                "--ratios", "0.8,1,1.25", "--json"])
    assert code == 0
    assert [p["ratio"] for p in d["sweep"]] == [0.8, 1.0, 1.25]
    for key in ("sweep", "optimum", "equal_slip"):
        items = d[key] if key == "sweep" else [d[key]]
        for item in items:
            assert {"ratio", "s1", "s2", "energy"} <= item.keys()
            assert item["status"] == "ok"
            assert all(math.isfinite(item[k]) for k in ("ratio", "s1", "s2", "energy"))
    eq, opt = d["equal_slip"], d["optimum"]
    assert eq["s1"] == pytest.approx(eq["s2"], abs=1e-12)
    assert eq["ratio"] == pytest.approx(1.0)
    assert opt["energy"] <= eq["energy"]
    assert min(p["energy"] for p in d["sweep"]) >= opt["energy"]
    assert d["distance"] == 0.5


def test_sweep_distance_scales_energy(capsys: pytest.CaptureFixture[str]) -> None:
    # quasi-static energy is proportional to the distance travelled
    _, a = run_json(capsys, ["quasistatic", "sweep", "--ratios", "1", "--json"])
    _, b = run_json(capsys, ["quasistatic", "sweep", "--ratios", "1", "--distance", "2",
                             "--json"])
    assert b["sweep"][0]["energy"] == pytest.approx(4.0 * a["sweep"][0]["energy"], rel=1e-9)


def test_steep_slope_reports_no_equilibrium(capsys: pytest.CaptureFixture[str]) -> None:
    code, d = run_json(capsys, ["quasistatic", "sweep", "--slope-deg", "35", "--ratios",
                                "0.5,1,2", "--json"])
    assert code == 0
    for item in [*d["sweep"], d["optimum"], d["equal_slip"]]:
        assert item["status"] == "no_equilibrium"
        assert item["energy"] is None and item["s1"] is None
        assert "cannot climb" in item["message"]
    code = main(["quasistatic", "solve", "--slope-deg", "35"])
    out = capsys.readouterr().out
    assert code == 1
    assert "no equilibrium" in out and "nan" not in out.lower()


def test_solve_and_dof(capsys: pytest.CaptureFixture[str]) -> None:
    code, d = run_json(capsys, ["quasistatic", "solve", "--ratio", "1.2", "--speed", "0.05",
                                "--json"])
    assert code == 0 and d["status"] == "ok"
    # Eq. 12 on a uniform slope: omega_i r_s (1 - s_i) = v
    r_s = 0.092 + 0.5 * 0.010
    for w, s in zip(d["wheel_speeds"], d["slips"], strict=True):
        assert w * r_s * (1.0 - s) == pytest.approx(0.05, rel=1e-12)
    assert d["wheel_speeds"][0] / d["wheel_speeds"][1] == pytest.approx(1.2, rel=1e-10)
    code, d = run_json(capsys, ["quasistatic", "dof", "--n-s", "3", "--json"])
    assert code == 0
    assert (d["unknown_forces"], d["slip_dof"]) == (5, 2)


@pytest.mark.parametrize("argv", [
    ["quasistatic", "sweep", "--ratios", "abc"],
    ["quasistatic", "sweep", "--ratios", "1,-2"],
    ["quasistatic", "sweep", "--slope-deg", "70"],
    ["quasistatic", "dof", "--n-s", "1"],
])
def test_bad_input_is_one_line_exit_2(capsys: pytest.CaptureFixture[str],
                                      argv: list[str]) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("slipctl quasistatic: error:")
    assert "Traceback" not in err


def test_plot_and_results_section(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                  monkeypatch: pytest.MonkeyPatch) -> None:
    saved = record_saved(monkeypatch)
    png, md = tmp_path / "fig7.png", tmp_path / "results.md"
    md.write_text("# Results\n\nhand-written intro\n")
    code, d = run_json(capsys, ["quasistatic", "sweep", "--ratios", "0.8,1,1.25", "--plot",
                                str(png), "--write-results", str(md), "--json"])
    assert code == 0
    text = md.read_text()
    assert "hand-written intro" in text
    assert "<!-- BEGIN fig7-quasistatic -->" in text and "68.87" in text
    assert "![Fig. 7 quasi-static](fig7.png)" in text
    # the plot shows the sweep the command computed (its --json): energy over the
    # ratio on top, the front and rear slips below, both on a log ratio axis
    ax_e, ax_s = the_figure(saved, png).axes
    sweep = d["sweep"]
    drawn_e, drawn_s = lines(ax_e), lines(ax_s)
    np.testing.assert_allclose(drawn_e["sweep (quasi-static)"],
                               [(p["ratio"], p["energy"]) for p in sweep], rtol=1e-12)
    np.testing.assert_allclose(drawn_s["s1 (front)"], [(p["ratio"], p["s1"]) for p in sweep],
                               rtol=1e-12)
    np.testing.assert_allclose(drawn_s["s2 (rear)"], [(p["ratio"], p["s2"]) for p in sweep],
                               rtol=1e-12)
    # the optimum (Eq. 11) and the equal-slip point (Eq. 13, ratio 1) as single markers
    for key, prefix in (("optimum", "optimum (Eq. 11)"), ("equal_slip", "equal slip (Eq. 13)")):
        [xy] = [v for k, v in drawn_e.items() if k.startswith(prefix)]
        np.testing.assert_allclose(xy, [(d[key]["ratio"], d[key]["energy"])], rtol=1e-12)
    np.testing.assert_allclose(drawn_s["optimum"],
                               [(d["optimum"]["ratio"], d["optimum"]["s1"]),
                                (d["optimum"]["ratio"], d["optimum"]["s2"])], rtol=1e-12)
    # at the default slope (9 deg) and distance (0.5 m) the paper's points are drawn too
    np.testing.assert_allclose(drawn_e["paper: optimum (dynamics simulation)"],
                               [(0.952, 68.87)])
    np.testing.assert_allclose(drawn_e["paper: equal slip"], [(1.0, 68.94)])
    assert ax_e.get_xscale() == ax_s.get_xscale() == "log"
    assert ax_e.get_ylabel() == "effective energy for 0.5 m [J]"
    assert ax_s.get_ylabel() == "slip ratio [-]"


# --------------------------------------------------------------------- --rover FILE

def test_rover_file_runs_the_analyses_with_its_own_axles(
        capsys: pytest.CaptureFixture[str]) -> None:
    # rocker_bogie6: 3 axle pairs, slip DOF 2 (Eq. 8), one bogie pair
    code, d = run_json(capsys, ["quasistatic", "dof", "--rover", "rocker_bogie6", "--json"])
    assert code == 0 and d["n_s"] == 3 and d["slip_dof"] == 2
    assert d["planar"]["bogies"] == [["bogie_l_joint", "bogie_r_joint"]]
    code, d = run_json(capsys, ["quasistatic", "compare", "--rover", "rocker_bogie6",
                                "--bump-deg", "20", "--json"])
    assert code == 0 and d["ok"] and d["slip_dof"] == 2
    assert len(d["equal_slip"]["slips"]) == len(d["optimum"]["slips"]) == 3
    assert d["optimum"]["energy"] < d["equal_slip"]["energy"]
    # measured 1.0026 (docs/rovers.md); equal slip is sub-optimal and close
    assert 1.0 < d["ratio"] <= 1.01
    assert d["ratio"] == pytest.approx(d["equal_slip"]["energy"] / d["optimum"]["energy"],
                                       rel=1e-12)
    # its 75 mm wheels cannot climb the paper's 12 deg slope: exit 1 and why, no traceback
    code = main(["quasistatic", "compare", "--rover", "rocker_bogie6"])
    out = capsys.readouterr().out
    assert code == 1 and "cannot climb" in out and "12 deg slope" in out
    # the sweep and the single solve take the file too: 3 slips per point
    code, d = run_json(capsys, ["quasistatic", "sweep", "--rover", "rocker_bogie6",
                                "--slope-deg", "3", "--ratios", "1", "--json"])
    assert code == 0 and d["planar"]["n_s"] == 3
    assert len(d["sweep"][0]["slips"]) == 3
    code, d = run_json(capsys, ["quasistatic", "solve", "--rover", "rocker_bogie6",
                                "--slope-deg", "3", "--json"])
    assert code == 0 and len(d["slips"]) == 3 and len(d["wheel_speeds"]) == 3


def test_rover_option_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["quasistatic", "dof", "--rover", "skid4", "--n-s", "3"]) == 2
    assert "has 2 axle pairs" in capsys.readouterr().err
    assert main(["quasistatic", "compare", "--rover", str(tmp_path / "none.yaml")]) == 2
    assert "none.yaml" in capsys.readouterr().err
    assert main(["quasistatic", "sweep", "--rover", "skid4", "--write-results",
                 str(tmp_path / "r.md")]) == 2
    assert "--write-results" in capsys.readouterr().err
    assert not (tmp_path / "r.md").exists()
    assert main(["quasistatic", "compare", "--bump-deg", "70"]) == 2
    assert "--bump-deg 70" in capsys.readouterr().err
