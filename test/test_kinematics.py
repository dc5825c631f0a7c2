"""Kinematic tree (Eq. 14-15), wheel-terrain frame (Eq. 16-17), inverse kinematics (Eq. 18)."""

from __future__ import annotations

import numpy as np
import pytest

from slipctl.core.kinematics.inverse import body_command_twist, inverse_kinematics
from slipctl.core.kinematics.rotations import (
    KinematicsError,
    body_twist_to_odom,
    rot_x,
    rot_y,
    rotation_from_quaternion,
    rotation_from_rpy,
    rpy_from_rotation,
)
from slipctl.core.kinematics.tree import (
    NormalMethod,
    azimuth,
    estimate_contact_normals,
    to_wheel_terrain,
    wheel_centre_velocities,
    wheel_centres,
    wheel_centres_body,
    wheel_forward_axes,
    wheel_terrain_frame,
    wheel_terrain_velocities,
)
from slipctl.core.rover.preset import RoverGeometry, load_rover
from test.geom import on_plane
from test.support.rpy_rates import angular_velocity_from_rpy_rates

GEOM = RoverGeometry(l=0.25, d=0.22, h=0.20)


def _paper_A(A: float, B: float, C: float, phi: float) -> np.ndarray:
    """The paper's closed form of A_wi (Eq. 17), transcribed literally except X2.

    The printed X2 = sqrt(X3 * [...]) is dimensionally inconsistent (the bracket
    equals X1^2, and the second column is n x x_unnorm of length X3*X1); it agrees
    with X2 = X3*X1 only for a unit normal, which is what we pass here.
    """
    t = np.tan(phi)
    X1 = np.sqrt(C**2 * (1 + t**2) + (A + B * t) ** 2)
    X3 = np.sqrt(A**2 + B**2 + C**2)
    X2 = np.sqrt(X3 * (A**2 + C**2 + 2 * A * B * t + (B**2 + C**2) * t**2))
    return np.array([
        [C / X1, (-A * B - (B**2 + C**2) * t) / X2, A / X3],
        [C * t / X1, (C**2 + A**2 + A * B * t) / X2, B / X3],
        [(-A - B * t) / X1, (A * C * t - B * C) / X2, C / X3],
    ])


@pytest.mark.parametrize("normal", [(0.0, 0.0, 1.0), (0.2, -0.1, 0.97), (-0.4, 0.3, 0.8)])
@pytest.mark.parametrize("phi", [0.0, 0.4, -1.1, 1.4])
def test_terrain_frame_matches_paper_closed_form(normal: tuple[float, float, float],
                                                 phi: float) -> None:
    n = np.asarray(normal) / np.linalg.norm(normal)
    A = wheel_terrain_frame(n, phi)
    np.testing.assert_allclose(A, _paper_A(*n, phi), atol=1e-12)
    # Eq. 17 componentwise: wv = A^T v
    v = np.array([0.3, -0.2, 0.05])
    np.testing.assert_allclose(to_wheel_terrain(A, v), _paper_A(*n, phi).T @ v, atol=1e-12)


def test_terrain_frame_is_a_rotation_with_normal_z_and_heading_x() -> None:
    n = np.array([0.3, 0.2, 0.9])
    phi = 2.5  # cos(phi) < 0: the paper's tan form would flip x; ours keeps the heading
    A = wheel_terrain_frame(n, phi)
    np.testing.assert_allclose(A.T @ A, np.eye(3), atol=1e-12)
    assert np.linalg.det(A) == pytest.approx(1.0)
    np.testing.assert_allclose(A[:, 2], n / np.linalg.norm(n), atol=1e-12)
    assert azimuth(A[:, 0]) == pytest.approx(phi)
    assert A[:, 0] @ n == pytest.approx(0.0, abs=1e-12)


def test_terrain_frame_rejects_degenerate_normal() -> None:
    with pytest.raises(KinematicsError, match="degenerate"):
        wheel_terrain_frame([0.0, 0.0, 0.0], 0.0)


def test_rotations_roundtrip() -> None:
    R = rotation_from_rpy(0.1, -0.2, 2.0)
    assert rpy_from_rotation(R) == pytest.approx((0.1, -0.2, 2.0))
    # quaternion of a rotation by a about z: (0, 0, sin(a/2), cos(a/2))
    a = 0.7
    np.testing.assert_allclose(rotation_from_quaternion(0, 0, np.sin(a / 2), np.cos(a / 2)),
                               rotation_from_rpy(0, 0, a), atol=1e-12)
    with pytest.raises(KinematicsError):
        rotation_from_quaternion(0, 0, 0, 0)


