"""The soil study's pieces (slipctl.experiments.studies.soil_id) without a simulator run."""

from __future__ import annotations

from pathlib import Path

import pytest

from slipctl.core.rover.rover_file import default_rover, load_rover_file
from slipctl.experiments.studies.soil_id import (
    CASES,
    converged_at,
    table,
    truth_rover_file,
    truth_soil,
)


def test_the_truth_is_not_a_preset_and_reaches_the_simulator_through_a_rover_file(
        tmp_path: Path) -> None:
    prior = default_rover().soil
    truth = truth_soil(prior, CASES["slope"])
    # phi x 0.9, K x 1.4, k_c and k_phi x 1.3, c 1200 Pa
    assert truth.phi == pytest.approx(prior.phi * 0.9)
    assert pytest.approx(prior.K * 1.4) == truth.K
    assert truth.k_c / truth.k_phi == pytest.approx(prior.k_c / prior.k_phi)
    assert truth.c == 1200.0
    rover = load_rover_file(truth_rover_file(tmp_path, truth))
    assert rover.soil.phi == pytest.approx(truth.phi)
    assert pytest.approx(truth.K) == rover.soil.K
    assert rover.soil.k_phi == pytest.approx(truth.k_phi)
    assert rover.wheel == default_rover().wheel


def _row(d: float, phi_err: float, ok: bool = True) -> dict[str, object]:
    p = {"identified": ok, "error_relative": phi_err, "value": 1.0, "std": 0.1, "true": 1.0}
    return {"distance": d, "phi": p, "K": dict(p, error_relative=0.0)}


def test_converged_at_is_the_first_distance_from_which_every_later_fit_meets_the_goals(
        ) -> None:
    rows = [_row(0.5, 0.2), _row(1.0, 0.01), _row(1.5, 0.08), _row(2.0, 0.02),
            _row(2.5, -0.03)]
    # 1.0 m meets the 5 % goal but 1.5 m does not again: from 2.0 m on every one does
    assert converged_at(rows) == 2.0
    assert converged_at([_row(0.5, 0.0, ok=False)]) is None


def test_converged_since_reads_one_segment_by_its_distance_since_the_change() -> None:
    from slipctl.experiments.studies.soil_live import converged_since

    rows = [dict(_row(d, e), segment=seg, since_change=s)
            for d, e, seg, s in ((1.0, 0.0, 0, 1.0), (2.0, 0.2, 1, 0.5),
                                 (2.5, 0.01, 1, 1.0), (3.0, 0.02, 1, 1.5))]
    # segment 1: 0.5 m misses the 5 % goal, from 1.0 m since the change every row meets it
    assert converged_since(rows, 1, {"phi": 0.05, "K": 0.05}) == 1.0
    # segment 0 alone: its one row meets it; a tighter goal than 0 %: never
    assert converged_since(rows, 0, {"phi": 0.05, "K": 0.05}) == 1.0
    assert converged_since(rows, 1, {"phi": 0.0, "K": 0.05}) is None


def test_table_names_unidentified_parameters() -> None:
    p = {"value": 0.6, "std": 0.15, "identified": False, "true": 0.7,
         "error_relative": -0.1, "reason": "r"}
    res = [{"case": "flat", "terrain": "flat", "distance_m": 3.0, "distinct_slips": 1,
            "converged_at_m": None,
            "final": {"torque_rms_relative": 0.3, "message": "no parameter identified",
                      **{n: p for n in ("phi", "K", "c", "k")}}}]
    text = table(res, 0.03)
    assert text.count("not identified") == 4
    assert "3 % effort noise" in text


def test_the_rough_soil_change_is_the_rough_terrain_on_the_flat_case_soil() -> None:
    rough, after, flat = CASES["rough"], CASES["rough_b"], CASES["flat"]
    # the same drive as rough (terrain, ratio, end), the soil of flat (and of slope_b)
    assert (after.terrain, after.ratio, after.x_end) == (rough.terrain, rough.ratio,
                                                         rough.x_end)
    assert (after.phi, after.K, after.k, after.c) == (flat.phi, flat.K, flat.k, flat.c)


