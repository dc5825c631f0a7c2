"""``slipctl bag soil``: bad inputs, the report and --write-soil on synthetic bags; one slow
end-to-end run on a short simulated recording."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from slipctl.cli.main import main
from slipctl.core.rover.params import soil_from_mapping
from slipctl.paths import config_dir
from test.support.synthetic import SynthRun, write_bag


@dataclass(frozen=True)
class NoEffortRun(SynthRun):
    """The synthetic run with JointState messages that carry no effort."""

    def message(self, topic: str, t: float) -> Any:
        m = super().message(topic, t)
        if topic == "/joint_states":
            m.effort = []
        return m


@pytest.fixture(scope="module")
def steady_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    # every wheel at 0.6 rad/s under a body at 0.05 m/s: one slip, 1 - 0.05/(0.097*0.6)
    p = tmp_path_factory.mktemp("soil") / "steady.mcap"
    write_bag(str(p), duration=3.0, run=SynthRun(omega=(0.6,) * 4, tau0=(1.0,) * 4, k=0.0))
    return p


def test_a_bag_without_efforts_exits_2_with_one_line(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    bag = tmp_path / "no_effort.mcap"
    write_bag(str(bag), duration=1.0, run=NoEffortRun())
    assert main(["bag", "soil", str(bag)]) == 2
    out, err = capsys.readouterr()
    assert out == ""                        # no soil printed
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "no wheel efforts" in lines[0] and str(bag) in lines[0]


def test_steady_drive_reports_low_confidence_and_writes_the_prior(
        steady_bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out_file = tmp_path / "my_soils.yaml"
    code = main(["bag", "soil", str(steady_bag), "--json",
                 "--write-soil", str(out_file), "steady_test"])
    d = json.loads(capsys.readouterr().out)
    assert code == 0
    params = d["parameters"]
    for name in ("phi", "K", "n0", "k_c", "k_phi", "c", "c1", "c2", "c3"):
        assert set(params[name]) >= {"value", "std", "identified"}
        assert params[name]["identified"] is False
    assert "distinct slip" in params["phi"]["reason"]
    assert d["torque_rms_relative"] is not None and d["torque_rms_relative"] > 0.0
    doc = yaml.safe_load(out_file.read_text())
    soil = soil_from_mapping("steady_test", doc["soils"]["steady_test"])
    # nothing identified: the written soil is the prior (the rover file's)
    assert soil.phi == pytest.approx(params["phi"]["value"])
    assert doc["soils"]["steady_test"]["status"].startswith("assumption")


def test_write_soil_refuses_the_shipped_soils_file(steady_bag: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    shipped = config_dir() / "soils.yaml"
    before = shipped.read_text()
    assert main(["bag", "soil", str(steady_bag), "--write-soil", str(shipped), "x"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "shipped" in err[0]
    assert shipped.read_text() == before


def test_a_urdf_is_not_enough(steady_bag: Path, capsys: pytest.CaptureFixture[str]) -> None:
    urdf = config_dir() / "rovers" / "eldorado2.urdf"
    assert main(["bag", "soil", str(steady_bag), "--rover", str(urdf)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "needs a rover file" in err[0]


def test_an_unknown_terrain_map_is_one_line_and_exit_2(
        steady_bag: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bag", "soil", str(steady_bag), "--terrain", "no_such_terrain"]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "no_such_terrain" in lines[0] and "random_rough" in lines[0]


def test_a_terrain_map_leaves_a_drive_on_one_plane_as_it_was(
        steady_bag: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # the map enters only the 3D balance of rough ground: on the steady synthetic drive
    # (one plane) the report is the same with and without it
    assert main(["bag", "soil", str(steady_bag), "--json"]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert main(["bag", "soil", str(steady_bag), "--json", "--terrain", "flat"]) == 0
    mapped = json.loads(capsys.readouterr().out)
    assert mapped["parameters"] == plain["parameters"]
    assert mapped["torque_rms_relative"] == plain["torque_rms_relative"]


@pytest.mark.slow
def test_end_to_end_on_a_short_simulated_climb(tmp_path: Path,
                                               capfd: pytest.CaptureFixture[str]) -> None:
    from dataclasses import replace

    from slipctl.core.rover.rover_file import default_rover
    from slipctl.experiments.studies.soil_id import CASES, record, truth_soil

    case = replace(CASES["slope"], x_end=2.6)
    truth = truth_soil(default_rover().soil, case)
    bag = tmp_path / "climb.mcap"
    record(case, truth, bag)         # capfd: pybullet needs a real fd
    capfd.readouterr()
    assert main(["bag", "soil", str(bag), "--json"]) == 0
    d = json.loads(capfd.readouterr().out)
    phi = d["parameters"]["phi"]
    # the climb at front/rear slips ~0.45/0.1 after the flat run-up: >= 3 slips; the
    # model is the simulator's own, so the torque fits to the slip estimate's error
    assert d["excitation"]["distinct_slips"] >= 3
    assert d["torque_rms_relative"] < 0.05
    assert phi["identified"], phi["reason"]
    assert abs(phi["value"] - truth.phi) / truth.phi < 0.05
    # the studies read a bag by bag soil's own pipeline (read_bag): the same phi, noise 0
    from slipctl.experiments.studies.soil_id import identify_bag

    _, ident = identify_bag(bag, noise=0.0)
    assert ident.fit.parameters["phi"].value == pytest.approx(phi["value"], rel=1e-9)
    # live agrees with offline on the same bag: the soil_estimator's logic over the
    # bag's messages (its own slip filter, every instant, the loads of axle slips within
    # 0.002 shared) ends within 2 combined std of bag soil's phi (no effort noise here)
    from slipctl.core.soil.live import LiveSettings
    from slipctl.experiments.studies.soil_live import Segment, replay

    rows = replay([Segment(bag, {"phi": truth.phi, "K": truth.K})], default_rover(),
                  LiveSettings(), noise=0.0, period=1e3)
    live = rows[-1]["phi"]
    assert live["identified"], rows[-1]["message"]
    assert abs(live["value"] - phi["value"]) < 2.0 * np.hypot(live["std"], phi["std"])


def test_the_live_replay_calls_back_at_each_slip_estimate(steady_bag: Path) -> None:
    from slipctl.core.rover.driven import DrivenRover
    from slipctl.core.rover.rover_file import default_rover
    from slipctl.core.soil.live import LiveSettings
    from slipctl.experiments.studies.soil_live import Segment, replay

    seen: list[tuple[float, float, np.ndarray]] = []

    def each(odom: Any, est: Any, tracker: Any) -> None:
        seen.append((odom.stamp, tracker.distance, np.asarray(est.slip, float).copy()))

    rover = default_rover()
    rows = replay([Segment(steady_bag, {"phi": rover.soil.phi, "K": rover.soil.K})], rover,
                  LiveSettings(), noise=0.0, period=1e3, each=each)
    # one call per slip estimate the tracker took: at least one per instant it held
    assert len(seen) >= rows[-1]["instants"] > 0
    stamps = np.array([t for t, _, _ in seen])
    distance = np.array([d for _, d, _ in seen])
    assert np.all(np.diff(stamps) > 0.0) and np.all(np.diff(distance) >= 0.0)
    # 0.05 m/s over the 3 s bag, less the slip filter's start: at most 0.15 m
    assert 0.05 < distance[-1] <= 0.15 + 1e-6
    # every wheel at 0.6 rad/s under 0.05 m/s: slip 1 - 0.05 / (0.6 r_s)
    expected = 1.0 - 0.05 / (0.6 * DrivenRover.from_model(rover).r_s)
    assert np.allclose(seen[-1][2], expected, atol=0.01)


def test_motor_currents_enter_through_the_torque_constant_and_gear_ratio(
        steady_bag: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from slipctl.bag.analysis.signals import Run, Series
    from slipctl.bag.analysis.soil_id import effort_factor, scaled_efforts

    # wheel torque = current x K_t x gear ratio: 2 A at 0.05 N*m/A through 20:1 is 2 N*m
    assert effort_factor("A", 0.05, 20.0) * 2.0 == pytest.approx(2.0)
    assert effort_factor("N*m", None, 20.0) == 1.0
    run = Run(path="x", time_source="header", wheel_joints=("a", "b", "c", "d"),
              effort=Series(np.zeros(2), np.ones((2, 4))))
    assert scaled_efforts(run, 3.0).effort.v.tolist() == [[3.0] * 4] * 2
    # a current without its constant: one line, exit 2, no soil printed
    assert main(["bag", "soil", str(steady_bag), "--effort-unit", "A"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.strip().splitlines()) == 1 and "--torque-constant" in err
    # 1 N*m/A at 1:1: the same report as the torques themselves
    assert main(["bag", "soil", str(steady_bag), "--json"]) == 0
    as_torque = json.loads(capsys.readouterr().out)
    assert main(["bag", "soil", str(steady_bag), "--json", "--effort-unit", "A",
                 "--torque-constant", "1.0"]) == 0
    as_current = json.loads(capsys.readouterr().out)
    assert as_current["parameters"] == as_torque["parameters"]


def test_instants_with_the_suspension_turning_are_left_out_and_counted(
        steady_bag: Path) -> None:
    from slipctl.bag.analysis.signals import BagInputs, load_run
    from slipctl.bag.analysis.soil_id import motion_attitude, soil_inputs, suspension_motion
    from slipctl.bag.container.reader import BagReader
    from slipctl.core.offline.wheel_slip import SlipSettings
    from slipctl.core.rover.rover_file import default_rover
    from slipctl.core.soil.tracking import MAX_SUSPENSION_RATE

    rover = default_rover()
    with BagReader(steady_bag) as r:
        run = load_run(r, BagInputs())
        att = motion_attitude(r, run)
        motion = suspension_motion(r, run, rover)
    base = soil_inputs(run, rover, SlipSettings(), att)
    t = base.slip.t + base.slip.clock_offset
    # the synthetic rockers stand still: nothing is left out for them
    assert motion is not None and float(max(motion[2])) < 1e-9
    same = soil_inputs(run, rover, SlipSettings(), att, suspension=motion)
    assert same.drive.kept.sum() == base.drive.kept.sum()
    # a rocker turning at twice the limit over the second half of the run: its instants
    # go, every wheel's, and the notes count them
    mid = 0.5 * (t[0] + t[-1])
    fast = (motion[0], motion[1], (motion[0] > mid) * 2.0 * MAX_SUSPENSION_RATE)
    cut = soil_inputs(run, rover, SlipSettings(), att, suspension=fast)
    gone = int(base.drive.kept.sum() - cut.drive.kept.sum())
    assert gone == int((base.drive.kept & (t > mid)[:, None]).sum()) and gone > 0
    assert any(f"{gone} wheel samples left out while a suspension joint" in n
               for n in cut.notes)


@pytest.mark.slow
def test_live_agrees_with_bag_soil_on_rough_ground(tmp_path: Path,
                                                  capfd: pytest.CaptureFixture[str]) -> None:
    """The soil_estimator's logic over a rough-ground bag's messages takes bag soil's
    inputs: the chain's slips from the local line over every joint sample and the
    odometry's twist as received, the pitch-rate rule by the central difference.  On
    the same bag with no effort noise both fit the same samples, so the live whole-run
    estimate is bag soil's: the same wheel samples kept, the slips equal but for the
    stamps (the live ones at the odometry's, bag soil's at the joint states', within
    about 1 us of each other in the simulator: 1e-4 of a 10 ms step, whose slip changes
    by under 0.01, so under 1e-6; bound 1e-5), phi and K equal to the fit's tolerance
    (1e-4 relative)."""
    from dataclasses import replace

    from slipctl.core.rover.rover_file import default_rover
    from slipctl.experiments.studies.soil_id import CASES, record, truth_soil
    from slipctl.experiments.studies.soil_live import rough_agreement

    case = replace(CASES["rough"], x_end=3.0)
    truth = truth_soil(default_rover().soil, case)
    bag = tmp_path / "rough.mcap"
    record(case, truth, bag)         # capfd: pybullet needs a real fd
    capfd.readouterr()
    r = rough_agreement(bag, default_rover(), {"phi": truth.phi, "K": truth.K}, 0.0, 3.0,
                        period=1e9)
    assert r["matched_wheel_samples"] > 1000
    assert r["live_kept"] == r["offline_kept"] == r["matched_wheel_samples"]
    assert r["slips_rms_apart"] < 1e-5
    live, off = r["whole"], r["offline"]
    for n in ("phi", "K"):
        assert live[n]["identified"] == off[n]["identified"]
        assert live[n]["value"] == pytest.approx(off[n]["value"], rel=1e-4)