def test_fk_zero_angles_matches_preset_offsets() -> None:
    geom = load_rover().geometry
    np.testing.assert_allclose(wheel_centres_body(geom, (0.0, 0.0)), geom.wheel_offsets())


def test_fk_rocker_sign() -> None:
    # q_left > 0 (about +y) lowers wheel 1 (front) and raises wheel 2 (rear):
    # z1 = -l sin q - h cos q
    q = 0.2
    c = wheel_centres_body(GEOM, (q, 0.0))
    assert c[0, 2] == pytest.approx(-GEOM.l * np.sin(q) - GEOM.h * np.cos(q))
    assert c[1, 2] == pytest.approx(GEOM.l * np.sin(q) - GEOM.h * np.cos(q))
    np.testing.assert_allclose(c[2:], GEOM.wheel_offsets()[2:])


def _trajectory(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A smooth 6-DOF body motion with rocker motion (position, rpy, q)."""
    p = np.array([0.3 * t + 0.1 * t**2, -0.2 * t, 0.05 * np.sin(t)])
    rpy = np.array([0.15 + 0.2 * np.sin(1.3 * t), -0.1 + 0.3 * t, 0.5 + 0.8 * t])
    ql = 0.1 + 0.4 * np.sin(2.0 * t)
    q = np.array([ql, -ql + 0.05 * t])
    return p, rpy, q


def test_wheel_velocities_match_numerical_fk_derivative() -> None:
    t, h = 0.37, 1e-6
    _p, rpy, q = _trajectory(t)
    num = (wheel_centres(GEOM, *_pose(t + h)) - wheel_centres(GEOM, *_pose(t - h))) / (2 * h)
    pp, rp, qp = _trajectory(t + h)
    pm, rm, qm = _trajectory(t - h)
    v0 = (pp - pm) / (2 * h)
    w0 = angular_velocity_from_rpy_rates(rpy, (rp - rm) / (2 * h))
    q_dot = (qp - qm) / (2 * h)
    R = rotation_from_rpy(*rpy)
    ana = wheel_centre_velocities(GEOM, R, q, v0, w0, q_dot)
    np.testing.assert_allclose(ana, num, atol=1e-7)
    # without the rocker term the answer must differ (the test can fail)
    assert np.max(np.abs(wheel_centre_velocities(GEOM, R, q, v0, w0) - num)) > 1e-2


def _pose(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    p, rpy, q = _trajectory(t)
    return p, rotation_from_rpy(*rpy), q


def test_angular_velocity_from_rpy_rates_matches_rotation_derivative() -> None:
    rpy, rates, h = np.array([0.3, -0.2, 1.0]), np.array([0.5, -0.4, 0.9]), 1e-6
    dR = (rotation_from_rpy(*(rpy + h * rates)) - rotation_from_rpy(*(rpy - h * rates))) / (2 * h)
    W = dR @ rotation_from_rpy(*rpy).T          # skew(omega)
    np.testing.assert_allclose(angular_velocity_from_rpy_rates(rpy, rates),
                               [W[2, 1], W[0, 2], W[1, 0]], atol=1e-8)



@pytest.mark.parametrize("method", list(NormalMethod))
def test_normals_exact_on_a_plane(method: NormalMethod) -> None:
    n = np.array([0.25, -0.15, 0.95])
    n /= np.linalg.norm(n)
    R = on_plane(n, 0.8)
    c = wheel_centres(GEOM, [1.0, 2.0, 0.3], R, (0.0, 0.0))
    np.testing.assert_allclose(estimate_contact_normals(c, R, method), np.tile(n, (4, 1)),
                               atol=1e-12)


def _standing_on(z_targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Attitude and rocker angles (differential: q_right = -q_left) that put the wheel
    centres at heights ``z_targets`` (4,) [m] above the body origin's ground point."""
    from scipy.optimize import fsolve

    def res(x: np.ndarray) -> np.ndarray:
        roll, pitch, z0, ql = x
        c = wheel_centres(GEOM, [0.0, 0.0, z0], rotation_from_rpy(roll, pitch, 0.0), (ql, -ql))
        return np.asarray(c[:, 2] - z_targets)

    roll, pitch, z0, ql = fsolve(res, np.array([0.0, 0.0, GEOM.h, 0.0]), xtol=1e-13)
    R = rotation_from_rpy(roll, pitch, 0.0)
    return wheel_centres(GEOM, [0.0, 0.0, z0], R, (ql, -ql)), R


def test_triangle_normals_on_a_bump_under_wheel_1() -> None:
    # Wheel 1 on a 6 cm step, wheels 2-4 on flat ground: the true normals under 2-4
    # are z.  Wheel 3's triangle (3, 4, 2) lies on the ground: exact.  Wheel 1's
    # triangle (1, 2, 4) rises towards wheel 1 (front-left), so its normal leans back
    # and right (n_x < 0, n_y < 0): a chord slope, not the step's local normal.
    c, R = _standing_on(np.array([0.06, 0.0, 0.0, 0.0]))
    np.testing.assert_allclose(c[1:, 2], 0.0, atol=1e-9)
    tri = estimate_contact_normals(c, R, NormalMethod.TRIANGLE)
    np.testing.assert_allclose(tri[2], [0.0, 0.0, 1.0], atol=1e-9)
    assert tri[0, 0] < -0.05 and tri[0, 1] < -0.05
    plane = estimate_contact_normals(c, R, NormalMethod.PLANE)
    np.testing.assert_allclose(plane, np.tile(plane[0], (4, 1)))
    assert plane[2, 2] < 1.0 - 1e-4            # the single plane is wrong under wheel 3
    with pytest.raises(KinematicsError, match="attitude"):
        estimate_contact_normals(c, None, NormalMethod.BODY)
    with pytest.raises(ValueError, match=r"'flat'.*body, plane, triangle"):
        NormalMethod.parse("flat")
    assert NormalMethod.parse(" Plane ") is NormalMethod.PLANE


def test_ik_flat_ground_turn_closed_form() -> None:
    # Level body on flat ground, v along x, yaw rate w: wheel i at (x_i, y_i) moves at
    # (v - w y_i, w x_i); delta_i = atan(w x_i / (v - w y_i)), v_i = its norm.
    v, w = 0.2, 0.3
    R = np.eye(3)
    v0, w0 = body_command_twist(v, w, R)
    ik = inverse_kinematics(GEOM, R, (0.0, 0.0), v0, w0)
    xy = GEOM.wheel_offsets()[:, :2]
    vx, vy = v - w * xy[:, 1], w * xy[:, 0]
    np.testing.assert_allclose(ik.delta, np.arctan(vy / vx), atol=1e-12)
    np.testing.assert_allclose(ik.v, np.hypot(vx, vy), atol=1e-12)
    np.testing.assert_allclose(ik.delta_plane, ik.delta, atol=1e-12)


def test_ik_reverse_keeps_steering_small_and_speed_negative() -> None:
    R = np.eye(3)
    v0, w0 = body_command_twist(-0.2, 0.3, R)
    ik = inverse_kinematics(GEOM, R, (0.0, 0.0), v0, w0)
    assert np.all(ik.v < 0.0)
    assert np.all(np.abs(ik.delta) < np.pi / 2)


def test_ik_straight_on_tilted_plane_is_unsteered_at_v_c() -> None:
    # Body parallel to a tilted plane moving along its x axis: every wheel rolls
    # straight at v_c in its wheel-terrain frame, no normal velocity.
    n = np.array([0.3, 0.2, 0.93])
    R = on_plane(n / np.linalg.norm(n), 0.4)
    v0, w0 = body_command_twist(0.15, 0.0, R)
    ik = inverse_kinematics(GEOM, R, (0.0, 0.0), v0, w0)
    np.testing.assert_allclose(ik.v, 0.15, atol=1e-12)
    np.testing.assert_allclose(ik.delta, 0.0, atol=1e-12)
    np.testing.assert_allclose(ik.v_terrain[:, 2], 0.0, atol=1e-12)
    # the paper's horizontal command loses the vertical component: v_i = v_c cos(slope)
    # along the fall line... here only checked to be smaller
    v0h, w0h = body_command_twist(0.15, 0.0, R, horizontal=True)
    assert np.all(inverse_kinematics(GEOM, R, (0.0, 0.0), v0h, w0h).v < 0.15)


@pytest.mark.parametrize("t", [0.2, 0.9])
def test_ik_matches_numerical_fk_on_tilted_terrain_with_rocker_motion(t: float) -> None:
    # Numerical wheel-centre velocities (finite differences of the FK), projected into
    # plane frames of given normals: the IK steering must point each wheel along that
    # in-plane velocity and v_i must be its signed magnitude.
    h = 1e-6
    _p, rpy, q = _trajectory(t)
    R = rotation_from_rpy(*rpy)
    num = (wheel_centres(GEOM, *_pose(t + h)) - wheel_centres(GEOM, *_pose(t - h))) / (2 * h)
    pp, rp, qp = _trajectory(t + h)
    pm, rm, qm = _trajectory(t - h)
    v0 = (pp - pm) / (2 * h)
    w0 = angular_velocity_from_rpy_rates(rpy, (rp - rm) / (2 * h))
    normals = np.array([[0.2, 0.1, 1.0], [0.0, -0.3, 1.0], [-0.1, 0.2, 1.0], [0.3, 0.3, 1.0]])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    ik = inverse_kinematics(GEOM, R, q, v0, w0, q_dot=(qp - qm) / (2 * h), normals=normals)
    in_plane = num - np.sum(num * normals, axis=1, keepdims=True) * normals
    f = wheel_forward_axes(R, q, ik.delta)
    # same azimuth as the in-plane velocity (or opposite, then v_i < 0)
    cross_z = f[:, 0] * in_plane[:, 1] - f[:, 1] * in_plane[:, 0]
    np.testing.assert_allclose(cross_z, 0.0, atol=1e-6)
    speed = np.linalg.norm(in_plane, axis=1)
    np.testing.assert_allclose(np.abs(ik.v), speed, rtol=1e-6)
    np.testing.assert_allclose(np.sign(ik.v), np.sign(np.sum(f[:, :2] * in_plane[:, :2], 1)))
    # the measured velocity seen in the steered wheel-terrain frames is purely
    # longitudinal: lateral component 0 (no slip angle), longitudinal = v_i
    wtv = wheel_terrain_velocities(GEOM, R, q, ik.delta, v0, w0, (qp - qm) / (2 * h), normals)
    np.testing.assert_allclose(wtv[:, 1], 0.0, atol=1e-6)
    np.testing.assert_allclose(wtv[:, 0], ik.v, atol=1e-6)


def test_ik_slip_angle_rotates_the_wheel() -> None:
    # With slip angle beta the wheel heads at gamma - beta and v_i = |v| cos(beta).
    R = np.eye(3)
    v0, w0 = body_command_twist(0.2, 0.0, R)
    beta = np.array([0.1, -0.1, 0.05, 0.0])
    ik = inverse_kinematics(GEOM, R, (0.0, 0.0), v0, w0, beta=beta)
    np.testing.assert_allclose(ik.delta, -beta, atol=1e-12)
    np.testing.assert_allclose(ik.v, 0.2 * np.cos(beta), atol=1e-12)


def test_ik_standstill_uses_fallback_steering() -> None:
    R = np.eye(3)
    v0, w0 = body_command_twist(0.0, 0.0, R)
    fb = np.array([0.1, 0.2, -0.1, 0.0])
    ik = inverse_kinematics(GEOM, R, (0.0, 0.0), v0, w0, delta_fallback=fb)
    np.testing.assert_allclose(ik.delta, fb)
    np.testing.assert_allclose(ik.v, 0.0)
    assert not ik.moving.any()
    # turn on the spot: all wheels moving, steering limited
    v0, w0 = body_command_twist(0.0, 0.5, R)
    ik = inverse_kinematics(GEOM, R, (0.0, 0.0), v0, w0, steering_limit=0.5)
    assert ik.moving.all()
    assert np.max(np.abs(ik.delta)) == pytest.approx(0.5)


def test_body_twist_and_command_measured_rates() -> None:
    R = rot_x(0.2) @ rot_y(0.1)
    vb, wb = np.array([0.1, 0.0, 0.0]), np.array([0.05, -0.02, 0.3])
    vo, wo = body_twist_to_odom(R, vb, wb)
    np.testing.assert_allclose(vo, R @ vb)
    # the command keeps the measured roll/pitch rates and replaces the yaw rate
    _, w0 = body_command_twist(0.1, -0.4, R, omega_measured=wo)
    np.testing.assert_allclose(R.T @ w0, [0.05, -0.02, -0.4], atol=1e-12)