def test_rough_change_table_reports_each_seed_with_the_errors_of_the_new_soil() -> None:
    from slipctl.experiments.studies.soil_live import rough_change_table

    def row(since: float, err: float | None, status: str) -> dict[str, object]:
        p = {"identified": err is not None, "error_relative": err}
        return {"since_change": since, "status": status, "torque_rms_relative": 0.034,
                **{n: p for n in ("phi", "K", "c")}}

    d = {"noise": 0.03, "window_distance": 3.0, "at_m": 3.0, "runs": [
        {"seed": 1, "change_at_m": 5.01, "seen_after_m": [0.17], "false_changes": [],
         "converged_after_m": None, "first_identified": row(4.23, -0.071, "identified"),
         "at": row(3.41, None, "not identifiable yet")}]}
    text = rough_change_table(d)
    line = text.splitlines()[-1]
    # seed 1: change at 5.01 m, seen 0.17 m after, never converged (phi, K; no
    # all_goals_after_m given: never with the torque either), identified again
    # 4.23 m after with phi -7.1 %, then at 3.41 m after the change nothing identified
    assert line.startswith("| 1 | 5.01 m | 0.17 m | - | never | never | 4.23 m | -7.1 % |")
    assert "3.41 m (not identifiable yet) | not identified" in line
    assert "3.4 %" in line


def test_a_study_report_is_written_as_table_and_json(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]
                                                     ) -> None:
    """`experiment soil --live`'s report: STEM.md holds the table then the tail, STEM.json
    the figures; the table and the files written are printed, or only the JSON with
    --json."""
    import argparse
    import json

    from slipctl.cli.soil import _written

    stem = tmp_path / "soil_live"
    png = tmp_path / "soil_live.png"
    assert _written(argparse.Namespace(json=False), stem, {"phi": 0.5}, "| t |",
                    "\n\n![p](soil_live.png)", png) == 0
    assert (tmp_path / "soil_live.md").read_text() == "| t |\n\n![p](soil_live.png)\n"
    assert json.loads((tmp_path / "soil_live.json").read_text()) == {"phi": 0.5}
    out = capsys.readouterr().out
    assert out.splitlines() == ["| t |", f"written: {stem}.md, {png}, {stem}.json"]
    assert _written(argparse.Namespace(json=True), stem, {"phi": 0.5}, "| t |") == 0
    assert json.loads(capsys.readouterr().out) == {"phi": 0.5}


def test_patch_rows_count_the_change_from_the_first_wheel_on_the_new_soil() -> None:
    from slipctl.experiments.studies.soil_live import converged_all, patch_rows

    def row(d: float, phi: float | None, tq: float) -> dict[str, object]:
        p = {"identified": phi is not None, "value": phi, "true": 1.0,
             "error_relative": None if phi is None else phi - 1.0}
        return {"distance": d, "since_change": d, "segment": 0, "torque_rms_relative": tq,
                "status": "identified" if phi is not None else "not identifiable yet",
                "phi": dict(p), "K": dict(p)}

    # stamps 0..10 s at 1 m/s: the first wheel on the new soil at 4.5 s -> 4.5 m driven
    trace = [(float(t), float(t)) for t in range(11)]
    rows = [row(4.0, 1.0, 0.03), row(5.0, None, 0.3), row(6.0, 2.1, 0.03),
            row(7.0, 2.0, 0.06), row(8.0, 2.0, 0.03), row(9.0, 2.05, 0.03)]
    rows, d1, d2 = patch_rows(rows, trace, (4.5, 5.0), {"phi": 2.0, "K": 2.0})
    assert (d1, d2) == (4.5, 5.0)
    assert [r["segment"] for r in rows] == [0, 1, 1, 1, 1, 1]
    assert rows[2]["since_change"] == 1.5
    # errors against the new soil (true 2.0): 2.1 -> +5 %, just outside phi's 5 % goal
    assert rows[2]["phi"]["error_relative"] == pytest.approx(0.05)
    # phi, K and the torque (under 5 %) within the goals from 8.0 m: 3.5 m after; the
    # 7.0 m row misses only the torque goal (6 %)
    goals = {"phi": 0.05, "K": 0.15, "torque": 0.05}
    assert converged_all(rows, goals) == pytest.approx(3.5)


