"""Rotations: elementary matrices, roll-pitch-yaw, quaternions, frame changes of twists.

Conventions (REP 103): ``R`` is the rotation matrix body (base_link) -> world
(odom), columns = body axes in the world; roll-pitch-yaw is ROS's fixed-axis
``R = Rz(yaw) Ry(pitch) Rx(roll)``; quaternions are in ROS order (x, y, z, w).
The one quaternion -> matrix formula is :func:`quat_matrix_into`, compiled
(:mod:`~slipctl.core.kinematics._rotation_kernels`, imported at its first call: this
module imports no numba), also called from the simulator's contact kernel.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipctl.core.errors import DomainError
from slipctl.core.lazy import LazyModule

if TYPE_CHECKING:
    from slipctl.core.kinematics import _rotation_kernels as _kernels
else:   # numba at the first call, not at import (slipctl.core.lazy)
    _kernels = LazyModule("slipctl.core.kinematics._rotation_kernels", globals(), "_kernels")

FloatArray = NDArray[np.float64]

_EX = np.array([1.0, 0.0, 0.0])
_EY = np.array([0.0, 1.0, 0.0])
_EZ = np.array([0.0, 0.0, 1.0])


class KinematicsError(DomainError):
    """A kinematic input is malformed (wrong shape, non-finite, degenerate normal)."""


def rot_x(a: float) -> FloatArray:
    """Rotation matrix about x by ``a`` [rad]."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> FloatArray:
    """Rotation matrix about y by ``a`` [rad]."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> FloatArray:
    """Rotation matrix about z by ``a`` [rad]."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_from_rpy(roll: float, pitch: float, yaw: float) -> FloatArray:
    """Body -> odom rotation ``Rz(yaw) Ry(pitch) Rx(roll)`` from angles [rad] (ROS RPY)."""
    return rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)


def quat_matrix_into(x: float, y: float, z: float, w: float, R: np.ndarray) -> None:
    """Write the rotation matrix of the *unit* quaternion (x, y, z, w) [-] into ``R`` (3, 3).

    The one quaternion -> matrix formula of the project, compiled
    (:func:`slipctl.core.kinematics._rotation_kernels.quat_matrix_into`, which other
    compiled kernels call directly); imported at the first call.  The caller
    guarantees unit length.
    """
    _kernels.quat_matrix_into(x, y, z, w, R)


#: A quaternion whose length differs from 1 by more than this [-] is not taken as
#: an orientation (drivers publish unit quaternions; float32 rounding is ~1e-7).
QUATERNION_NORM_TOLERANCE = 0.01


def unit_quaternion(x: float, y: float, z: float, w: float,
                    tolerance: float | None = None) -> tuple[float, float, float, float]:
    """(x, y, z, w) [-] scaled to unit length.

    Parameters
    ----------
    x, y, z, w : float
        Quaternion components, ROS order.
    tolerance : float, optional
        Refuse a quaternion whose length differs from 1 by more than this [-]
        (None: accept any finite, non-zero length).

    Raises
    ------
    KinematicsError
        A component is not finite, the length is zero or overflows, or it is
        outside ``1 +- tolerance``; the message holds the components.
    """
    q = (float(x), float(y), float(z), float(w))
    if not all(math.isfinite(c) for c in q):
        raise KinematicsError(f"quaternion (x, y, z, w) = {q} is not finite")
    n = math.hypot(*q)                 # no overflow for components near 1e300
    if not math.isfinite(n) or n < 1e-12:
        raise KinematicsError(f"quaternion (x, y, z, w) = {q} cannot be normalised")
    if tolerance is not None and abs(n - 1.0) > tolerance:
        raise KinematicsError(f"quaternion (x, y, z, w) = {q} has length {n:g}, not 1 "
                              f"(tolerance {tolerance:g})")
    return q[0] / n, q[1] / n, q[2] / n, q[3] / n


def rotation_from_quaternion(x: float, y: float, z: float, w: float,
                             tolerance: float | None = None) -> FloatArray:
    """Rotation matrix (3, 3) of a quaternion in ROS order (x, y, z, w) [-], normalised.

    Raises :class:`KinematicsError` as :func:`unit_quaternion` does.
    """
    R = np.empty((3, 3))
    quat_matrix_into(*unit_quaternion(x, y, z, w, tolerance), R)
    return R


def quaternion_from_rotation(R: ArrayLike) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w) [-], ``w >= 0``, of a rotation matrix ``R`` (3, 3).

    Inverse of :func:`rotation_from_quaternion` (Shepperd's method: the largest of
    the four squared components is taken first, so no division by a small number).
    """
    m = np.asarray(R, dtype=float).reshape(3, 3)
    tr = float(m[0, 0] + m[1, 1] + m[2, 2])
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = ((m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4)
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = (s / 4, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s)
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = ((m[0, 1] + m[1, 0]) / s, s / 4, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = ((m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, s / 4, (m[1, 0] - m[0, 1]) / s)
    sign = -1.0 if q[3] < 0.0 else 1.0
    return unit_quaternion(*(sign * float(c) for c in q))


def rpy_from_rotation(R: ArrayLike) -> tuple[float, float, float]:
    """(roll, pitch, yaw) [rad] of a rotation matrix (inverse of :func:`rotation_from_rpy`)."""
    m = np.asarray(R, dtype=float)
    pitch = float(np.arcsin(np.clip(-m[2, 0], -1.0, 1.0)))
    roll = float(np.arctan2(m[2, 1], m[2, 2]))
    yaw = float(np.arctan2(m[1, 0], m[0, 0]))
    return roll, pitch, yaw


def body_twist_to_odom(R: ArrayLike, v_body: ArrayLike, omega_body: ArrayLike
                       ) -> tuple[FloatArray, FloatArray]:
    """Twist given in base_link (as in nav_msgs/Odometry, IMU gyro) expressed in odom.

    Parameters: attitude ``R`` (base_link -> odom), linear velocity [m/s] and angular
    velocity [rad/s] in base_link.  Returns ``(R v_body, R omega_body)``.
    """
    m = np.asarray(R, dtype=float)
    return (np.asarray(m @ np.asarray(v_body, dtype=float), dtype=float),
            np.asarray(m @ np.asarray(omega_body, dtype=float), dtype=float))
