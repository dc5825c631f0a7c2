"""The bag tools on a rover we did not make (bags written by rosbags, test/foreign.py).

Other joint names on /wheel_states, motor RPM through a 25:1 gear at ~50 Hz, no
efforts, motion capture PoseStamped at ~170 Hz with glitches and a clock 0.137 s
ahead, one closed loop, the rover's URDF (other wheel positions than ours) on
/robot_description.  The constructed slips are recovered within 0.01 and the loop
length within 1 %; a bag with odometry and no encoders gets a clear statement of
what can and cannot be computed.  No input file changes.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from slipctl.cli.main import main
from test import foreign
from test.support.figures import lines, record_saved, the_figure

RPM = ["--wheel-speed-unit", "rpm", "--gear-ratio", str(foreign.GEAR)]


def _digest(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in folder.iterdir()}


@pytest.fixture(scope="module")
def mocap_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("foreign") / "scout_run"
    foreign.write_foreign_bag(d)
    return d


@pytest.fixture(scope="module")
def odom_only(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("foreign") / "odom_run"
    foreign.write_foreign_bag(d, robot_description=False, encoders=False, odometry=True)
    return d


def _json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict:
    code = main(["bag", *argv, "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    return json.loads(out)  # type: ignore[no-any-return]


def test_bag_slip_recovers_the_constructed_slips(
        mocap_bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    saved = record_saved(monkeypatch)
    before = _digest(mocap_bag)
    d = _json(capsys, "slip", str(mocap_bag), *RPM, "--plot", str(tmp_path))
    assert d["description"]["source"] == "/robot_description in the bag"
    assert d["joint_states_topic"] == "/wheel_states" and d["motion_topic"] == "/mocap/pose"
    assert list(d["wheels"]) == list(foreign.WHEELS)
    for (joint, s), truth in zip(d["wheels"].items(), foreign.SLIPS, strict=True):
        assert s["median"] == pytest.approx(truth, abs=0.01), joint
        assert s["p05"] < truth < s["p95"] and s["q25"] <= s["median"] <= s["q75"]
    c = d["clock_offset"]
    assert c["source"] == "estimated" and c["value_s"] == pytest.approx(foreign.OFFSET,
                                                                      abs=2e-3)
    # 3 single outliers, a burst of 4, one persistent jump (test/foreign.py)
    assert (d["glitches"]["rejected_samples"], d["glitches"]["jumps"]) == (7, 1)
    # at rest 2 s at both ends (plus the first and last moments of the ramps); and an
    # encoder sample that falls between the two pose samples of the split (a 5.9 ms
    # interval against 20 ms between encoder samples: a matter of the offset's last
    # tenth of a millisecond) is a motion gap of that one sample, at the jump
    assert {e["reason"] for e in d["excluded"]} <= {"standstill", "motion gap"}
    assert d["excluded_seconds"].get("motion gap", 0.0) < 0.03
    for e in d["excluded"]:
        if e["reason"] == "motion gap":
            assert e["t_from_s"] == pytest.approx(d["glitches"]["jump_times_s"][0] - c["value_s"],
                                                  abs=0.03)
    assert 4.0 < d["excluded_seconds"]["standstill"] < 5.5
    assert Path(d["plot"]).name == "scout_run_slip.png"
    # the plot: each wheel's kept slip at its constructed value, blank (NaN) where a
    # window is excluded (at rest at the start), the standstill windows shaded
    ax_slip = the_figure(saved, d["plot"]).axes[0]
    drawn = lines(ax_slip)
    for joint, truth in zip(foreign.WHEELS, foreign.SLIPS, strict=True):
        assert float(np.nanmedian(drawn[joint][:, 1])) == pytest.approx(truth, abs=0.01)
        assert np.isnan(drawn[joint][0, 1])
    assert "standstill" in [a.get_label() for a in ax_slip.patches]
    assert _digest(mocap_bag) == before


def test_bag_summary_path_length_work_said_absent_slip_estimated(
        mocap_bag: Path, capsys: pytest.CaptureFixture[str]) -> None:
    d = _json(capsys, "summary", str(mocap_bag), *RPM)
    # one loop of the ellipse, through glitches and a persistent 0.4 m jump
    assert d["path_length_m"] == pytest.approx(foreign.ellipse_perimeter(), rel=0.01)
    assert d["distance_along"] == "path" and d["distance_m"] == d["path_length_m"]
    assert d["effective_work_J"] is None
    assert any("effective work not computed" in n and "no efforts" in n for n in d["notes"])
    est = d["slip"]
    assert est["estimated"] is True
    for v, truth in zip(est["median_per_wheel"].values(), foreign.SLIPS, strict=True):
        assert v == pytest.approx(truth, abs=0.01)
    assert main(["bag", "summary", str(mocap_bag), *RPM]) == 0
    text = capsys.readouterr().out
    assert "effective work:      not computed (no wheel efforts recorded)" in text
    assert "path length:" in text


def test_descriptions_from_files_and_a_wrong_one(
        mocap_bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    urdf = tmp_path / "scout.urdf"
    urdf.write_text(foreign.urdf_text())
    a = _json(capsys, "slip", str(mocap_bag), *RPM, "--description", str(urdf))
    assert a["description"]["source"] == f"URDF {urdf}"
    yml = tmp_path / "scout.yaml"
    yml.write_text(yaml.safe_dump({"rover_description": {
        "name": "scout", "wheel_radius": foreign.RADIUS,
        "wheels": [{"joint": j, "position": [float(v) for v in p]}
                   for j, p in zip(foreign.WHEELS, foreign.POSITIONS, strict=True)]}}))
    b = _json(capsys, "slip", str(mocap_bag), *RPM, "--description", str(yml))
    for w in foreign.WHEELS:
        assert a["wheels"][w]["median"] == pytest.approx(b["wheels"][w]["median"], abs=1e-12)
    # our rover's description does not fit: said, exit 2, no traceback
    assert main(["bag", "slip", str(mocap_bag), *RPM, "--description", "eldorado2"]) == 2
    err = capsys.readouterr().err
    assert "has none of the wheel joints wheel_1_joint" in err and "fl_wheel" in err
    assert "Traceback" not in err and err.count("\n") == 1


def test_odometry_without_encoders_says_what_can_be_computed(
        odom_only: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    saved = record_saved(monkeypatch)
    before = _digest(odom_only)
    assert main(["bag", "slip", str(odom_only)]) == 2
    err = capsys.readouterr().err
    assert "cannot estimate slip" in err
    assert "can compute: the track, path length and speed" in err
    assert "cannot compute: slip (needs wheel speeds" in err
    assert "effective work (needs wheel efforts)" in err
    d = _json(capsys, "summary", str(odom_only))
    assert d["motion_topic"] == "/odom" and d["joint_states_topic"] is None
    # 20 Hz polyline on the ellipse: chord error ~ (ds kappa)^2 / 24 < 1e-4
    assert d["path_length_m"] == pytest.approx(foreign.ellipse_perimeter(), rel=1e-3)
    assert d["effective_work_J"] is None and d["slip"] is None
    assert any("no wheel joint states" in n for n in d["notes"])
    # the same from TwistStamped alone: the integral of the speed
    t = _json(capsys, "summary", str(odom_only), "--motion", "/body_twist")
    assert t["path_length_m"] == pytest.approx(foreign.ellipse_perimeter(), rel=1e-3)
    out = tmp_path / "p.png"
    assert main(["bag", "plot", str(odom_only), "--over", "s", "--out", str(out)]) == 0
    assert capsys.readouterr().out.strip() == f"written: {out}"
    # over the path: the speed from 0 to the loop's length (as path_length_m), the
    # panels the bag has no data for saying so
    a_slip, a_eff, a_vel = the_figure(saved, out).axes
    assert a_slip.texts[0].get_text() == "no slip topic, no estimate"
    assert a_eff.texts[0].get_text() == "no wheel efforts recorded"
    assert a_vel.get_xlabel() == "distance along the path [m]"
    v = lines(a_vel)["v (/odom)"]
    assert v[0, 0] == 0.0 and np.all(np.diff(v[:, 0]) >= 0.0)
    assert v[-1, 0] == pytest.approx(foreign.ellipse_perimeter(), rel=1e-3)
    # the constructed speed: at rest at both ends, cruising at 0.3 (1 +- 0.25) m/s
    assert abs(v[0, 1]) < 0.01 and abs(v[-1, 1]) < 0.01
    assert 0.3 < v[:, 1].max() < 0.3 * 1.25 + 0.01
    assert main(["bag", "summary", str(odom_only), "--motion", "/nope"]) == 2
    assert "--motion /nope: no such topic (motion topics: /body_twist, /mocap/pose, /odom)" in \
        capsys.readouterr().err
    assert _digest(odom_only) == before


def test_split_joint_states_with_other_names_give_the_closed_form_work(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A driver publishing the left and the right wheels in separate JointState
    messages, on /drive/joint_states, with a YAML description naming its joints."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from slipctl.bag.container.writer import BagWriter

    names = (("left_wheel", 0.5, 2.0), ("right_wheel", 0.7, 3.0))  # joint, omega, tau
    bag = tmp_path / "split.mcap"
    with BagWriter(bag) as w:
        w.add_topic("/drive/joint_states", "sensor_msgs/msg/JointState")
        for i in range(501):  # 10 s at 50 Hz, the two halves 1 ms apart
            for k, (jn, om, tau) in enumerate(names):
                t = i * 0.02 + k * 0.001
                m = JointState(name=[jn], position=[om * t], velocity=[om], effort=[tau])
                m.header.stamp.sec, m.header.stamp.nanosec = int(t), round((t % 1) * 1e9)
                w.write("/drive/joint_states", serialize_message(m), round(t * 1e9) + 1)
    yml = tmp_path / "cart.yaml"
    yml.write_text(yaml.safe_dump({"rover_description": {
        "name": "cart", "wheel_radius": 0.1,
        "wheels": [{"joint": "left_wheel", "position": [0.0, 0.2, 0.0]},
                   {"joint": "right_wheel", "position": [0.0, -0.2, 0.0]}]}}))
    d = _json(capsys, "summary", str(bag), "--description", str(yml))
    assert d["joint_states_topic"] == "/drive/joint_states"
    # constant omega and tau, each wheel's samples carried over the other's times:
    # work = (0.5 * 2 + 0.7 * 3) W over t = 0 .. 10.001 s (first left, last right sample)
    assert d["effective_work_J"] == pytest.approx(3.1 * 10.001, rel=1e-9)
    assert d["work_per_wheel_J"]["left_wheel"] == pytest.approx(1.0 * 10.001, rel=1e-9)
    assert "path_length_m" not in d and d["slip"] is None
    assert any("no motion topic" in n for n in d["notes"])
