"""Inverse kinematics of El-Dorado II on rough terrain (Eq. 14-18).

From a body command (speed along the heading, yaw rate) and the measured attitude,
rocker angles and contact normals: every wheel's desired linear velocity and
steering angle.  Frames and conventions as in :mod:`slipctl.core.kinematics.tree`
(see docs/controller-core.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipctl.core.kinematics import _kernels as kk
from slipctl.core.kinematics.rotations import _EX, _EZ, KinematicsError
from slipctl.core.kinematics.tree import normals_or_estimate
from slipctl.core.rover.preset import RoverGeometry

FloatArray = NDArray[np.float64]
_ZERO2 = np.zeros(2)
_ZERO4 = np.zeros(4)
_ZERO2.setflags(write=False)
_ZERO4.setflags(write=False)


def body_command_twist(v_c: float, yaw_rate: float, R: ArrayLike,
                       omega_measured: ArrayLike | None = None,
                       horizontal: bool = False) -> tuple[FloatArray, FloatArray]:
    """Commanded body twist in odom from a (v_c, yaw rate) command (Eq. 18 input).

    Parameters
    ----------
    v_c : float
        Commanded body speed along its heading [m/s].
    yaw_rate : float
        Commanded angular velocity about the body z axis [rad/s] (``Twist.angular.z``
        in base_link, the paper's ``phi_dot_d`` about ``z_0``).
    R : array_like (3, 3)
        Measured attitude (base_link -> odom).
    omega_measured : array_like (3,), optional
        Measured body angular velocity in odom [rad/s]; its components other than
        about the body z axis (roll and pitch rates) are added ("measured" terms of
        Eq. 15), the z component is replaced by the command.
    horizontal : bool
        False (default): ``v0 = v_c * x_body`` (speed along the body x axis, what
        ``Odometry.twist.linear.x`` measures).  True: the paper's literal
        ``(v_c cos psi, v_c sin psi, 0)`` with ``psi`` the body yaw.

    Returns
    -------
    (v0, omega0) : ndarray (3,), ndarray (3,)
        Linear [m/s] and angular [rad/s] velocity in odom.
    """
    m = np.asarray(R, dtype=float)
    xb, zb = m @ _EX, m @ _EZ
    if horizontal:
        psi = float(np.arctan2(xb[1], xb[0]))
        v0 = v_c * np.array([np.cos(psi), np.sin(psi), 0.0])
    else:
        v0 = v_c * xb
    w0 = yaw_rate * zb
    if omega_measured is not None:
        wm = np.asarray(omega_measured, dtype=float).reshape(3)
        w0 = w0 + wm - float(wm @ zb) * zb
    return np.asarray(v0, dtype=float), np.asarray(w0, dtype=float)


@dataclass(frozen=True)
class WheelTargets:
    """Eq. 18 output, all arrays in wheel order 1-4.

    Attributes
    ----------
    v : ndarray (4,)
        Desired wheel linear velocity [m/s]: the in-plane wheel-centre velocity
        projected on the commanded wheel forward direction (``|v| cos beta``, signed;
        negative = reverse).  Equals the paper's ``wx_dot`` when the wheel is unsteered.
    delta : ndarray (4,)
        Steering joint angle [rad] (about the rocker z axis).
    delta_plane : ndarray (4,)
        The paper's in-plane angle ``arctan(wy/wx) - beta`` [rad], relative to the
        unsteered wheel-terrain x axis; equals ``delta`` when the steering axis is the
        terrain normal.
    v_terrain : ndarray (4, 3)
        Wheel-centre velocity in the unsteered wheel-terrain frames [m/s] (Eq. 17).
    normals : ndarray (4, 3)
        Contact normals used [-].
    moving : ndarray (4,) of bool
        False where the in-plane speed was below the standstill threshold and
        ``delta`` is the fallback.
    """

    v: FloatArray
    delta: FloatArray
    delta_plane: FloatArray
    v_terrain: FloatArray
    normals: FloatArray
    moving: NDArray[np.bool_]


def inverse_kinematics(geom: RoverGeometry, R: ArrayLike, q: ArrayLike,
                       v0: ArrayLike, omega0: ArrayLike,
                       q_dot: ArrayLike | None = None,
                       normals: ArrayLike | None = None,
                       beta: ArrayLike | None = None,
                       delta_fallback: ArrayLike | None = None,
                       steering_limit: float | None = None,
                       standstill_speed: float = 1e-4) -> WheelTargets:
    """Eq. 14-18: desired wheel velocities and steering angles.

    Parameters
    ----------
    geom : RoverGeometry
        Dimensions l, d, h [m].
    R : array_like (3, 3)
        Measured attitude (base_link -> odom).
    q : (q_left, q_right)
        Measured rocker angles [rad].
    v0, omega0 : array_like (3,)
        Commanded body linear [m/s] and angular [rad/s] velocity in odom
        (:func:`body_command_twist`).
    q_dot : (2,), optional
        Measured rocker rates [rad/s] (``None`` = 0).
    normals : array_like (4, 3), optional
        Contact normals in odom; default the TRIANGLE estimate from ``R`` and ``q``.
    beta : array_like (4,), optional
        Slip angles [rad] to subtract (Eq. 18); default 0.
    delta_fallback : array_like (4,), optional
        Steering angles [rad] kept for wheels at standstill (default 0).
    steering_limit : float, optional
        Clip ``|delta|`` to this [rad].
    standstill_speed : float
        In-plane wheel speed [m/s] under which the steering angle is the fallback.
    """
    m = np.ascontiguousarray(R, dtype=float).reshape(3, 3)
    nrm = normals_or_estimate(geom, m, q, normals)
    v, delta, dplane = np.empty(4), np.empty(4), np.empty(4)
    wv = np.empty((4, 3))
    moving = np.empty(4, dtype=np.bool_)
    status = kk.ik(geom.l, geom.d, geom.h, m, np.ascontiguousarray(q, dtype=float).reshape(2),
                   _ZERO2 if q_dot is None
                   else np.ascontiguousarray(q_dot, dtype=float).reshape(2),
                   np.ascontiguousarray(v0, dtype=float).reshape(3),
                   np.ascontiguousarray(omega0, dtype=float).reshape(3), nrm,
                   _ZERO4 if beta is None else np.ascontiguousarray(beta, dtype=float).reshape(4),
                   _ZERO4 if delta_fallback is None
                   else np.ascontiguousarray(delta_fallback, dtype=float).reshape(4),
                   -1.0 if steering_limit is None else float(steering_limit),
                   float(standstill_speed), v, delta, dplane, wv, moving)
    if status:
        raise KinematicsError(f"degenerate contact normals {nrm.tolist()}")
    return WheelTargets(v=v, delta=delta, delta_plane=dplane, v_terrain=wv, normals=nrm,
                        moving=moving)


def command_targets(geom: RoverGeometry, R: ArrayLike, q: ArrayLike, v: float,
                    yaw_rate: float, *, w_body: ArrayLike | None = None,
                    q_dot: ArrayLike | None = None,
                    normals: ArrayLike | None = None, beta: ArrayLike | None = None,
                    delta_fallback: ArrayLike | None = None,
                    steering_limit: float | None = None) -> WheelTargets:
    """Eq. 14-18 for a body command: wheel velocities [m/s] and steering angles [rad].

    ``v`` [m/s] along the body heading and ``yaw_rate`` [rad/s] about the body z axis
    (a ``/cmd_vel`` Twist), measured attitude ``R`` (base_link -> odom), rocker
    angles ``q`` and rates ``q_dot`` [rad, rad/s], the measured body angular velocity
    ``w_body`` in base_link [rad/s] (odometry twist; its roll and pitch parts enter
    Eq. 15), contact ``normals`` (default :func:`contact_normals`), slip angles
    ``beta`` [rad] to subtract, steering angles kept at standstill and a steering
    limit [rad].  See :func:`body_command_twist` and :func:`inverse_kinematics`.
    """
    m = np.asarray(R, dtype=float)
    w_odom = None if w_body is None else m @ np.asarray(w_body, dtype=float).reshape(3)
    v0, w0 = body_command_twist(v, yaw_rate, m, omega_measured=w_odom)
    return inverse_kinematics(geom, m, q, v0, w0, q_dot=q_dot, normals=normals, beta=beta,
                              delta_fallback=delta_fallback, steering_limit=steering_limit)
