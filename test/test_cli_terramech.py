"""The ``slipctl terramech curve`` and ``experiment fig2`` commands, in-process."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from slipctl.cli.main import main
from slipctl.core.rover.params import soil_preset, wheel_preset
from slipctl.core.terramechanics.performance import traction_curve
from slipctl.core.terramechanics.wheel import WheelSoilModel
from test.support.figures import lines, record_saved, the_figure, vlines


def test_curve_json_has_the_documented_keys(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["terramech", "curve", "--wheel", "Wh31", "--soil", "hit_lss1_ding2015",
                 "--load", "100", "--slip", "0:0.2:0.1", "--json"])
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert [p["slip"] for p in data["points"]] == pytest.approx([0.0, 0.1, 0.2])
    for key in ("slip", "sinkage", "theta1", "drawbar_pull", "resistance_torque", "power",
                "tractive_efficiency"):
        assert key in data["points"][0]
    assert set(data["wheel"]) >= {"r", "b", "h", "lambda_s"}
    assert set(data["soil"]) >= {"k_c", "k_phi", "n0", "n1", "c", "phi", "K", "c1", "c2", "c3"}
    # power at v = 10 mm/s: P = T*v/[r_s(1-s)]; check the first point from its own fields
    p0 = data["points"][1]
    r_s = data["wheel"]["r"] + data["wheel"]["lambda_s"] * data["wheel"]["h"]
    assert p0["power"] == pytest.approx(p0["resistance_torque"] * 0.01 / (r_s * 0.9))


def _te_and_p_panels(fig: Figure) -> tuple[Axes, Axes]:
    ax_te, ax_p = fig.axes
    assert (ax_te.get_xlabel(), ax_te.get_ylabel()) == ("slip ratio s [-]",
                                                        "tractive efficiency TE [-]")
    assert (ax_p.get_xlabel(), ax_p.get_ylabel()) == ("slip ratio s [-]", "power P [W]")
    return ax_te, ax_p


def test_curve_table_and_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                              monkeypatch: pytest.MonkeyPatch) -> None:
    saved = record_saved(monkeypatch)
    out = tmp_path / "c.png"
    assert main(["terramech", "curve", "--wheel", "ElDoradoII", "--soil",
                 "lunar_soil_ding2015", "--load", "40", "--slip", "0.1,0.3",
                 "--plot", str(out)]) == 0
    text = capsys.readouterr().out
    assert "sinkage [m]" in text and "TE peaks" in text
    # the plot: TE and P of the model at W = 40 N, v = 0.01 m/s (the default), at the two
    # slips asked for, one line labelled with the wheel
    model = WheelSoilModel(wheel_preset("ElDoradoII"), soil_preset("lunar_soil_ding2015"))
    curve = traction_curve(model, 40.0, np.array([0.1, 0.3]), 0.01)
    assert curve.converged.all()
    ax_te, ax_p = _te_and_p_panels(the_figure(saved, out))
    np.testing.assert_allclose(lines(ax_te)["ElDoradoII"],
                               np.c_[[0.1, 0.3], curve.tractive_efficiency], rtol=1e-12)
    np.testing.assert_allclose(lines(ax_p)["ElDoradoII"], np.c_[[0.1, 0.3], curve.power],
                               rtol=1e-12)
    assert vlines(ax_p) == [0.4]            # the paper's "slope rises past s = 0.4"


@pytest.mark.parametrize(("args", "message"), [
    (["--wheel", "nope", "--soil", "hit_lss1_ding2015", "--load", "10"], "unknown wheel"),
    (["--wheel", "Wh31", "--soil", "hit_lss1_ding2015", "--load", "10", "--slip", "0:1:-1"],
     "bad range"),
    (["--wheel", "Wh31", "--soil", "hit_lss1_ding2015", "--load", "10", "--slip", "1.5"],
     "slip ratio must be"),
])
def test_bad_input_is_one_clear_line(args: list[str], message: str,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["terramech", "curve", *args]) == 2
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err


def test_bad_load_is_an_argparse_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["terramech", "curve", "--wheel", "Wh31", "--soil", "x", "--load", "-3"])
    assert exc.value.code == 2
    assert "must be a finite number > 0" in capsys.readouterr().err


def test_fig2_experiment(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                         monkeypatch: pytest.MonkeyPatch) -> None:
    saved = record_saved(monkeypatch)
    assert main(["experiment", "fig2", "--out", str(tmp_path)]) == 0
    report = (tmp_path / "fig2.md").read_text()
    wheels = ("Wh31", "Wh32", "Wh21", "Wh22", "Wh11", "Wh12")
    for wheel in wheels:
        assert f"| {wheel} |" in report
    # Fig. 2: one TE and one P line per Table 1 wheel, over s = 0 .. 0.9 in steps of 0.01,
    # on the defaults the help gives (hit_lss1_ding2015, W = 100 N, v = 10 mm/s)
    ax_te, ax_p = _te_and_p_panels(the_figure(saved, tmp_path / "fig2.png"))
    te, pw = lines(ax_te), lines(ax_p)
    assert set(te) == set(wheels) and set(pw) == {*wheels, "s = 0.4"}
    slips = np.round(np.arange(0.0, 0.9001, 0.01), 10)
    soil = soil_preset("hit_lss1_ding2015")
    for wheel in wheels:
        c = traction_curve(WheelSoilModel(wheel_preset(wheel), soil), 100.0, slips, 0.01)
        ok = c.converged
        np.testing.assert_allclose(te[wheel], np.c_[slips[ok], c.tractive_efficiency[ok]],
                                   rtol=1e-9, err_msg=wheel)
        np.testing.assert_allclose(pw[wheel], np.c_[slips[ok], c.power[ok]], rtol=1e-9,
                                   err_msg=wheel)


def _curve_help(capsys: pytest.CaptureFixture[str]) -> str:
    with pytest.raises(SystemExit) as exc:
        main(["terramech", "curve", "--help"])
    assert exc.value.code == 0
    return " ".join(capsys.readouterr().out.split())   # argparse's line wrapping undone


def test_the_defaults_the_help_states_are_the_ones_used(
        capsys: pytest.CaptureFixture[str]) -> None:
    text = _curve_help(capsys)
    slip = re.search(r"--slip SLIP .*?\(default (\S+)\)", text)
    speed = re.search(r"--speed SPEED .*?\(default ([0-9.]+),", text)
    assert slip and speed, text
    start, stop, step = map(float, slip.group(1).split(":"))
    d = json.loads(_run_json(capsys, ["--wheel", "Wh31", "--soil", "hit_lss1_ding2015",
                                      "--load", "100"]))
    # START:STOP:STEP with STOP included: 0, 0.02, .., 0.9 (46 slips)
    n = round((stop - start) / step) + 1
    assert [p["slip"] for p in d["points"]] == pytest.approx(start + step * np.arange(n))
    assert d["speed"] == float(speed.group(1))
    # and the power of Eq. 5 is at that speed: P = T v / (r_s (1 - s))
    r_s = d["wheel"]["r"] + d["wheel"]["lambda_s"] * d["wheel"]["h"]
    p = d["points"][10]
    assert p["power"] == pytest.approx(
        p["resistance_torque"] * float(speed.group(1)) / (r_s * (1.0 - p["slip"])))


def test_the_help_example_runs_and_plots_te_and_p_against_slip(
        tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    saved = record_saved(monkeypatch)
    text = _curve_help(capsys)
    example = re.search(r"example: slipctl (.*)$", text)
    assert example, text
    argv = example.group(1).split()
    assert argv[:2] == ["terramech", "curve"]
    plot = tmp_path / argv[argv.index("--plot") + 1]  # "wh31.png", written under tmp_path
    argv[argv.index("--plot") + 1] = str(plot)
    d = json.loads(_run_json(capsys, argv[2:]))
    # the example's --slip 0:0.9:0.05: 19 slips, 0.9 included
    assert [q["slip"] for q in d["points"]] == pytest.approx(np.arange(19) * 0.05)
    # "--plot: also write TE and P against slip": the points the command computed, every
    # one whose load is borne, one line per panel labelled with the wheel
    pts = [q for q in d["points"] if q["converged"]]
    assert len(pts) > 10
    ax_te, ax_p = _te_and_p_panels(the_figure(saved, plot))
    name = d["wheel"]["name"]
    np.testing.assert_allclose(lines(ax_te)[name],
                               [(q["slip"], q["tractive_efficiency"]) for q in pts], rtol=1e-12)
    np.testing.assert_allclose(lines(ax_p)[name], [(q["slip"], q["power"]) for q in pts],
                               rtol=1e-12)


def _run_json(capsys: pytest.CaptureFixture[str], args: list[str]) -> str:
    """``terramech curve ARGS --json``: its output."""
    assert main(["terramech", "curve", *args, "--json"]) == 0
    return capsys.readouterr().out
