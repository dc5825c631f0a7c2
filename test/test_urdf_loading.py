"""Rover loading of URDFs that others wrote (issue 26, items 2, 3, 4, 7, 10, 11): CAD
inertias, missing limits, massless links, <mimic> differentials, declared interfaces,
shipped names.  Every URDF is written here (test/urdf_builders.py)."""

from __future__ import annotations

import contextlib
import json
import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from sim_bridge.rover import (
    SIM_MASSLESS_MASS,
    sim_link_masses,
    sim_rover_from_model,
)
from slipctl.cli.main import main
from slipctl.core.rover.inertia import REPAIR_LIMIT, InertiaError, checked_inertia
from slipctl.core.rover.limits import (
    DEFAULT_STEERING_ANGLE,
    DEFAULT_WHEEL_EFFORT,
    DEFAULT_WHEEL_VELOCITY,
)
from slipctl.core.rover.rover_file import default_rover, load_rover_file, rover_from_urdf_text
from slipctl.core.rover.urdf_model import parse_urdf
from slipctl.paths import config_dir
from test.urdf_builders import (
    CAD_MOMENTS,
    CHASSIS_MASS,
    WHEEL_MASS,
    husky_like,
    joint,
    rocker_rover,
    ros2_control_block,
)
from test.urdf_builders import write_rover_file as write


def check_json(f: Path | str, capsys: pytest.CaptureFixture[str]) -> tuple[dict, str]:
    assert main(["rover", "check", str(f), "--json"]) == 0
    out, err = capsys.readouterr()
    return json.loads(out), err


# ------------------------------------------------------------------ item 2: inertias

def test_a_cad_rounded_tensor_is_repaired_keeping_axes_and_largest_moment() -> None:
    # the moments in a frame turned by 30 deg about x
    c, s = math.cos(math.pi / 6), math.sin(math.pi / 6)
    R = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    I = R @ np.diag(CAD_MOMENTS) @ R.T
    fixed, rep = checked_inertia(I)
    assert rep is not None
    # excess 8.35 - (3.58 + 4.60) = 0.17e-5, 2.04 % of 8.35e-5; each smaller moment
    # raised by half of it: 3.665e-5, 4.685e-5; the largest kept
    assert rep.excess == pytest.approx(0.17 / 8.35, rel=1e-6)
    np.testing.assert_allclose(rep.after, (3.665e-5, 4.685e-5, 8.35e-5), rtol=1e-9)
    ev, vec = np.linalg.eigh(fixed)
    assert ev[0] + ev[1] == pytest.approx(ev[2], rel=1e-12)
    # the principal axes are the URDF's (columns of R, up to sign)
    np.testing.assert_allclose(np.abs(vec.T @ R), np.eye(3), atol=1e-9)
    # a body's tensor is left exactly as it is
    body = np.diag([1.0, 2.0, 2.5])
    same, none = checked_inertia(body)
    assert none is None and np.array_equal(same, body)
    # beyond REPAIR_LIMIT, or a negative moment: refused, naming the moments
    # moments 1, 1, I3: excess (I3 - 2) / I3; REPAIR_LIMIT 10 % is I3 = 2 / 0.9 = 2.22
    assert REPAIR_LIMIT == 0.10
    assert checked_inertia(np.diag([1.0, 1.0, 2.2]))[1] is not None      # 9.1 %: repaired
    with pytest.raises(InertiaError, match=r"principal moments \[1.0, 1.0, 2.25\].*by 11.1 %"):
        checked_inertia(np.diag([1.0, 1.0, 2.25]))
    with pytest.raises(InertiaError, match="negative moment"):
        checked_inertia(np.diag([-0.1, 1.0, 1.0]))


