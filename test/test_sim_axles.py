"""The simulator takes each wheel's axle from its joint axis, its centre from the link
frame, and its body from base_link (issue 26, items 1 and 6).

The test rovers (test/support/axle_rovers.py, written here) are one 4-wheel skid-steer
in the URDF patterns of public rovers: axle along the joint's z under a turned origin
(with a CAD-like offset and turned wheel inertial), axles along -y, mirrored left and
right axles, a base_footprint root.  Same rover, same physics: each must drive as the
plain pattern does, with the joint speed signs its axes ask for.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

from sim_bridge.config import SimConfig
from sim_bridge.contact import OMEGA, WheelContact
from sim_bridge.rover import SIM_MASSLESS_MASS, reroot_urdf, sim_rover
from sim_bridge.world import SimWorld
from slipctl.core.errors import DomainError
from slipctl.core.kinematics.rotations import (
    quaternion_from_rotation,
    rotation_from_rpy,
)
from slipctl.core.rover.rover_file import default_rover, load_rover_file
from slipctl.core.rover.urdf_model import parse_urdf
from slipctl.core.terrain.heightfield import Grid, flat
from slipctl.core.terramechanics.wheel import WheelSoilModel
from slipctl.experiments.engine.runner import run_closed_loop
from slipctl.experiments.engine.spec import RunSpec
from slipctl.paths import config_dir
from test.support.axle_rovers import FOOTPRINT_Z, write_rover

OMEGA_CMD = 1.5          # rad/s: 0.15 m/s at r = 0.1 m
#: per pattern, the joint speed sign of each wheel (fl, fr, rl, rr) that rolls it forward
FORWARD = {"y": (1, 1, 1, 1), "z": (1, 1, 1, 1), "-y": (-1, -1, -1, -1),
           "mixed": (1, -1, 1, -1), "footprint": (1, 1, 1, 1)}


def _drive(path: Path, signs: tuple[int, ...], steps: int = 3000):
    rover = sim_rover(str(path))
    with SimWorld(SimConfig(terrain="flat", rover=rover)) as w:
        start = w.state()
        w.step(300)                                     # settle
        w.set_wheel_velocity_targets(OMEGA_CMD * np.array(signs, dtype=float))
        w.step(steps)
        return rover, start, w.state()


@pytest.fixture(scope="module")
def driven(tmp_path_factory: pytest.TempPathFactory):
    folder = tmp_path_factory.mktemp("axle_rovers")
    return {p: _drive(write_rover(folder, p), s) for p, s in FORWARD.items()}


def test_the_plain_rover_drives_at_its_slip(driven) -> None:
    rover, _, s = driven["y"]
    slip = s.wheels.slip
    # flat ground: uniform driving slip, and the body at r_s omega (1 - s) (Eq. 3)
    assert np.all((slip > 0.0) & (slip < 0.3)) and np.ptp(slip) < 0.01
    assert s.linear_velocity_body[0] == pytest.approx(
        rover.wheel.r_s * OMEGA_CMD * (1.0 - slip.mean()), rel=0.03)
    # 3 s at about 0.145 m/s (r_s 0.1075 m: Wh11's lugs on r = 0.1 m, s about 0.1)
    assert s.position[0] > 0.3


@pytest.mark.parametrize("pattern", ["z", "-y", "mixed", "footprint"])
def test_every_axle_pattern_drives_as_the_plain_one(driven, pattern: str) -> None:
    _, _, ref = driven["y"]
    _, _, s = driven[pattern]
    # the same rover: the same travel (1 %), straight, the same slips (0.005)
    assert s.position[0] > 0.3
    assert s.position[0] == pytest.approx(ref.position[0], rel=0.01)
    assert abs(s.position[1]) < 0.005
    np.testing.assert_allclose(s.wheels.slip, ref.wheels.slip, atol=0.005)
    # the contact's spin about each wheel's own axle: the joint speed, of its sign
    signs = np.array(FORWARD[pattern], dtype=float)
    np.testing.assert_allclose(s.wheels.omega, OMEGA_CMD * signs, rtol=0.02)
    np.testing.assert_allclose(s.joint_velocity[-4:], OMEGA_CMD * signs, rtol=0.02)


def test_the_wheel_axes_are_the_joint_axes(tmp_path: Path) -> None:
    z = sim_rover(str(write_rover(tmp_path, "z")))
    np.testing.assert_array_equal(z.wheel_axes, np.tile([0.0, 0.0, 1.0], (4, 1)))
    mixed = sim_rover(str(write_rover(tmp_path, "mixed")))
    np.testing.assert_array_equal(mixed.wheel_axes[:, 1], [1.0, -1.0, 1.0, -1.0])


def test_an_axle_along_minus_y_rolls_back_for_a_positive_speed(tmp_path: Path) -> None:
    _, _, s = _drive(write_rover(tmp_path, "-y"), (1, 1, 1, 1), steps=2000)
    assert s.position[0] < -0.2


def test_the_contact_moves_a_turned_inertial_frame_to_the_wheel_centre() -> None:
    # A wheel whose link frame is turned by rpy (-pi/2, 0, 0) (its z, the axle, along the
    # world y) and whose inertial frame sits 2-3 mm off the axle, turned by (0.2, 0.1, 0):
    # given the inertial frame's state, the contact must see what a plain wheel (axle y,
    # identity frames) at the link origin sees.
    rv = default_rover()
    model = WheelSoilModel(rv.wheel, rv.soil)
    terrain = flat(Grid(x_min=-2.0, x_max=2.0, y_min=-2.0, y_max=2.0, resolution=0.02))
    c = np.array([[0.3, 0.2, 0.14], [0.3, -0.2, 0.141], [-0.3, 0.2, 0.139], [-0.3, -0.2, 0.14]])
    v = np.array([[0.1, 0.01, -0.002]] * 4)
    w = np.array([[0.05, 1.2, 0.1]] * 4)
    plain = WheelContact(model, terrain, n_wheels=4)
    plain.compute(np.hstack([c, np.tile([0.0, 0.0, 0.0, 1.0], (4, 1)), v, w]))
    R_link = rotation_from_rpy(-math.pi / 2, 0.0, 0.0)
    p_loc, R_loc = np.array([0.002, 0.001, 0.003]), rotation_from_rpy(0.2, 0.1, 0.0)
    q_loc = quaternion_from_rotation(R_loc)
    R_com = R_link @ R_loc
    arm = R_link @ p_loc
    # each wheel's link frame is R_link in a world where the plain wheel's is identity:
    # the plain wheel's axle y is this wheel's z (R_link z = world y)
    links = np.hstack([c + arm, np.tile(quaternion_from_rotation(R_com), (4, 1)),
                       v + np.cross(w, arm), w])
    turned = WheelContact(model, terrain, n_wheels=4, axles=np.tile([0.0, 0.0, 1.0], (4, 1)))
    turned.set_inertial_frames(np.tile(p_loc, (4, 1)), np.tile(q_loc, (4, 1)))
    turned.compute(links)
    np.testing.assert_allclose(turned.centre, c, atol=1e-12)
    np.testing.assert_allclose(turned.kin, plain.kin, atol=1e-9)
    np.testing.assert_allclose(turned.force, plain.force, atol=1e-6)
    np.testing.assert_allclose(turned.torque, plain.torque, atol=1e-6)
    assert np.all(turned.kin[:, OMEGA] == pytest.approx(1.2))   # w . axle (world y)


def test_a_base_footprint_root_is_turned_round_at_base_link(tmp_path: Path) -> None:
    rover = sim_rover(str(write_rover(tmp_path, "footprint")))
    u = parse_urdf(rover.urdf)
    assert u.roots == ("base_link",)
    # every link keeps its frame: base_footprint FOOTPRINT_Z below base_link, the laser
    # 0.4 m above base_footprint and 0.1 m ahead
    np.testing.assert_allclose(u.pose_in("base_link", "base_footprint")[:3, 3],
                               [0.0, 0.0, -FOOTPRINT_Z], atol=1e-12)
    np.testing.assert_allclose(u.pose_in("base_link", "laser")[:3, 3],
                               [0.1, 0.0, 0.4 - FOOTPRINT_Z], atol=1e-12)
    # massless links (no <inertial>, the URDF spec) are given the simulator's negligible
    # mass (sim_bridge.rover.SIM_MASSLESS_MASS, 1 g), not pybullet's silent 1 kg
    masses = {link.name: link.inertial.mass for link in u.links.values()
              if link.inertial is not None}
    assert masses["base_footprint"] == pytest.approx(SIM_MASSLESS_MASS)
    assert masses["laser"] == pytest.approx(SIM_MASSLESS_MASS)


def test_reroot_inverts_a_turned_origin() -> None:
    text = ('<robot name="r"><link name="root"/><link name="base_link"/><link name="cam"/>'
            '<joint name="a" type="fixed"><parent link="root"/><child link="base_link"/>'
            '<origin xyz="0.1 -0.2 0.3" rpy="0.3 -0.2 1.1"/></joint>'
            '<joint name="b" type="fixed"><parent link="root"/><child link="cam"/>'
            '<origin xyz="0.5 0 0.2" rpy="0 0.4 0"/></joint></robot>')
    before, after = parse_urdf(text), parse_urdf(reroot_urdf(text, "base_link"))
    assert after.roots == ("base_link",)
    for link in ("root", "cam"):
        np.testing.assert_allclose(after.pose_in("base_link", link),
                                   before.pose_in("base_link", link), atol=1e-12)


def test_the_body_is_base_link_under_a_footprint(driven) -> None:
    _, start_ref, ref = driven["y"]
    _, start, s = driven["footprint"]
    # /odom is base_link's: the same start pose and the same run as without the root
    np.testing.assert_allclose(start.position, start_ref.position, atol=1e-9)
    np.testing.assert_allclose(s.position, ref.position, atol=1e-3)
    np.testing.assert_allclose(s.orientation, ref.orientation, atol=1e-4)


def test_a_movable_joint_above_base_link_is_refused(tmp_path: Path) -> None:
    with pytest.raises(DomainError, match="base_joint"):
        sim_rover(str(write_rover(tmp_path, "footprint_revolute")))


def test_a_turned_base_inertial_frame_leaves_base_link_level(tmp_path: Path) -> None:
    # pybullet's base pose is its inertial frame's, turned onto the principal axes (here
    # an rpy and an off-diagonal ixy): the state must still be base_link's, level at start
    path = write_rover(tmp_path, "y")
    urdf = path.with_suffix(".urdf")
    urdf.write_text(urdf.read_text().replace(
        '<origin xyz="0 0 0.05" rpy="0 0 0"/><mass value="20.0"/>'
        '<inertia ixx="0.3" ixy="0"',
        '<origin xyz="0.01 0 0.05" rpy="0 0 0.4"/><mass value="20.0"/>'
        '<inertia ixx="0.3" ixy="0.05"'))
    rover = sim_rover(str(path))
    with SimWorld(SimConfig(terrain="flat", rover=rover)) as w:
        assert w._inertial_rot is not None          # pybullet did turn the frame
        s = w.state()
    np.testing.assert_allclose(s.orientation, [0.0, 0.0, 0.0, 1.0], atol=1e-9)
    assert s.position[0] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("name", ["eldorado2", "rocker_bogie6", "skid4"])
def test_the_shipped_rovers_take_the_unchanged_path(name: str) -> None:
    # the conditions under which the change is a pure refactor for them (measured
    # bit-identical over 2000 steps on the bumped terrain): axles (0, 1, 0), rooted at
    # base_link (the URDF text unchanged), wheel inertial frames at the link origin
    model = load_rover_file(config_dir() / "rovers" / f"{name}.yaml")
    rover = sim_rover(name)
    np.testing.assert_array_equal(rover.wheel_axes, np.tile([0.0, 1.0, 0.0],
                                                            (rover.n_wheels, 1)))
    assert model.urdf.roots == (model.base_link,)
    assert reroot_urdf(rover.urdf, model.base_link) is rover.urdf
    with SimWorld(SimConfig(terrain="flat", rover=rover)) as w:
        assert np.all(w.contact._offsets == 0.0)


@pytest.mark.slow             # a closed loop through the controller graph
def test_mirrored_axles_drive_forward_through_the_controller(tmp_path: Path) -> None:
    # the whole chain: the general kinematics (heading s x z from each spin axis), the
    # slip estimator and the mux give the right-side wheels (axis -y) negative joint
    # speeds, and M3 holds v_d (5 %) on flat ground
    path = write_rover(tmp_path, "mixed")
    spec = RunSpec(terrain="flat", method="M3", rover=str(path), v_d=0.2, x_end=1.6,
                   x_from=0.6, x_to=1.5, t_limit=20.0,
                   domain_id=int(os.environ["ROS_DOMAIN_ID"]))
    r = run_closed_loop(spec.placed(bag=str(tmp_path / "mixed.mcap")))
    assert r.ok, (r.status, r.error, r.final_x)
    assert r.metrics.mean_speed == pytest.approx(0.2, rel=0.05)


@pytest.mark.parametrize("pattern", ["y", "z", "-y", "mixed"])
def test_the_bag_tools_know_which_wheels_are_mirrored(tmp_path: Path, pattern: str) -> None:
    # the offline slip turns a mirrored wheel's joint speed (axle -y: negative while
    # driving forward) into its forward rolling speed by its spin sign
    from slipctl.core.offline.urdf_wheels import description_from_urdf, rover_description

    path = write_rover(tmp_path, pattern)
    signs = list(FORWARD[pattern])
    np.testing.assert_array_equal(rover_description(load_rover_file(path)).spin_signs, signs)
    desc = description_from_urdf(path.with_suffix(".urdf").read_text())
    np.testing.assert_array_equal(desc.spin_signs, signs)
