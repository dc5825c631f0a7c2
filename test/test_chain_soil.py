"""Rough ground in ``bag soil``: the slips through the joint chain and the 3D loads
(slipctl.core.offline.chain_slip, slipctl.core.soil.chain_loads)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slipctl.core.kinematics.general import ChainKinematics
from slipctl.core.offline.chain_slip import ChainSlipError, chain_travel
from slipctl.core.rover.rover_file import default_rover
from slipctl.core.soil.chain_loads import (
    ChainLoadError,
    ChainLoads,
    contact_geometry,
    contact_spread,
    ground_normals,
)
from slipctl.core.terrain.heightfield import Heightfield

G = 9.81


@pytest.fixture(scope="module")
def rover():  # type: ignore[no-untyped-def]
    return default_rover()


def _level(n: int, J: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return np.tile(np.eye(3), (n, 1, 1)), np.zeros((n, 3)), np.zeros((n, J))


def test_a_turning_rocker_turns_its_wheels_and_moves_their_centres(rover) -> None:  # type: ignore[no-untyped-def]
    table = rover.joint_table()
    kin = ChainKinematics(table)
    R, v, q = _level(1, table.n_joints)
    q_dot = np.zeros((1, table.n_joints))
    rate = 0.2
    q_dot[0, table.names.index("rocker_left_joint")] = rate
    tr = chain_travel(kin, R, v, np.zeros((1, 3)), q, q_dot)
    # the rocker's axis is the wheels' (+y): the left wheels' links turn at its rate, the
    # right ones not at all
    assert tr.link_spin[0].tolist() == pytest.approx([rate, rate, 0.0, 0.0], abs=1e-12)
    # wheel 1 sits (0.25, 0, -0.2) m from the pivot: omega y x r = rate (-0.2, 0, -0.25),
    # all of it across the axle: |v| = rate * hypot(0.2, 0.25), backwards (x < 0)
    assert tr.v_travel[0, 0] == pytest.approx(-rate * math.hypot(0.2, 0.25), rel=1e-9)
    assert tr.v_travel[0, 2] == pytest.approx(0.0, abs=1e-12)
    # a body pitching at the same rate turns every wheel's link, and drives forward:
    # the travel at 0.1 m/s less the pitch's lever (-0.2 m below the body: +0.2 * rate)
    w = np.array([[0.0, rate, 0.0]])
    tr = chain_travel(kin, R, np.array([[0.1, 0.0, 0.0]]), w, q, np.zeros_like(q))
    assert tr.link_spin[0] == pytest.approx([rate] * 4, abs=1e-12)
    assert tr.v_lon[0] == pytest.approx([0.1 - 0.2 * rate] * 4, rel=1e-9)


def test_chain_travel_refuses_mismatched_shapes(rover) -> None:  # type: ignore[no-untyped-def]
    table = rover.joint_table()
    R, v, q = _level(2, table.n_joints)
    with pytest.raises(ChainSlipError, match="q has shape"):
        chain_travel(ChainKinematics(table), R, v, v, q[:, :3], q)


def test_level_ground_loads_share_the_weight_by_the_centre_of_mass(rover) -> None:  # type: ignore[no-untyped-def]
    table = rover.joint_table()
    R, _, q = _level(1, table.n_joints)
    travel = np.tile([1.0, 0.0, 0.0], (1, 4, 1))
    geo = contact_geometry(rover, R, q, travel)
    # no soil forces (unknown slips): the 40 kg rover's centre of mass is midway between
    # its symmetric axles and sides, so every wheel carries a quarter: 98.1 N
    W = ChainLoads(rover.wheel, rover.soil).wheel_loads(geo, np.full((1, 4), np.nan))
    assert W[0] == pytest.approx([40.0 * G / 4] * 4, rel=1e-9)


def test_a_slope_carries_the_weight_s_normal_component(rover) -> None:  # type: ignore[no-untyped-def]
    table = rover.joint_table()
    a = math.radians(10.0)
    # nose up 10 deg about the body y axis (uphill along +x)
    Ry = np.array([[math.cos(a), 0.0, -math.sin(a)], [0.0, 1.0, 0.0],
                   [math.sin(a), 0.0, math.cos(a)]])
    R = Ry[None]
    q = np.zeros((1, table.n_joints))
    travel = np.tile(Ry[:, 0], (1, 4, 1))
    geo = contact_geometry(rover, R, q, travel)
    W = ChainLoads(rover.wheel, rover.soil).wheel_loads(geo, np.full((1, 4), np.nan))
    # the force balance along the body z: sum N = m g cos(10 deg) = 386.4 N
    assert float(W.sum()) == pytest.approx(40.0 * G * math.cos(a), rel=1e-9)
    # driving (slip 0.3 on the rover's soil): the pulls at the wheel centres, below the
    # centre of mass, pitch the nose up and move load to the rear wheels 2 and 3; the
    # sides stay equal
    W = ChainLoads(rover.wheel, rover.soil).wheel_loads(geo, np.full((1, 4), 0.3))
    assert W[0, 1] > 1.02 * W[0, 0]
    assert W[0, 1] == pytest.approx(W[0, 2], rel=1e-9)
    assert W[0, 0] == pytest.approx(W[0, 3], rel=1e-9)


def test_contact_spread_is_zero_on_one_plane_and_the_angle_under_one_wheel() -> None:
    flat = np.tile([1.0, 0.0, 0.0], (1, 4, 1))
    assert contact_spread(flat) == pytest.approx([0.0])
    bump = flat.copy()
    a = math.radians(5.0)
    bump[0, 0] = [math.cos(a), 0.0, math.sin(a)]       # wheel 1 climbs a 5 deg face
    assert contact_spread(bump) == pytest.approx([a])


def test_contact_geometry_refuses_mismatched_shapes(rover) -> None:  # type: ignore[no-untyped-def]
    R = np.tile(np.eye(3), (2, 1, 1))
    with pytest.raises(ChainLoadError, match="travel_dir"):
        contact_geometry(rover, R, np.zeros((2, rover.joint_table().n_joints)),
                         np.zeros((2, 3, 3)))


def _side_plane(a: float) -> Heightfield:
    """A plane rising along +y at angle ``a`` [rad] (z = y tan a), 2 cm grid."""
    x, y = np.arange(-1.0, 1.0001, 0.02), np.arange(-1.0, 1.0001, 0.02)
    H = np.tile(y[:, None] * math.tan(a), (1, len(x)))
    return Heightfield(H, x0=-1.0, y0=-1.0, dx=0.02, dy=0.02, name="side")


def test_ground_normals_are_the_map_s_under_each_wheel(rover) -> None:  # type: ignore[no-untyped-def]
    table = rover.joint_table()
    a = math.radians(15.0)
    R, pos, q = _level(2, table.n_joints)
    pos[1, 0] = 0.3
    n = ground_normals(rover, _side_plane(a), pos, R, q)
    # a plane's normal everywhere: (0, -sin a, cos a), the gradient's (0, tan a) turned up
    assert n.shape == (2, 4, 3)
    assert n.reshape(-1, 3) == pytest.approx(
        np.tile([0.0, -math.sin(a), math.cos(a)], (8, 1)), abs=1e-12)
    pos[1, 0] = np.nan                       # an unknown pose: no normals
    assert np.all(np.isnan(ground_normals(rover, _side_plane(a), pos, R, q)[1]))
    with pytest.raises(ChainLoadError, match="position"):
        ground_normals(rover, _side_plane(a), pos[:, :2], R, q)


def test_a_ground_tilted_across_the_axles_carries_the_weight_s_normal_component(
        rover) -> None:  # type: ignore[no-untyped-def]
    table = rover.joint_table()
    a = math.radians(15.0)
    R, pos, q = _level(1, table.n_joints)
    travel = np.tile([1.0, 0.0, 0.0], (1, 4, 1))
    normals = ground_normals(rover, _side_plane(a), pos, R, q)
    loads = ChainLoads(rover.wheel, rover.soil)
    unknown = np.full((1, 4), np.nan)                 # no soil forces
    # the travel's rule: the normal in the wheels' plane, vertical under a level body:
    # the wheels carry the whole weight, 392.4 N
    W0 = loads.wheel_loads(contact_geometry(rover, R, q, travel), unknown)
    assert float(W0.sum()) == pytest.approx(40.0 * G, rel=1e-9)
    # on the map's normals (the ground tilted 15 deg across the axles under the level
    # body): the normal forces along (0, -sin a, cos a) and the lateral ones along
    # (0, cos a, sin a) balance the weight; along the normal: sum N = m g cos a = 379.0 N
    W = loads.wheel_loads(contact_geometry(rover, R, q, travel, ground_normals=normals),
                          unknown)
    assert float(W.sum()) == pytest.approx(40.0 * G * math.cos(a), rel=1e-9)
    with pytest.raises(ChainLoadError, match="ground_normals"):
        contact_geometry(rover, R, q, travel, ground_normals=normals[:, :3])