def test_repaired_links_get_one_warning_and_pybullet_gets_the_repair(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = write(tmp_path, rocker_rover(), "  name: cad\n")
    d, _ = check_json(f, capsys)
    repaired = [w for w in d["warnings"] if "triangle inequality" in w]
    assert len(repaired) == 1
    assert "rocker_l: principal moments 3.58e-05, 4.6e-05, 8.35e-05 -> 3.665e-05, " \
           "4.685e-05, 8.35e-05 kg m^2 (2.0 % over)" in repaired[0]
    assert "rocker_r:" in repaired[0]
    model = load_rover_file(f)
    sim = sim_rover_from_model(model)
    root = ET.fromstring(sim.urdf)
    for link in root.iter("link"):
        if link.get("name") == "rocker_l":
            el = link.find("inertial/inertia")
            assert el is not None
            I = np.array([[float(el.get(k, 0)) for k in row] for row in
                          (("ixx", "ixy", "ixz"), ("ixy", "iyy", "iyz"), ("ixz", "iyz", "izz"))])
            ev = np.linalg.eigvalsh(I)
            assert ev[0] + ev[1] >= ev[2] * (1 - 1e-8)


def test_a_large_violation_is_refused_naming_the_link(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = rocker_rover().replace('iyy="4.6e-05"', 'iyy="1e-05"', 1)   # 8.35 vs 4.58: 45 %
    f = write(tmp_path, text)
    assert main(["rover", "check", str(f)]) == 2
    err = capsys.readouterr().err
    assert "link 'rocker_l' <inertial> <inertia>: principal moments" in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


# ------------------------------------------------------------------ item 3: limits

def test_the_limit_defaults_are_the_controllers() -> None:
    # El-Dorado II's URDF limits (config/rovers/eldorado2.urdf), the controller's params
    # file and the defaults of a URDF without limits agree
    rv = sim_rover_from_model(default_rover())
    mux = yaml.safe_load((config_dir() / "controller.yaml").read_text())[
        "wheel_command_mux"]["ros__parameters"]
    assert DEFAULT_WHEEL_VELOCITY == rv.omega_max == mux["omega_max"]
    assert rv.t_max == DEFAULT_WHEEL_EFFORT
    assert DEFAULT_STEERING_ANGLE == rv.steering_limit == mux["steering_limit"]


def _steered(limit: str) -> str:
    """The rocker rover with a steering joint above the front-left wheel."""
    text = rocker_rover(turned=False, multiplier=-1.0)
    return (text.replace('<parent link="rocker_l"/><child link="wheel_fl"/>',
                         '<parent link="steer_fl"/><child link="wheel_fl"/>')
            .replace('<origin xyz="0.2 -0.05 -0.12" rpy="0 0 0"/>',
                     '<origin xyz="0 0 -0.06" rpy="0 0 0"/>', 1)
            .replace("</robot>", '<link name="steer_fl"/>'
                     + joint("steer_fl_joint", "revolute", "rocker_l", "steer_fl",
                             "0.2 -0.05 -0.06", axis="0 0 1", limit=limit) + "</robot>"))


def test_missing_limits_take_the_defaults_everywhere(tmp_path: Path) -> None:
    f = write(tmp_path, _steered('effort="5" velocity="2"'))    # no lower/upper
    m = load_rover_file(f)
    assert m.steering_joints == ("steer_fl_joint",)
    assert m.positions[0] == pytest.approx([0.2, 0.15, -0.12])
    for w in m.wheel_joints:
        assert m.limits[w]["velocity"] == DEFAULT_WHEEL_VELOCITY
        assert m.limits[w]["effort"] == DEFAULT_WHEEL_EFFORT
    assert (m.limits["steer_fl_joint"]["lower"], m.limits["steer_fl_joint"]["upper"]) == (
        -DEFAULT_STEERING_ANGLE, DEFAULT_STEERING_ANGLE)
    said = [w for w in m.warnings if "assumed" in w]
    assert len(said) == 3 and "wheel_fl_joint, wheel_rl_joint, wheel_fr_joint" in said[0]
    sim = sim_rover_from_model(m)
    assert (sim.omega_max, sim.t_max, sim.steering_limit) == (
        DEFAULT_WHEEL_VELOCITY, DEFAULT_WHEEL_EFFORT, DEFAULT_STEERING_ANGLE)
    # the file's limits win over the defaults, the URDF's over nothing
    m = load_rover_file(write(tmp_path, _steered('lower="-0.7" upper="0.9" effort="5" '
                                                 'velocity="2"'),
                              "  limits: {wheel_fl_joint: {velocity: 2.5, effort: 4}}\n"))
    assert m.limits["wheel_fl_joint"]["velocity"] == 2.5
    assert m.limits["wheel_fl_joint"]["effort"] == 4.0
    assert m.limits["steer_fl_joint"]["lower"] == -0.7
    sim = sim_rover_from_model(m)
    assert sim.omega_max == 2.5 and sim.t_max == 4.0 and sim.steering_limit == 0.7
    # the URDF's own limits are kept, no warning
    m = load_rover_file(write(tmp_path, rocker_rover(wheel_limits=True)))
    assert not [w for w in m.warnings if "assumed" in w]


# ------------------------------------------------------------------ item 4: masses

def test_massless_links_follow_the_urdf_spec(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    d, err = check_json(write(tmp_path, husky_like()), capsys)
    # the URDF's own sum: chassis on inertial_link and four wheels, base_link massless
    assert d["mass"] == pytest.approx(CHASSIS_MASS + 4 * WHEEL_MASS)       # 56.582 kg
    assert d["links"]["base_link"] == {"mass": 0.0, "defaulted": False, "inertial": False}
    assert d["massless_links"] == ["base_link"] and "inertial" not in err
    assert main(["rover", "check", str(tmp_path / "rover.yaml")]) == 0
    assert "massless    base_link" in capsys.readouterr().out
    # pybullet: a mass-0 base would be static; it gets SIM_MASSLESS_MASS, the rest as is
    m = load_rover_file(tmp_path / "rover.yaml")
    sim = sim_link_masses(m)
    assert sim["base_link"].mass == SIM_MASSLESS_MASS
    assert sim["inertial_link"].mass == CHASSIS_MASS
    assert sim_rover_from_model(m).mass == pytest.approx(56.582)
    # a rover that weighs 0 is refused until the file gives its mass ...
    no_mass = husky_like().replace("<inertial>", "<!--").replace("</inertial>", "-->")
    f = write(tmp_path, no_mass)
    assert main(["rover", "check", str(f)]) == 2
    assert "weigh 0 kg" in capsys.readouterr().err
    # ... then the shapes share it
    m = load_rover_file(write(tmp_path, no_mass, "  mass: 40\n"))
    assert m.mass == pytest.approx(40.0)
    assert any("masses from their shapes" in w for w in m.warnings)


def test_pybullet_moves_a_rover_with_a_massless_base() -> None:
    import pybullet as pb

    from sim_bridge.config import SimConfig
    from sim_bridge.world import SimWorld

    text = husky_like()
    sim = sim_rover_from_model(rover_from_urdf_text(text, {"wheel": "Wh11"}), text)
    with SimWorld(SimConfig(terrain="flat", rover=sim, start_clearance=0.02)) as w:
        z0 = w.state().position[2]
        w.step(400)
        total = sum(pb.getDynamicsInfo(w.body_id, i, physicsClientId=w.client_id)[0]
                    for i in range(-1, pb.getNumJoints(w.body_id, physicsClientId=w.client_id)))
        # the base is not static: the rover drops the 2 cm and settles (sinkage too)
        assert w.state().position[2] < z0 - 0.015
    assert total == pytest.approx(CHASSIS_MASS + 4 * WHEEL_MASS + SIM_MASSLESS_MASS)


# ------------------------------------------------------------------ item 7: mimic

@pytest.mark.parametrize("turned, multiplier, ratio", [(True, 1.0, 1.0), (False, -1.0, -1.0)])
def test_a_mimic_pair_turning_opposite_is_a_differential(
        turned: bool, multiplier: float, ratio: float, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    f = write(tmp_path, rocker_rover(turned=turned, multiplier=multiplier))
    d, _ = check_json(f, capsys)
    assert d["differential"] == ["rocker_l_joint", "rocker_r_joint"]
    assert d["differential_ratio"] == ratio and d["rigid"] is False
    # effort 10 on the rockers, but a mimic pair: passive
    assert d["passive_joints"] == ["rocker_l_joint", "rocker_r_joint"]
    sim = sim_rover_from_model(load_rover_file(f))
    # Bullet's gear row qdot_a + g qdot_b = 0 with q_b = k q_a: g = -1/k
    assert sim.differential_ratio == ratio and sim.gear_ratio == -1.0 / ratio


def test_the_file_differential_takes_the_ratio_from_the_axes(tmp_path: Path) -> None:
    extra = "  differential: [rocker_l_joint, rocker_r_joint]\n"
    m = load_rover_file(write(tmp_path, rocker_rover(multiplier=None, rocker_effort="0"),
                              extra))
    assert m.differential_ratio == 1.0          # through the pi-turned frame: q_b = +q_a
    m = load_rover_file(write(tmp_path, rocker_rover(turned=False, multiplier=None,
                                                     rocker_effort="0"), extra))
    assert m.differential_ratio == -1.0         # parallel axes: q_a = -q_b, as before


def test_a_same_way_mimic_is_a_rigid_coupling_and_fixed_rockers_a_rigid_rover(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    d, err = check_json(write(tmp_path, rocker_rover(turned=False, multiplier=1.0)), capsys)
    assert d["differential"] is None
    assert "a rigid coupling, not a differential" in err
    # a multiplier 0 couples nothing
    d, err = check_json(write(tmp_path, rocker_rover(multiplier=0.0)), capsys)
    assert d["differential"] is None and "multiplier 0: outside" in err
    f = write(tmp_path, rocker_rover(rocker_kind="fixed", multiplier=None))
    assert main(["rover", "check", str(f)]) == 0
    out = capsys.readouterr().out
    assert "suspension  none: a rigid rover" in out and "differential" not in out


def test_a_mimic_naming_a_missing_joint_is_one_line(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    f = write(tmp_path, rocker_rover().replace('mimic joint="rocker_l_joint"',
                                               'mimic joint="rocker_x"'))
    assert main(["rover", "check", str(f)]) == 2
    err = capsys.readouterr().err
    assert "joint 'rocker_r_joint' <mimic joint='rocker_x'>: no such other joint" in err
    assert len(err.strip().splitlines()) == 1


def test_a_cycle_is_one_line_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = write(tmp_path, rocker_rover().replace(
        '<parent link="base_link"/><child link="rocker_l"/>',
        '<parent link="wheel_fl"/><child link="rocker_l"/>'))
    assert main(["rover", "check", str(f)]) == 2
    err = capsys.readouterr().err
    assert "form a closed loop" in err and len(err.strip().splitlines()) == 1


def test_the_mimic_differential_drives_over_a_one_sided_bump() -> None:
    """Repaired inertias, no wheel limits, a pi-turned mimic differential: the simulator
    keeps q_r = k q_l and the body pitch is the mean of the two rockers' pitches."""
    import pybullet as pb

    from sim_bridge.config import SimConfig
    from sim_bridge.world import SimWorld
    from slipctl.core.kinematics.rotations import rotation_from_quaternion

    text = rocker_rover()
    model = rover_from_urdf_text(text)
    sim = sim_rover_from_model(model, text)
    k = model.differential_ratio
    assert k == 1.0 and sim.omega_max == DEFAULT_WHEEL_VELOCITY
    worst_ratio = worst_pitch = rocker_max = 0.0
    x0 = 1.2
    with SimWorld(SimConfig(terrain="bumped_unsymmetrical?h_scale=2", rover=sim,
                            start_x=x0)) as w:
        w.step(300)
        w.set_wheel_velocity_targets(np.full(4, 0.2 / sim.wheel.r))

        def centre(j: str) -> np.ndarray:
            return np.array(pb.getLinkState(w.body_id, w.joint_index(j),
                                            computeForwardKinematics=1,
                                            physicsClientId=w.client_id)[4])
        for _ in range(40):
            w.step(100)
            s = w.state()
            qa, qb = s.joint("rocker_l_joint")[0], s.joint("rocker_r_joint")[0]
            worst_ratio = max(worst_ratio, abs(qb - k * qa))
            R = rotation_from_quaternion(*s.orientation)
            pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
            # each side's rocker pitch in the world: the line rear -> front wheel centre
            # (level in the body at zero joints)
            sides = []
            for side in "lr":
                a, b = centre(f"wheel_f{side}_joint"), centre(f"wheel_r{side}_joint")
                sides.append(math.atan2(-(a[2] - b[2]), math.hypot(*(a[:2] - b[:2]))))
            worst_pitch = max(worst_pitch, abs(pitch - 0.5 * (sides[0] + sides[1])))
            rocker_max = max(rocker_max, abs(qa))
        x1 = w.state().position[0]
    assert x1 - x0 > 0.5                            # it drove onto and over the bump
    assert rocker_max > 0.04                        # the bump turned the rockers
    assert worst_ratio < 1e-3                       # q_r = k q_l (the gear holds it)
    assert worst_pitch < 1e-3                       # body pitch = mean rocker pitch


# ------------------------------------------------------------------ item 11: interfaces

WHEELS = ("wheel_fl_joint", "wheel_rl_joint", "wheel_fr_joint", "wheel_rr_joint")


def test_ros2_control_interfaces_decide_the_roles(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    block = ros2_control_block({w: ("velocity",) for w in WHEELS[:3]})
    # rockers not mimicking, effort 10 (held by default), not in the block: passive;
    # wheel_rr has no command interface: a free wheel, passive, not driven
    f = write(tmp_path, rocker_rover(turned=False, multiplier=None, ros2_control=block))
    d, _ = check_json(f, capsys)
    assert [w["joint"] for w in d["wheels"]] == list(WHEELS[:3])
    assert d["passive_joints"] == ["rocker_l_joint", "rocker_r_joint", "wheel_rr_joint"]
    assert d["held_joints"] == []
    assert d["interfaces"]["wheel_fl_joint"] == {"command": ["velocity"],
                                                 "state": ["position", "velocity"]}
    assert main(["rover", "check", str(f)]) == 0
    assert "wheel_fl_joint: command velocity; state position, velocity" in \
        capsys.readouterr().out
    assert main(["rover", "ros2-control", str(f), "-o", str(tmp_path / "c.yaml")]) == 0
    capsys.readouterr()
    ctl = yaml.safe_load((tmp_path / "c.yaml").read_text())
    assert ctl["wheel_velocity_controller"]["ros__parameters"]["joints"] == list(WHEELS[:3])


def test_an_effort_only_wheel_is_said_plainly(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    block = ros2_control_block({w: ("effort",) for w in WHEELS})
    f = write(tmp_path, rocker_rover(ros2_control=block))
    assert main(["rover", "check", str(f)]) == 0        # a wheel still
    capsys.readouterr()
    assert main(["rover", "ros2-control", str(f)]) == 2
    err = capsys.readouterr().err
    assert "wheel_fl_joint (command: effort)" in err
    assert "needs a velocity command interface on each wheel joint" in err
    assert len(err.strip().splitlines()) == 1


def test_ros1_transmissions_are_read() -> None:
    trans = "".join(
        f'<transmission name="t_{w}"><type>transmission_interface/SimpleTransmission</type>'
        f'<joint name="{w}"><hardwareInterface>hardware_interface/VelocityJointInterface'
        f'</hardwareInterface></joint><actuator name="m_{w}"><mechanicalReduction>1'
        "</mechanicalReduction></actuator></transmission>" for w in WHEELS)
    u = parse_urdf(rocker_rover(ros2_control=trans))
    assert u.declares_interfaces and u.commands("wheel_fl_joint") == ("velocity",)
    assert u.interfaces["wheel_fl_joint"].state == ("position", "velocity", "effort")
    assert u.commands("rocker_l_joint") == ()


# ------------------------------------------------------------------ item 10: names

@pytest.mark.parametrize("cmd", [["rover", "check"], ["rover", "check", "--json"],
                                 ["rover", "ros2-control"]])
def test_the_rover_commands_take_a_shipped_name(cmd: list[str],
                                                capsys: pytest.CaptureFixture[str]) -> None:
    assert main([*cmd[:2], "rocker_bogie6", *cmd[2:]]) == 0
    assert "rocker_bogie6" in capsys.readouterr().out
    assert main([*cmd[:2], "no_such_rover", *cmd[2:]]) == 2
    err = capsys.readouterr().err
    assert "nor a shipped rover of config/rovers/ (eldorado2, rocker_bogie6, skid4)" in err


# ------------------------------------------------------------------ hostile values

_VALUE = re.compile(r'="([^"]*)"')


@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_any_corrupted_attribute_of_these_patterns_is_read_or_refused(
        data: st.DataObject) -> None:
    """Mimic, interface, inertia and limit attributes replaced by hostile text: the rover
    (and the simulator's rover of it) is read or refused with a DomainError, one line."""
    from slipctl.core.errors import DomainError

    block = ros2_control_block({w: ("velocity",) for w in WHEELS})
    text = data.draw(st.sampled_from([rocker_rover(ros2_control=block), husky_like()]))
    spans = [m.span(1) for m in _VALUE.finditer(text)]
    for _ in range(data.draw(st.integers(1, 3))):
        a, b = data.draw(st.sampled_from(spans))
        junk = data.draw(st.one_of(
            st.sampled_from(["", "nan", "inf", "-1", "0", "1e308", "1e-40", "0 0 0",
                             "rocker_l_joint", "rocker_r_joint", "base_link", "effort"]),
            st.floats(allow_nan=True, allow_infinity=True).map(repr)))
        text = text[:a] + junk + text[b:]
        spans = [m.span(1) for m in _VALUE.finditer(text)]
    with contextlib.suppress(DomainError):
        sim_rover_from_model(rover_from_urdf_text(text), text)
