"""Metrics (Table 3 quantities) from bags: closed forms of the synthetic run."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from matplotlib.axes import Axes

from slipctl.bag.analysis import metrics
from slipctl.bag.container.reader import BagReader
from slipctl.cli.main import main
from test.support.figures import lines, record_saved, the_figure
from test.support.synthetic import SynthRun, topic_set, write_bag


def test_crossing_time_interpolates_and_refuses_uncovered_ranges() -> None:
    t = np.array([0.0, 1.0, 2.0])
    x = np.array([0.0, 1.0, 3.0])
    assert metrics.crossing_time(t, x, 2.0) == pytest.approx(1.5)  # halfway 1 -> 3
    with pytest.raises(metrics.WindowError, match="never reaches 4"):
        metrics.crossing_time(t, x, 4.0)


def test_integrate_is_exact_for_linear_signals() -> None:
    t = np.linspace(0.0, 10.0, 11)
    y = 2.0 + 3.0 * t
    # integral of 2 + 3t over [1.5, 7.25] = 2*5.75 + 1.5*(7.25^2 - 1.5^2)
    assert metrics.integrate(t, y, 1.5, 7.25) == pytest.approx(
        2 * 5.75 + 1.5 * (7.25**2 - 1.5**2), rel=1e-12)
    assert metrics.integrate(t, y, 20.0, 30.0) == 0.0


def test_slip_stats_spread_and_std() -> None:
    t = np.array([0.0, 1.0, 2.0])
    s = np.tile([0.1, 0.3, 0.2, 0.2], (3, 1))
    st = metrics.slip_stats(t, s, metrics.Window(0.0, 2.0))
    assert st["spread_mean"] == pytest.approx(0.2)
    assert st["std_mean"] == pytest.approx(float(np.std([0.1, 0.3, 0.2, 0.2])))


@pytest.fixture(scope="module")
def synth(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("m") / "run.mcap"
    # 10 s of sim time recorded 5x faster than real time (lockstep sim)
    write_bag(str(p), duration=10.0, topics=topic_set(estimator=True), real_time_factor=5.0)
    return p


def test_summary_matches_closed_form(synth: Path) -> None:
    from slipctl.bag.analysis.inspect import summary

    run = SynthRun()
    with BagReader(synth) as r:
        d = summary(r, x_from=0.1, x_to=0.4)
    # x = 0.05 t: the window is t = 2 .. 8 s of sim time (not of receive time)
    assert d["window"]["t_from_s"] == pytest.approx(2.0, abs=1e-6)
    assert d["traverse_time_s"] == pytest.approx(6.0, abs=1e-6)
    assert d["mean_speed_mps"] == pytest.approx(0.05, rel=1e-6)
    assert d["effective_work_J"] == pytest.approx(run.work(2.0, 8.0), rel=1e-9)
    assert d["sim_effective_work_J"] == pytest.approx(run.work(2.0, 8.0), rel=1e-6)
    assert abs(d["work_rel_error"]) < 0.01
    assert d["slip"]["topic"] == "/slip_estimator/slip"  # preferred over /sim/slip
    assert list(d["slip"]["mean_per_wheel"].values()) == pytest.approx(run.est_slip)
    assert d["slip"]["spread_mean"] == pytest.approx(0.24 - 0.11)


def test_summary_cli_json_and_bad_range(synth: Path, capsys: pytest.CaptureFixture[str]
                                        ) -> None:
    assert main(["bag", "summary", str(synth), "--x-from", "0.1", "--x-to", "0.4",
                 "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["traverse_time_s"] == pytest.approx(6.0, abs=1e-6)
    assert main(["bag", "summary", str(synth), "--x-from", "1.5", "--x-to", "4.0"]) == 2
    err = capsys.readouterr().err
    assert "never reaches 1.5" in err and "Traceback" not in err


def test_export_csv(tmp_path: Path, synth: Path) -> None:
    assert main(["bag", "export", str(synth), "--csv", str(tmp_path / "csv"),
                 "--topics", "/odom", "/joint_states"]) == 0
    rows = (tmp_path / "csv" / "odom.csv").read_text().splitlines()
    head = rows[0].split(",")
    assert len(rows) == 1 + 1000  # 10 s at 100 Hz
    assert head[:2] == ["log_time_ns", "publish_time_ns"]
    col = head.index("pose.pose.position.x")
    assert float(rows[201].split(",")[col]) == pytest.approx(0.05 * 2.0)  # row k: t = k/100


def _check_synth_panels(axes: list[Axes], over: str, prefix: str = "") -> None:
    """The three panels of the synthetic run (closed forms, test/support/synthetic.py)."""
    run = SynthRun()
    t = np.arange(1000) / 100.0                    # 10 s at 100 Hz
    xs = run.v * t if over == "x" else t           # x = v t [m], or t [s] since the start
    a_slip, a_eff, a_vel = axes
    slip, eff, vel = lines(a_slip), lines(a_eff), lines(a_vel)
    for i, (s, tau0) in enumerate(zip(run.est_slip, run.tau0, strict=True)):
        name = f"{prefix}wheel_{i + 1}"
        # the estimator's slip (preferred over /sim/slip), constant
        np.testing.assert_allclose(slip[name], np.c_[xs, np.full(t.size, s)], atol=1e-9)
        # the resistance moment: the wheel effort tau0_i + k t
        np.testing.assert_allclose(eff[name], np.c_[xs, tau0 + run.k * t], atol=1e-9)
    v = vel[f"{prefix}v" if prefix else "v (/odom)"]
    v_d = vel[f"{prefix}v_d" if prefix else "v_d (/cmd_vel)"]
    np.testing.assert_allclose(v, np.c_[xs, np.full(t.size, run.v)], atol=1e-9)
    np.testing.assert_allclose(v_d, np.c_[xs, np.full(t.size, run.v)], atol=1e-9)
    assert a_slip.get_ylabel() == "slip ratio [-]\n(/slip_estimator/slip)"
    assert a_vel.get_xlabel() == {"x": "x [m]", "t": "t [s]"}[over]


def test_plot_draws_the_runs_closed_forms(tmp_path: Path, synth: Path,
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    saved = record_saved(monkeypatch)
    assert main(["bag", "plot", str(synth), "--out", str(tmp_path / "p.png")]) == 0
    _check_synth_panels(the_figure(saved, tmp_path / "p.png").axes, "x")


def test_compare_overlays_each_labelled_run_in_its_colour(
        tmp_path: Path, synth: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    saved = record_saved(monkeypatch)
    assert main(["bag", "compare", f"{synth}=M1", f"{synth}=M3", "--over", "t",
                 "--out", str(tmp_path / "c.png")]) == 0
    axes = the_figure(saved, tmp_path / "c.png").axes
    # the same bag twice: both runs' lines carry the same closed forms, under their labels
    _check_synth_panels(axes, "t", "M1 ")
    _check_synth_panels(axes, "t", "M3 ")
    colours: dict[str, set[str]] = {}
    for ax in axes:
        for ln in ax.get_lines():
            if not ln.get_label().startswith("_"):
                colours.setdefault(ln.get_label().split()[0], set()).add(str(ln.get_color()))
    assert set(colours) == {"M1", "M3"}
    assert len(colours["M1"]) == len(colours["M3"]) == 1 and colours["M1"] != colours["M3"]


def test_crossing_before_the_bag_starts_is_refused() -> None:
    # the run starts at x = 2 m: a window from x = 1.5 m cannot be measured from this bag
    with pytest.raises(metrics.WindowError, match=r"starts at x = 2\.000"):
        metrics.crossing_time(np.array([0.0, 1.0, 2.0]), np.array([2.0, 2.5, 3.0]), 1.5)
    # starting exactly at the level is a crossing at the first sample
    assert metrics.crossing_time(np.array([0.0, 1.0]), np.array([1.5, 2.0]), 1.5) == 0.0


def test_slip_means_use_the_covered_part_of_the_window() -> None:
    # constant slip 0.2 sampled over t = 3..8 s, window 2..8 s: the mean is 0.2, not
    # 0.2 * 5/6 (the integral over the covered 5 s divided by the full 6 s)
    t = np.linspace(3.0, 8.0, 51)
    s = np.full((51, 4), 0.2)
    st = metrics.slip_stats(t, s, metrics.Window(2.0, 8.0))
    np.testing.assert_allclose(st["mean_per_wheel"], [0.2] * 4)
    with pytest.raises(metrics.WindowError, match="no slip samples"):
        metrics.slip_stats(t, s, metrics.Window(9.0, 10.0))


# The Table 3 figures of the two committed sample bags (bags/samples/, real simulator
# runs), as `slipctl bag summary --x-from 1.0 --x-to 2.4` computed them before the bag
# tools learnt other rovers' bags: the same numbers, to the last bit.
# Golden figures of the shipped sample bags.  Since the one stamp conversion
# (slipctl.core.stamps: a bag stamp in seconds is ns * 1e-9, as the live nodes read it,
# where it was sec + 1e-9 * nanosec) some figures moved in their last bit: M1 work
# ...914 -> ...917 J, M3 work ...711 -> ...715 J (relative 2e-16).  Since /clock and the
# mux's "answers" label go through it too (issue 27), the figures that read receive
# times through /clock moved in their last bit again: M1 sim work ...526 -> ...52601 J,
# M1 spread 0.039433844585640206 -> ...6402, M3 spread ...71625 -> ...716249, M3 wheel 2
# ...06238 -> ...0624 (one ulp each, relative <= 2e-16).
GOLDEN = {
    "M1": {"effective_work_J": 124.61095910131917, "traverse_time_s": 7.77532519837742,
           "mean_speed_mps": 0.18005677759846705, "sim_effective_work_J": 124.61073151552601,
           "spread_mean": 0.0394338445856402,
           "mean_per_wheel": [0.08972645839269074, 0.09020130607548021,
                              0.09616940073363427, 0.09564530623244381]},
    "M3": {"effective_work_J": 122.84676378310715, "traverse_time_s": 7.069851385671039,
           "mean_speed_mps": 0.19802396452596976, "sim_effective_work_J": 122.84012095815112,
           "spread_mean": 0.009814834987716249,
           "mean_per_wheel": [0.08927144452810992, 0.0896214055990624,
                              0.08496305518138356, 0.08456103981898754]},
}


@pytest.mark.parametrize("method", sorted(GOLDEN))
def test_our_sample_bags_give_the_same_table3_figures(method: str) -> None:
    from slipctl.bag.analysis.inspect import summary
    from slipctl.paths import share_candidates

    bag = share_candidates()[0] / "bags" / "samples" / f"bumped_{method}_short.mcap"
    if not bag.is_file():
        pytest.skip("sample bags not in this checkout")
    before = bag.read_bytes()
    with BagReader(bag) as r:
        d = summary(r, 1.0, 2.4)
    g = GOLDEN[method]
    for key in ("effective_work_J", "traverse_time_s", "mean_speed_mps",
                "sim_effective_work_J"):
        assert d[key] == g[key], key
    assert d["slip"]["spread_mean"] == g["spread_mean"]
    assert list(d["slip"]["mean_per_wheel"].values()) == g["mean_per_wheel"]
    # the path along the track is a little longer than the 1.4 m of x (lateral wander)
    assert d["distance_m"] == pytest.approx(1.4, abs=0.01)
    assert 1.4 <= d["path_length_m"] < 1.4 * 1.001
    assert bag.read_bytes() == before
