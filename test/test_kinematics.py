"""Wheel-terrain frame (Eq. 16-17) and rotations.

The four-wheel El-Dorado II kinematics these tests also covered (tree.py, inverse.py) went
with issue 27: El-Dorado II now takes the general path, checked against the golden data
of the old kernels (test/test_golden_paths.py), against finite differences and Eq. 18's
invariants (test/test_kinematics_chain.py)."""

from __future__ import annotations

import numpy as np
import pytest

from slipctl.core.kinematics.normals import azimuth, wheel_terrain_frame
from slipctl.core.kinematics.rotations import (
    KinematicsError,
    rotation_from_quaternion,
    rotation_from_rpy,
    rpy_from_rotation,
)
from test.support.rpy_rates import angular_velocity_from_rpy_rates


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
    np.testing.assert_allclose(A.T @ v, _paper_A(*n, phi).T @ v, atol=1e-12)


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


def test_angular_velocity_from_rpy_rates_matches_rotation_derivative() -> None:
    rpy, rates, h = np.array([0.3, -0.2, 1.0]), np.array([0.5, -0.4, 0.9]), 1e-6
    dR = (rotation_from_rpy(*(rpy + h * rates)) - rotation_from_rpy(*(rpy - h * rates))) / (2 * h)
    W = dR @ rotation_from_rpy(*rpy).T          # skew(omega)
    np.testing.assert_allclose(angular_velocity_from_rpy_rates(rpy, rates),
                               [W[2, 1], W[0, 2], W[1, 0]], atol=1e-8)