def test_the_reversed_rough_change_swaps_the_two_soils_on_the_same_drive() -> None:
    from slipctl.experiments.studies.soil_id import patch_overrides

    fwd, rev = CASES["rough_patch"], CASES["rough_patch_rev"]
    rough, after = CASES["rough"], CASES["rough_b"]
    # the same drive (terrain, ratio, end, boundary), rough_b's soil first, rough's after
    assert (rev.terrain, rev.ratio, rev.x_end, rev.patch_x) == (fwd.terrain, fwd.ratio,
                                                                fwd.x_end, fwd.patch_x)
    assert (rev.phi, rev.K, rev.k, rev.c) == (after.phi, after.K, after.k, after.c)
    assert rev.patch == "rough"
    prior = default_rover().soil
    over = dict(patch_overrides(rev, prior))
    patches = __import__("yaml").safe_load(over["sim_bridge.soil_patches"])
    # one region from x = 5 m with rough's true soil: phi x 0.9 of the prior, c 1200 Pa
    assert patches[0]["x_from"] == 5.0
    assert patches[0]["soil"]["phi"] == pytest.approx(prior.phi * rough.phi)
    assert patches[0]["soil"]["c"] == rough.c


def test_the_third_soil_change_starts_on_rough_and_its_fresh_case_is_the_same_ground(
        ) -> None:
    c, patch = CASES["rough_c"], CASES["rough_patch_c"]
    rough = CASES["rough"]
    # the fresh check drives the first 5 m of the change's ground on the third soil
    assert (c.terrain, c.ratio) == (patch.terrain, patch.ratio)
    assert c.x_end == patch.patch_x == 5.0
    assert (patch.phi, patch.K, patch.k, patch.c) == (rough.phi, rough.K, rough.k, rough.c)
    assert patch.patch == "rough_c"


def test_the_fresh_drive_converges_from_its_start_as_a_change_from_the_change() -> None:
    from slipctl.experiments.studies.soil_live import converged_all

    def row(d: float, err: float, tq: float) -> dict[str, object]:
        p = {"identified": True, "error_relative": err}
        return {"segment": 0, "since_change": d, "status": "identified",
                "torque_rms_relative": tq, "phi": p, "K": dict(p, error_relative=0.0)}

    rows = [row(1.0, 0.08, 0.03), row(1.5, 0.02, 0.06), row(2.0, 0.02, 0.03)]
    # 1.0 m misses phi's 5 %, 1.5 m the torque's 5 %: from 2.0 m every goal is met
    assert converged_all(rows, {"phi": 0.05, "K": 0.15, "torque": 0.05}, 0) == 2.0
    assert converged_all(rows, {"phi": 0.05, "K": 0.15, "torque": 0.05}) is None


def test_fresh_table_lists_each_seed_and_estimate() -> None:
    from slipctl.experiments.studies.soil_live import fresh_table

    p = {"identified": True, "error_relative": -0.011}
    rows = [{"distance": 1.92, "status": "identified", "torque_rms_relative": 0.031,
             "phi": p, "K": dict(p, error_relative=0.008)}]
    d = {"case": "rough_c", "noise": 0.03, "window_distance": 3.0, "period_s": 2.5,
         "runs": [{"seed": 1, "rows": rows, "identified_from_m": 1.92,
                   "converged_at_m": 1.92, "all_goals_at_m": None}]}
    text = fresh_table(d)
    # phi -1.1 %, K +0.8 %, torque 3.1 % at 1.92 m; with the torque never (None given)
    assert "| 1 | 1.92 | identified | -1.1 % | +0.8 % | 3.1 % |" in text
    assert "within the goals from 1.92 m; phi, K and torque from never" in text


def test_the_rough_change_plot_is_written(tmp_path: Path) -> None:
    # two estimates a side of a change at 1.0 m: the figure is laid out, written and
    # closed by the studies' one ending (soil_id.saved_figure)
    import matplotlib.pyplot as plt

    from slipctl.experiments.studies.soil_live import rough_change_plot

    def row(dist: float, seg: int, ok: bool) -> dict[str, object]:
        true_phi, true_k = (0.5, 0.02) if seg == 0 else (0.6, 0.03)
        return {"distance": dist, "segment": seg, "status": "identified" if ok else "low",
                "torque_rms_relative": 0.03 if ok else None,
                "phi": {"value": true_phi * 1.02, "identified": ok, "true": true_phi},
                "K": {"value": true_k, "identified": ok, "true": true_k}}

    d = {"runs": [{"seed": 1, "change_at_m": 1.0,
                   "rows": [row(0.5, 0, True), row(0.9, 0, True), row(1.5, 1, False),
                            row(2.0, 1, True)]}]}
    png = rough_change_plot(d, tmp_path / "sub" / "change.png")
    assert png == tmp_path / "sub" / "change.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert plt.get_fignums() == []                     # closed, none left open
