"""Terramechanics contact (sim_bridge.contact): geometry, wheel-frame kinematics, forces.

Pure computation: synthetic wheel poses, no pybullet.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from sim_bridge.contact import ContactParams, WheelContact
from slipctl.core.kinematics.rotations import rotation_from_quaternion
from slipctl.core.rover.rover_file import default_rover
from slipctl.core.terrain.heightfield import Grid, flat, slope
from slipctl.core.terramechanics.slip import slip_ratio
from slipctl.core.terramechanics.wheel import WheelSoilModel
from slipctl.core.validation import ParameterError

ROVER = default_rover()
MODEL = WheelSoilModel(ROVER.wheel, ROVER.soil)
R, RS = ROVER.wheel.r, ROVER.wheel.r_s
GRID = Grid(x_min=-2.0, x_max=2.0, y_min=-2.0, y_max=2.0, resolution=0.02)


def _links(pos: np.ndarray, quat: np.ndarray, vel: np.ndarray, w: np.ndarray) -> np.ndarray:
    out = np.zeros((4, 13))
    out[:, 0:3], out[:, 3:7], out[:, 7:10], out[:, 10:13] = pos, quat, vel, w
    return out


def _yaw_quat(yaw: float) -> np.ndarray:
    return np.array([0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)])


def _contact(terrain=None, params: ContactParams | None = None) -> WheelContact:
    return WheelContact(MODEL, terrain or flat(GRID), params or ContactParams())


def test_quaternion_matrix_is_a_rotation() -> None:
    q = np.array([0.1, -0.3, 0.2, 0.9])
    q /= np.linalg.norm(q)
    M = rotation_from_quaternion(*q)
    np.testing.assert_allclose(M @ M.T, np.eye(3), atol=1e-12)
    assert float(np.linalg.det(M)) == pytest.approx(1.0)
    # 90 deg about z maps x to y
    R90 = rotation_from_quaternion(*_yaw_quat(math.pi / 2))
    np.testing.assert_allclose(R90 @ [1, 0, 0], [0, 1, 0], atol=1e-12)


def test_sinkage_entrance_angle_and_forces_on_flat_ground() -> None:
    c = _contact()
    sink = np.array([0.0, 0.005, 0.02, -0.01])  # [m]; the last wheel is in the air
    pos = np.c_[np.zeros(4), np.arange(4) * 0.5 - 0.75, R - sink]
    v, omega = 0.05, 0.05 / (RS * 0.8)  # slip 0.2 by Eq. 3
    c.compute(_links(pos, _yaw_quat(0.0), [v, 0, 0], [0, omega, 0]))
    want_t1 = np.where(sink > 0, np.arccos(1 - np.maximum(sink, 0) / R), 0.0)
    np.testing.assert_allclose(c.theta1, want_t1, atol=1e-12)
    np.testing.assert_allclose(c.kin[:, 4], sink, atol=1e-12)
    np.testing.assert_allclose(c.slip, slip_ratio(v, omega, RS), atol=1e-12)
    assert c.slip[0] == pytest.approx(0.2)
    f = MODEL.forces(want_t1, 0.2, 0.0)
    # applied world force: F_N up, F_DP forward (+x), M_R about -y (resisting the spin)
    np.testing.assert_allclose(c.force[:, 2], f.F_N, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(c.force[:, 0], f.F_DP, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(c.force[:, 1], 0.0, atol=1e-12)
    np.testing.assert_allclose(c.torque[:, 1], -f.M_R, rtol=1e-12, atol=1e-12)
    assert np.all(c.force[3] == 0.0) and np.all(c.torque[3] == 0.0)
    assert c.force[2, 0] > 0.0 and c.torque[2, 1] < 0.0
    # the wheel-frame wrench: (F_DP, F_L, F_N, 0, -M_R, 0)
    np.testing.assert_allclose(c.wrench[2], [f.F_DP[2], 0, f.F_N[2], 0, -f.M_R[2], 0],
                               atol=1e-12)


def test_reverse_travel_is_the_mirror_image() -> None:
    c = _contact()
    pos = np.c_[np.zeros(4), np.arange(4) * 0.5, np.full(4, R - 0.015)]
    omega, v = 1.5, 0.1
    c.compute(_links(pos, _yaw_quat(0.0), [v, 0, 0], [0, omega, 0]))
    fwd_force, fwd_torque, fwd_slip = c.force.copy(), c.torque.copy(), c.slip.copy()
    c.compute(_links(pos, _yaw_quat(0.0), [-v, 0, 0], [0, -omega, 0]))
    np.testing.assert_allclose(c.slip, fwd_slip, atol=1e-15)
    np.testing.assert_allclose(c.force[:, 0], -fwd_force[:, 0], atol=1e-12)
    np.testing.assert_allclose(c.force[:, 2], fwd_force[:, 2], atol=1e-12)
    np.testing.assert_allclose(c.torque[:, 1], -fwd_torque[:, 1], atol=1e-12)


def test_skid_and_lateral_slip_are_resisted() -> None:
    c = _contact()
    pos = np.c_[np.zeros(4), np.arange(4) * 0.5, np.full(4, R - 0.015)]
    # locked wheel sliding forward: s = -1, drawbar pull opposes the motion
    c.compute(_links(pos, _yaw_quat(0.0), [0.1, 0, 0], [0, 0, 0]))
    assert c.slip[0] == pytest.approx(-1.0 + 1e-9)
    assert np.all(c.force[:, 0] < 0.0)
    # sideways velocity: beta = atan(v_y/v_x) > 0, lateral force towards -y
    c.compute(_links(pos, _yaw_quat(0.0), [0.1, 0.02, 0], [0, 0.1 / RS, 0]))
    assert c.kin[0, 5] == pytest.approx(math.atan(0.2))
    f = MODEL.forces(c.theta1, c.slip, math.atan(0.2))
    assert np.all(f.F_L < 0.0)
    np.testing.assert_allclose(c.force[:, 1], f.F_L, rtol=1e-12)


def test_steered_wheel_frame_follows_the_axle() -> None:
    c = _contact()
    pos = np.c_[np.zeros(4), np.arange(4) * 0.5, np.full(4, R - 0.015)]
    # wheel yawed +90 deg: axle along -x, forward along +y
    c.compute(_links(pos, _yaw_quat(math.pi / 2), [0, 0.1, 0], [-0.1 / RS / 0.9, 0, 0]))
    np.testing.assert_allclose(c.frame[0, 0], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(c.frame[0, 1], [-1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(c.frame[0, 3], [-1, 0, 0], atol=1e-12)
    assert c.slip[0] == pytest.approx(0.1)
    assert c.force[0, 1] > 0.0 and abs(c.force[0, 0]) < 1e-12


@pytest.mark.parametrize("deg", [9.0, 12.0])
def test_sinkage_is_measured_along_the_slope_normal(deg: float) -> None:
    a = math.radians(deg)
    t = slope(a, x_start=-5.0, blend=0.0, grid=GRID)  # the whole grid is sloped
    c = _contact(t)
    x = np.array([-1.0, -0.2, 0.4, 1.1])
    n = np.array([-math.sin(a), 0.0, math.cos(a)])
    ground = t.height(x, 0.0)
    # wheel centres at distance r - 0.012 from the slope plane, along its normal
    pos = np.c_[x, np.zeros(4), ground] + (R - 0.012) * n
    c.compute(_links(pos, _yaw_quat(0.0), [0, 0, 0], [0, 0, 0]))
    np.testing.assert_allclose(c.kin[:, 4], 0.012, atol=1e-12)
    np.testing.assert_allclose(c.frame[:, 2], [n] * 4, atol=1e-12)
    np.testing.assert_allclose(c.frame[:, 0], [[math.cos(a), 0, math.sin(a)]] * 4, atol=1e-12)
    # at standstill only the normal force acts, along the slope normal
    f_n = MODEL.forces(c.theta1, 0.0).F_N
    np.testing.assert_allclose(c.force, f_n[:, None] * n, atol=1e-10)


def test_standstill_blend_and_normal_damping() -> None:
    p = ContactParams(v_eps=0.02, c_n=200.0, c_t=2000.0)
    c = _contact(params=p)
    pos = np.c_[np.zeros(4), np.arange(4) * 0.5, np.full(4, R - 0.015)]
    t1 = math.acos(1 - 0.015 / R)
    f0 = MODEL.forces(t1, 0.0, 0.0)
    # exact rest: no tangential force at all (the model alone gives F_DP(s=0) = -0.36 N here)
    assert abs(float(f0.F_DP)) > 0.1
    c.compute(_links(pos, _yaw_quat(0.0), [0, 0, 0], [0, 0, 0]))
    np.testing.assert_array_equal(c.force[:, :2], 0.0)
    np.testing.assert_array_equal(c.torque, 0.0)
    np.testing.assert_allclose(c.force[:, 2], float(f0.F_N))
    # sinking at 1 cm/s: F_N grows by c_n * 0.01 = 2 N; creeping at 1 mm/s (blend
    # k = smoothstep(0.05) = 0.00725): mostly the tangential damper, -c_t*v = -2 N
    c.compute(_links(pos, _yaw_quat(0.0), [0.001, 0, -0.01], [0, 0, 0]))
    k = 0.05**2 * (3 - 2 * 0.05)
    f_skid = MODEL.forces(t1, -0.05, 0.0)  # regularised slip -v/v_eps = -0.05
    np.testing.assert_allclose(c.force[:, 2], float(f_skid.F_N) + 2.0, rtol=1e-12)
    np.testing.assert_allclose(c.slip, -0.05, atol=1e-12)
    np.testing.assert_allclose(c.force[:, 0], k * float(f_skid.F_DP) - (1 - k) * 2.0,
                               rtol=1e-9)
    # above v_eps: pure terramechanics, no damping
    c.compute(_links(pos, _yaw_quat(0.0), [0.05, 0, 0], [0, 0.05 / RS / 0.9, 0]))
    np.testing.assert_allclose(c.force[:, 0], float(MODEL.forces(t1, 0.1, 0.0).F_DP),
                               rtol=1e-12)
    # pulling out of the soil never makes the soil pull: F_N >= 0
    c.compute(_links(pos, _yaw_quat(0.0), [0, 0, 5.0], [0, 0, 0]))
    np.testing.assert_array_equal(c.force[:, 2], 0.0)


def test_bad_contact_params_are_refused() -> None:
    with pytest.raises(ParameterError, match=r"contact\.v_eps"):
        ContactParams(v_eps=0.0)
    with pytest.raises(ParameterError, match=r"contact\.c_n"):
        ContactParams(c_n=-1.0)


def test_contact_maths_import_neither_pybullet_nor_rclpy() -> None:
    code = ("import sys, slipctl.core.terrain.heightfield, sim_bridge.contact, "
            "sim_bridge.meshes; "
            "bad = [m for m in ('pybullet', 'rclpy') if m in sys.modules]; "
            "sys.exit(1 if bad else 0)")
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0
