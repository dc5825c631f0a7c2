"""Rover files (docs/rovers.md): the shipped rovers, the defaults on a plain URDF, the
joint table against the URDF and the El-Dorado II kinematics, and every refusal."""

from __future__ import annotations

import contextlib
import json
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from slipctl.cli.main import main
from slipctl.core.kinematics.chain import PRISMATIC, JointTable
from slipctl.core.offline.description_file import load_description_file
from slipctl.core.rover.rover_file import (
    RoverFileError,
    default_rover,
    load_rover_file,
)
from slipctl.core.rover.urdf_model import UrdfError
from slipctl.paths import config_dir
from test.urdf_builders import write_rover_file as write

ROVERS = config_dir() / "rovers"
SHIPPED = sorted(ROVERS.glob("*.yaml"))


def _axis_rotation(axis: np.ndarray, q: float) -> np.ndarray:
    """Rodrigues: rotation by q [rad] about the unit ``axis``."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(q) * k + (1 - np.cos(q)) * k @ k


def forward(table: JointTable, q: dict[str, float]) -> np.ndarray:
    """Wheel-joint frame origins in the base frame (w, 3) [m] for joint values ``q``."""
    frames = []
    for j in range(table.n_joints):
        motion = np.eye(4)
        v = q.get(table.names[j], 0.0)
        if table.kind[j] == PRISMATIC:
            motion[:3, 3] = v * table.axis[j]
        elif np.any(table.axis[j]):
            motion[:3, :3] = _axis_rotation(table.axis[j], v)
        p = np.eye(4) if table.parent[j] < 0 else frames[table.parent[j]]
        frames.append(p @ table.origin[j] @ motion)
    return np.array([frames[w][:3, 3] for w in table.wheels])


def check_json(path: Path, capsys: pytest.CaptureFixture[str]) -> dict:
    assert main(["rover", "check", str(path), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_three_rovers_are_shipped_and_setup_installs_them() -> None:
    assert [p.stem for p in SHIPPED] == ["eldorado2", "rocker_bogie6", "skid4"]
    setup = (config_dir().parent / "setup.py").read_text()
    assert 'glob("config/rovers/*.yaml") + glob("config/rovers/*.urdf")' in setup


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_rover_check_on_every_shipped_file(path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["rover", "check", str(path)]) == 0
    text = capsys.readouterr()
    assert "wheels" in text.out and "chain" in text.out and "warning" not in text.err
    d = check_json(path, capsys)
    for key in ("wheels", "passive_joints", "held_joints", "mass"):
        assert key in d
    for w in d["wheels"]:
        assert set(w) >= {"joint", "radius", "position", "steering_joint", "chain"}
        assert w["chain"][-1] == w["joint"]
    # the joint table's wheel centres at zero joints are the positions printed
    m = load_rover_file(path)
    np.testing.assert_allclose(forward(m.joint_table(), {}),
                               [w["position"] for w in d["wheels"]], atol=1e-12)
    assert m.joint_table().radius.tolist() == [w["radius"] for w in d["wheels"]]


def test_eldorado2_file_is_its_committed_urdf_and_its_geometry(
        capsys: pytest.CaptureFixture[str]) -> None:
    from sim_bridge.rover import sim_rover
    from test.support import eldorado_closed_form as kin

    # config/rovers/eldorado2.urdf is the source (its generator went with the rover
    # preset, issue 27): the rover file loads exactly that text, and so the simulator
    m = load_rover_file(ROVERS / "eldorado2.yaml")
    assert m.urdf_path == (ROVERS / "eldorado2.urdf").resolve()
    assert m.urdf_text == (ROVERS / "eldorado2.urdf").read_text()
    assert default_rover().urdf_text == m.urdf_text
    d = check_json(ROVERS / "eldorado2.yaml", capsys)
    # (+-l, +-d, -h) = (+-0.25, +-0.22, -0.20) m, wheels 1 FL .. 4 FR
    np.testing.assert_allclose([w["position"] for w in d["wheels"]], kin.OFFSETS,
                               atol=1e-12)
    assert [w["joint"] for w in d["wheels"]] == list(kin.WHEEL_JOINTS)
    assert [w["steering_joint"] for w in d["wheels"]] == list(kin.STEERING_JOINTS)
    assert d["passive_joints"] == list(kin.ROCKER_JOINTS) == d["differential"]
    assert d["held_joints"] == []
    assert d["mass"] == pytest.approx(kin.MASS)          # 24 + 4 + 4 + 8 = 40 kg
    # r = 92 mm (the URDF's cylinders), r_s = r + lambda_s h = 0.092 + 0.5 * 0.010
    assert d["wheel"]["r"] == pytest.approx(0.092)
    assert d["wheel"]["r_s"] == pytest.approx(0.097)
    assert d["soil"] == "lunar_regolith_sim_ishigami2007_fig7cal"
    # what the deleted preset carried beside the geometry, now in the URDF's limits:
    # wheel torque 15 N m and speed 3 rad/s, steering +-1.2 rad, rockers +-0.5 rad
    for w in kin.WHEEL_JOINTS:
        assert (m.limits[w]["effort"], m.limits[w]["velocity"]) == (15.0, 3.0)
    for j in kin.STEERING_JOINTS:
        assert (m.limits[j]["lower"], m.limits[j]["upper"]) == (-1.2, 1.2)
    for j in kin.ROCKER_JOINTS:
        assert (m.limits[j]["lower"], m.limits[j]["upper"]) == (-0.5, 0.5)
    sr = sim_rover("")
    assert (sr.t_max, sr.omega_max, sr.steering_limit) == (15.0, 3.0, 1.2)
    assert sr.wheel_links == ("wheel_1", "wheel_2", "wheel_3", "wheel_4")
    # joint table vs the closed form: rockers and steering away from zero
    # (steering does not move the centre: the wheel is h below the steering axis)
    q = (0.13, -0.07)
    angles = {"rocker_left_joint": q[0], "rocker_right_joint": q[1],
              "steering_1_joint": 0.4, "steering_3_joint": -0.9, "wheel_2_joint": 2.0}
    # closed form: wheel i hangs (x_i, 0, -h) from its rocker's pivot (0, y_i, 0), turned
    # about the pivot's y axis by its rocker angle (1 FL, 2 RL: left; 3 RR, 4 FR: right)
    want = []
    for (x, y, z), qi in zip(kin.OFFSETS, (q[0], q[0], q[1], q[1]), strict=True):
        c, s = np.cos(qi), np.sin(qi)
        want.append([c * x + s * z, y, -s * x + c * z])
    assert z == pytest.approx(-kin.H)
    np.testing.assert_allclose(forward(m.joint_table(), angles), want, atol=1e-12)


def test_shipped_urdfs_are_the_writers() -> None:
    from slipctl.core.rover.urdf_writer import SHIPPED as WRITTEN

    for name, make in WRITTEN.items():
        assert (ROVERS / name).read_text() == make(), f"regenerate config/rovers/{name}"


def test_rocker_bogie_and_skid_steer_roles(capsys: pytest.CaptureFixture[str]) -> None:
    rb = check_json(ROVERS / "rocker_bogie6.yaml", capsys)
    assert len(rb["wheels"]) == 6
    steer = {w["joint"]: w["steering_joint"] for w in rb["wheels"]}
    # four steered corners (found: vertical axes above the corner wheels), middles none
    assert steer == {"wheel_fl_joint": "steering_fl_joint", "wheel_ml_joint": None,
                     "wheel_rl_joint": "steering_rl_joint", "wheel_rr_joint": "steering_rr_joint",
                     "wheel_mr_joint": None, "wheel_fr_joint": "steering_fr_joint"}
    # rockers and bogies are passive by default (effort 0 in the URDF)
    assert sorted(rb["passive_joints"]) == ["bogie_l_joint", "bogie_r_joint",
                                            "rocker_l_joint", "rocker_r_joint"]
    by = {w["joint"]: w for w in rb["wheels"]}
    assert by["wheel_rl_joint"]["chain"] == ["rocker_l_joint", "bogie_l_joint",
                                             "steering_rl_joint", "wheel_rl_joint"]
    # urdf_writer.RockerBogie: corners (+-0.267, +-0.184), middles (0, +-0.256), z -0.17
    np.testing.assert_allclose(by["wheel_ml_joint"]["position"], [0.0, 0.256, -0.17],
                               atol=1e-12)
    np.testing.assert_allclose(by["wheel_rr_joint"]["position"], [-0.267, -0.184, -0.17],
                               atol=1e-12)
    # 6 + 2 x 0.5 + 2 x 0.35 + 4 x 0.25 + 6 x 0.35 = 10.8 kg
    assert rb["mass"] == pytest.approx(10.8)
    sk = check_json(ROVERS / "skid4.yaml", capsys)
    assert [w["steering_joint"] for w in sk["wheels"]] == [None] * 4
    assert sk["passive_joints"] == [] and sk["held_joints"] == []
    assert all(w["chain"] == [w["joint"]] for w in sk["wheels"])
    assert sk["mass"] == pytest.approx(50.0)


def test_the_bag_tools_take_the_same_file() -> None:
    desc = load_description_file(ROVERS / "rocker_bogie6.yaml")
    m = load_rover_file(ROVERS / "rocker_bogie6.yaml")
    assert desc.wheel_joints == m.wheel_joints
    assert desc.steering_joints == tuple(w.steering_joint for w in m.roles.wheels)
    np.testing.assert_allclose(desc.positions, m.positions)
    assert desc.shearing_radius == pytest.approx(0.075 + 0.5 * 0.005)   # r + lambda_s h


# --------------------------------------------------------------------- a plain URDF

def _link(name: str, shape: str = "", inertial: bool = True) -> str:
    inert = ('<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" '
             'iyz="0" izz="0.01"/></inertial>' if inertial else "")
    geom = f"<collision><geometry>{shape}</geometry></collision>" if shape else ""
    return f'<link name="{name}">{inert}{geom}</link>\n'


WHEEL = '<cylinder radius="R" length="0.05"/>'
WHEEL_RPY = '<origin rpy="1.5707963 0 0"/>'


def _joint(name: str, kind: str, parent: str, child: str, xyz: str, axis: str = "0 1 0",
           effort: str = "10") -> str:
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child '
            f'link="{child}"/><origin xyz="{xyz}"/><axis xyz="{axis}"/>'
            f'<limit lower="-1" upper="1" effort="{effort}" velocity="3"/></joint>\n')


def plain_urdf() -> str:
    """A 4-wheel rocker rover with steered front wheels, a mast and an unmassed frame."""
    parts = [_link("base_link", '<box size="0.4 0.3 0.1"/>'), _link("imu", inertial=False),
             _joint("imu_joint", "fixed", "base_link", "imu", "0 0 0.1"),
             _link("mast", '<box size="0.1 0.1 0.1"/>', inertial=False),
             _joint("mast_joint", "revolute", "base_link", "mast", "0 0 0.2", "1 0 0")]
    for s, y in (("l", "0.2"), ("r", "-0.2")):
        parts += [_link(f"rocker_{s}"),
                  _joint(f"rocker_{s}_joint", "revolute", "base_link", f"rocker_{s}",
                         f"0 {y} 0", effort="0"),
                  _link(f"steer_{s}"),
                  _joint(f"steer_{s}_joint", "revolute", f"rocker_{s}", f"steer_{s}",
                         "0.25 0 0", "0 0 1"),
                  _link(f"wheel_f{s}").replace(
                      "</link>", f"<visual>{WHEEL_RPY}<geometry>{WHEEL}</geometry></visual>"
                                 "</link>"),
                  _joint(f"wheel_f{s}_joint", "continuous", f"steer_{s}", f"wheel_f{s}",
                         "0 0 -0.15"),
                  _link(f"wheel_r{s}").replace(
                      "</link>", f"<visual>{WHEEL_RPY}<geometry>{WHEEL}</geometry></visual>"
                                 "</link>"),
                  _joint(f"wheel_r{s}_joint", "continuous", f"rocker_{s}", f"wheel_r{s}",
                         "-0.25 0 -0.15")]
    return '<robot name="plain">\n' + "".join(parts).replace('"R"', '"0.1"') + "</robot>\n"


def test_defaults_on_a_plain_urdf(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["rover", "check", str(write(tmp_path, plain_urdf())), "--json"]) == 0
    out, err = capsys.readouterr()
    d = json.loads(out)
    assert [w["joint"] for w in d["wheels"]] == ["wheel_fl_joint", "wheel_rl_joint",
                                                 "wheel_fr_joint", "wheel_rr_joint"]
    assert [w["steering_joint"] for w in d["wheels"]] == ["steer_l_joint", None,
                                                          "steer_r_joint", None]
    assert d["passive_joints"] == ["rocker_l_joint", "rocker_r_joint"]
    assert d["held_joints"] == ["mast_joint"]
    assert d["wheels"][0]["position"] == pytest.approx([0.25, 0.2, -0.15])
    assert d["wheels"][0]["radius"] == 0.1 and d["wheel"]["r"] == 0.1
    # links without <inertial> are massless (URDF spec; this test used to expect a
    # 1000 kg/m^3 solid for the mast and FRAME_MASS for the imu, with a warning each):
    # mass 0, no warning, listed in massless_links
    assert d["links"]["mast"] == {"mass": 0.0, "defaulted": False, "inertial": False}
    assert d["links"]["imu"] == {"mass": 0.0, "defaulted": False, "inertial": False}
    assert d["massless_links"] == ["imu", "mast"]
    assert "inertial" not in err
    # the 9 links of 1 kg: the URDF's own sum
    assert d["mass"] == pytest.approx(9.0)
    # mass: scales everything, inertias too
    m = load_rover_file(write(tmp_path, plain_urdf(), "  mass: 18.0\n"))
    assert m.mass == pytest.approx(18.0)
    assert m.link_masses["base_link"].inertia[0][0] == pytest.approx(0.02)
    assert m.link_masses["mast"].mass == 0.0
    # a suspension joint with an effort limit is held, and said so
    f = write(tmp_path, plain_urdf().replace('<origin xyz="0 0.2 0"/><axis xyz="0 1 0"/>'
                                             '<limit lower="-1" upper="1" effort="0"',
                                             '<origin xyz="0 0.2 0"/><axis xyz="0 1 0"/>'
                                             '<limit lower="-1" upper="1" effort="5"'))
    m = load_rover_file(f)
    assert m.roles.held_joints == ("mast_joint", "rocker_l_joint")
    assert m.warnings[-1] == ("joints between the body and the wheels held at 0: "
                              "rocker_l_joint (a suspension? name it in passive_joints)")
    # named roles override the defaults
    m = load_rover_file(write(tmp_path, plain_urdf(),
                              "  steering_joints: {wheel_fl_joint: null}\n"
                              "  held_joints: [steer_r_joint]\n"
                              "  passive_joints: [mast_joint]\n"))
    assert m.steering_joints == () and m.roles.passive_joints[0] == "mast_joint"
    assert "steer_r_joint" in m.roles.held_joints and "steer_l_joint" in m.roles.held_joints


REFUSALS = {
    "no wheels": (lambda u: u.replace('type="continuous"', 'type="revolute"'),
                  "", r"no wheels"),
    "radii differ": (lambda u: u.replace('radius="0.1"', 'radius="0.102"', 1), "",
                     r"wheel radii differ beyond 1 %: wheel_fl_joint 0.102 m"),
    "no chain to the base": (
        lambda u: u.replace('<parent link="rocker_r"/><child link="wheel_rr"/>',
                            '<parent link="island"/><child link="wheel_rr"/>')
        .replace("</robot>", '<link name="island"/></robot>'), "",
        r"wheel joint 'wheel_rr_joint' has no chain of joints to the base link 'base_link'"),
    "two parents": (
        lambda u: u.replace("</robot>", _joint("loop_joint", "revolute", "rocker_r",
                                               "steer_l", "0 0 0") + "</robot>"), "",
        r"link 'steer_l' is the child of joints 'steer_l_joint' and 'loop_joint': a closed"),
    "cycle": (lambda u: u.replace('<parent link="base_link"/><child link="rocker_l"/>',
                                  '<parent link="wheel_fl"/><child link="rocker_l"/>'),
              "", r"form a closed loop"),
    "zero axis": (lambda u: u.replace('<origin xyz="0.25 0 0"/><axis xyz="0 0 1"/>',
                                      '<origin xyz="0.25 0 0"/><axis xyz="0 0 0"/>', 1), "",
                  r"joint 'steer_l_joint' <axis xyz> = '0 0 0': zero-length axis"),
    "NaN": (lambda u: u.replace('xyz="-0.25 0 -0.15"', 'xyz="-0.25 nan -0.15"', 1), "",
            r"joint 'wheel_rl_joint' <origin xyz> = '-0.25 nan -0.15' is not three finite"),
    "absurd length": (lambda u: u.replace('xyz="0 0 0.2"', 'xyz="0 0 2e6"'), "",
                      r"joint 'mast_joint' <origin xyz> = '0 0 2e6': beyond 100 m"),
    "absurd mass": (lambda u: u.replace('<mass value="1"/>', '<mass value="-3"/>', 1), "",
                    r"link 'base_link' <inertial> <mass value> = -3 kg is outside"),
    "impossible inertia": (lambda u: u.replace('ixx="0.01"', 'ixx="0.5"', 1), "",
                           r"link 'base_link' <inertial> <inertia>: principal moments"),
    "two roles": (lambda u: u, "  passive_joints: [mast_joint]\n  held_joints: [mast_joint]\n",
                  r"joint 'mast_joint' is named both passive and held: ambiguous"),
    "shared steering": (
        lambda u: u.replace('<parent link="rocker_l"/><child link="wheel_rl"/>',
                            '<parent link="steer_l"/><child link="wheel_rl"/>'), "",
        r"joint 'steer_l_joint' would steer both wheels 'wheel_fl_joint' and "
        r"'wheel_rl_joint': ambiguous"),
    "free wheel": (lambda u: u.replace('type="continuous"><parent link="rocker_l"/>'
                                       '<child link="wheel_rl"/><origin xyz="-0.25 0 -0.15"/>'
                                       '<axis xyz="0 1 0"/><limit lower="-1" upper="1" '
                                       'effort="10"', 'type="continuous"><parent '
                                       'link="rocker_l"/><child link="wheel_rl"/><origin '
                                       'xyz="-0.25 0 -0.15"/><axis xyz="0 1 0"/><limit '
                                       'lower="-1" upper="1" effort="0"'), "",
                   r"joint 'wheel_rl_joint' is continuous with a cylinder .* effort limit 0"),
    "wheel not rolling": (lambda u: u.replace(WHEEL_RPY, "", 1), "",
                          r"wheel joint 'wheel_fl_joint': the cylinder of link 'wheel_fl' "
                          r"has its axis along \[0.0, 0.0, 1.0\], 90.0 deg"),
    "unknown joint": (lambda u: u, "  wheel_joints: [wheel_fl_joint, nope]\n",
                      r"no joint 'nope' \(joints: "),
    "floating": (lambda u: u.replace('"mast_joint" type="revolute"',
                                     '"mast_joint" type="floating"'), "",
                 r"joint 'mast_joint': type 'floating' is not one of"),
    "bad key": (lambda u: u, "  wheeels: [a]\n", r"unknown keys wheeels"),
    "bad mass": (lambda u: u, "  mass: -4\n", r"'mass' = -4 must be in \(0, 100000\] kg"),
    "differential": (lambda u: u, "  differential: [mast_joint, rocker_l_joint]\n",
                     r"'differential' = \['mast_joint', 'rocker_l_joint'\] must name two "
                     r"passive joints"),
    "not XML": (lambda u: u[:-12], "", r"not well-formed XML"),
}


@pytest.mark.parametrize("case", sorted(REFUSALS))
def test_a_broken_or_ambiguous_model_is_refused_naming_the_element(
        case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    mutate, extra, message = REFUSALS[case]
    f = write(tmp_path, mutate(plain_urdf()), extra)
    with pytest.raises((UrdfError, RoverFileError), match=message):
        load_rover_file(f)
    assert main(["rover", "check", str(f)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("slipctl rover: error:") and "Traceback" not in err


def test_rover_file_errors(tmp_path: Path) -> None:
    with pytest.raises(RoverFileError, match="No such file"):
        load_rover_file(tmp_path / "missing.yaml")
    f = write(tmp_path, plain_urdf())
    f.write_text(f.read_text().replace("m.urdf", "gone.urdf"))
    with pytest.raises(RoverFileError, match=r"urdf .*gone.urdf: No such file"):
        load_rover_file(f)
    f.write_text("rover:\n  urdf: m.urdf\n  wheel: Nope\n  soil: hit_lss1_ding2015\n")
    with pytest.raises(RoverFileError, match="wheel: unknown wheel 'Nope'"):
        load_rover_file(f)
    f.write_text("rover:\n  urdf: m.urdf\n  wheel: ElDoradoII\n")
    with pytest.raises(RoverFileError, match="'soil' is missing"):
        load_rover_file(f)


# --------------------------------------------------------------------- ros2_control

@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_ros2_control_yaml_is_our_driver_interface(path: Path, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    import yaml

    from slipctl.ros.topics import JOINT_STATES, STEERING_COMMANDS, WHEEL_COMMANDS

    out = tmp_path / "sub" / "controllers.yaml"
    assert main(["rover", "ros2-control", str(path), "-o", str(out)]) == 0
    doc = yaml.safe_load(out.read_text())
    m = load_rover_file(path)
    cm = doc["controller_manager"]["ros__parameters"]
    types = {k: v["type"] for k, v in cm.items() if isinstance(v, dict)}
    # a forward command controller NAME listens on /NAME/commands; the broadcaster
    # publishes /joint_states (its default)
    topics = {f"/{k}/commands": t for k, t in types.items()
              if t != "joint_state_broadcaster/JointStateBroadcaster"}
    assert types["joint_state_broadcaster"] == "joint_state_broadcaster/JointStateBroadcaster"
    assert JOINT_STATES == "/joint_states"
    assert topics[WHEEL_COMMANDS] == "velocity_controllers/JointGroupVelocityController"
    wheel_ctrl = WHEEL_COMMANDS.split("/")[1]
    assert doc[wheel_ctrl]["ros__parameters"]["joints"] == list(m.wheel_joints)
    steer_ctrl = STEERING_COMMANDS.split("/")[1]
    if m.steering_joints:
        assert topics[STEERING_COMMANDS] == ("position_controllers/"
                                             "JointGroupPositionController")
        assert doc[steer_ctrl]["ros__parameters"]["joints"] == list(m.steering_joints)
        assert set(topics) == {WHEEL_COMMANDS, STEERING_COMMANDS}
    else:  # skid-steer: a forward controller with no joints would not start
        assert set(topics) == {WHEEL_COMMANDS} and steer_ctrl not in doc
    assert cm["update_rate"] == 100
    assert main(["rover", "ros2-control", str(path)]) == 0
    assert capsys.readouterr().out == out.read_text()


def test_the_bag_tools_resolve_a_shipped_rover_by_name() -> None:
    from slipctl.bag.analysis.describe import resolve_description

    d = resolve_description("skid4")
    assert d.wheel_joints == ("wheel_fl_joint", "wheel_rl_joint", "wheel_rr_joint",
                              "wheel_fr_joint")
    assert d.wheel_radius == pytest.approx(0.1651)
    # El-Dorado II by name is its rover file of config/rovers/ (the preset is gone)
    assert resolve_description("eldorado2").source.endswith("config/rovers/eldorado2.yaml")


@pytest.mark.slow
def test_the_docs_table_is_the_commands(tmp_path: Path) -> None:
    from slipctl.cli.rover import rovers_table

    table = rovers_table(SHIPPED)
    assert table in (config_dir().parent / "docs" / "rovers.md").read_text(), (
        "run slipctl rover table --write-docs")
    assert main(["rover", "table", "--write-docs", "--docs-dir", str(tmp_path)]) == 0
    assert table in (tmp_path / "rovers.md").read_text()


def test_a_bare_urdf_with_the_defaults(tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    from slipctl.core.rover.rover_file import DEFAULT_SOIL, DEFAULT_WHEEL, rover_from_urdf_text
    from test import foreign

    f = tmp_path / "scout.urdf"
    f.write_text(foreign.urdf_text())
    assert main(["rover", "check", str(f), "--json"]) == 0
    out, err = capsys.readouterr()
    d = json.loads(out)
    # the bag tools' reading of the same URDF (test_description): base_link, not the root
    np.testing.assert_allclose([w["position"] for w in d["wheels"]], foreign.POSITIONS,
                               atol=1e-9)
    assert d["wheel"]["preset"] == DEFAULT_WHEEL and d["soil"] == DEFAULT_SOIL
    # no link has an <inertial>: a bare URDF takes its shapes' masses, said (a rover file
    # is refused until it gives mass:, test_massless_links_follow_the_urdf_spec)
    assert "no wheel given" in err and "links weigh 0 kg: masses from their shapes" in err
    m = rover_from_urdf_text(foreign.urdf_text(), {"wheel": "Wh11", "mass": 30.0})
    assert m.wheel.name == "Wh11" and m.wheel.r == pytest.approx(foreign.RADIUS)
    assert m.mass == pytest.approx(30.0) and m.path is None and m.urdf_path is None
    assert m.warnings[0] == f"no soil given: preset {DEFAULT_SOIL} assumed"
    with pytest.raises(RoverFileError, match="must not name a 'urdf'"):
        rover_from_urdf_text(foreign.urdf_text(), {"urdf": "x.urdf"})


_VALUE = re.compile(r'="([^"]*)"')


@settings(max_examples=80, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_any_corrupted_attribute_is_read_or_refused_never_a_crash(data: st.DataObject) -> None:
    """Every attribute value of a shipped URDF replaced by hostile text: the rover is
    read or refused with a DomainError (what `slipctl` prints as one line), nothing else."""
    from slipctl.core.errors import DomainError
    from slipctl.core.rover.rover_file import rover_from_urdf_text

    text = (ROVERS / data.draw(st.sampled_from(["rocker_bogie6.urdf", "skid4.urdf"]))
            ).read_text()
    spans = [m.span(1) for m in _VALUE.finditer(text)]
    for _ in range(data.draw(st.integers(1, 3))):
        a, b = data.draw(st.sampled_from(spans))
        junk = data.draw(st.one_of(
            st.sampled_from(["", "nan", "inf", "-1", "0", "1e308", "0 0 0", "1 2",
                             "1 2 3 4", "a b c", "base_link", "floating", "wheel_fl_link"]),
            st.floats(allow_nan=True, allow_infinity=True).map(repr),
            st.text(max_size=8)))
        text = text[:a] + junk.replace('"', "").replace("<", "").replace("&", "") + text[b:]
        spans = [m.span(1) for m in _VALUE.finditer(text)]
    with contextlib.suppress(DomainError):
        rover_from_urdf_text(text).joint_table()


def test_wheel_kinds_and_effective_track_reach_the_bag_tools(tmp_path: Path) -> None:
    # a skid-steer's rover file naming mecanum wheels at 45 deg and an effective track:
    # the description the bag tools read carries them (slip along the driven direction)
    import math

    src = (ROVERS / "skid4.yaml").read_text()
    urdf = ROVERS / "skid4.urdf"
    joints = load_rover_file(ROVERS / "skid4.yaml").wheel_joints
    f = tmp_path / "mec.yaml"
    f.write_text(src.replace("urdf: skid4.urdf", f"urdf: {urdf}")
                 + "  wheel_kinds: {" + ", ".join(
                     f"{j}: {{kind: mecanum, roller_angle: {math.pi / 4}}}" for j in joints)
                 + "}\n  effective_track: 0.8\n")
    d = load_description_file(f)
    assert [w.kind for w in d.wheels] == ["mecanum"] * 4
    assert all(w.roller_angle == pytest.approx(math.pi / 4) for w in d.wheels)
    assert d.effective_track == pytest.approx(0.8)
    # refused, naming the element: a wheel that is not one, a kind that is not one
    f.write_text(src.replace("urdf: skid4.urdf", f"urdf: {urdf}")
                 + "  wheel_kinds: {nope_joint: {kind: mecanum}}\n")
    with pytest.raises(RoverFileError, match=r"wheel_kinds\.nope_joint"):
        load_rover_file(f)
    f.write_text(src.replace("urdf: skid4.urdf", f"urdf: {urdf}")
                 + "  wheel_kinds: {" + joints[0] + ": {kind: caterpillar}}\n")
    with pytest.raises(RoverFileError, match="caterpillar"):
        load_rover_file(f)
