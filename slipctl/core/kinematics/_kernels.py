"""Compiled scalar kernels of the El-Dorado II kinematics (Eq. 14-18), four wheels.

The controller runs these every control period on 4-element quantities, where
numpy's per-call overhead is most of the cost; :mod:`slipctl.core.kinematics.tree` and
:mod:`slipctl.core.kinematics.inverse` validate their inputs, call these and wrap
the results.  Conventions as there: wheel order 1 FL, 2 RL, 3 RR, 4 FR; wheels 1-2 on
the left rocker (pivot ``(0, d, 0)``), 3-4 on the right (``(0, -d, 0)``); rocker
angles rotate about +y; the wheel centre is ``(+-l, 0, -h)`` from its pivot in the
rocker frame.  Every kernel writes into caller-provided arrays and returns a status
(0: fine, 1: a degenerate contact normal or collinear wheel centres).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Arm x sign (+l front, -l rear), rocker index and pivot y sign of each wheel.
ARM_SIGN = np.array([1.0, -1.0, -1.0, 1.0])
ROCKER = np.array([0, 0, 1, 1])
PIVOT_SIGN = np.array([1.0, 1.0, -1.0, -1.0])
#: Rocker mate and cross mate of each wheel (the TRIANGLE normal's corners).
MATE = np.array([1, 0, 3, 2])
CROSS = np.array([3, 2, 1, 0])


@njit(cache=True, nogil=True)
def centres_body(l: float, d: float, h: float, q: np.ndarray, out: np.ndarray) -> None:
    """Wheel centres in base_link (4, 3) [m] for rocker angles ``q`` (2,) [rad]."""
    for i in range(4):
        a = q[ROCKER[i]]
        c, s = math.cos(a), math.sin(a)
        x = ARM_SIGN[i] * l
        out[i, 0] = c * x - s * h
        out[i, 1] = PIVOT_SIGN[i] * d
        out[i, 2] = -s * x - c * h


@njit(cache=True, nogil=True)
def rocker_axes(R: np.ndarray, q: np.ndarray, ax: np.ndarray, ay: np.ndarray) -> None:
    """Each wheel's rocker x and y axes in odom (4, 3): ``R Ry(q) e_x``, ``R Ry(q) e_y``."""
    for i in range(4):
        a = q[ROCKER[i]]
        c, s = math.cos(a), math.sin(a)
        for k in range(3):
            ax[i, k] = R[k, 0] * c - R[k, 2] * s
            ay[i, k] = R[k, 1]


@njit(cache=True, nogil=True)
def rotate_rows(R: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    """``out[i] = R @ p[i]`` for rows of (4, 3)."""
    for i in range(4):
        for k in range(3):
            out[i, k] = R[k, 0] * p[i, 0] + R[k, 1] * p[i, 1] + R[k, 2] * p[i, 2]


@njit(cache=True, nogil=True)
def triangle_normals(c: np.ndarray, out: np.ndarray) -> int:
    """TRIANGLE contact normals (4, 3) [-], unit and upward, from centres ``c`` in odom."""
    for i in range(4):
        m, x = MATE[i], CROSS[i]
        a0, a1, a2 = c[m, 0] - c[i, 0], c[m, 1] - c[i, 1], c[m, 2] - c[i, 2]
        b0, b1, b2 = c[x, 0] - c[i, 0], c[x, 1] - c[i, 1], c[x, 2] - c[i, 2]
        n0, n1, n2 = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
        nn = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
        if not nn >= 1e-12:
            return 1
        if n2 < 0.0:
            nn = -nn
        out[i, 0], out[i, 1], out[i, 2] = n0 / nn, n1 / nn, n2 / nn
    return 0


@njit(cache=True, nogil=True)
def unit_upward(n: np.ndarray, out: np.ndarray) -> int:
    """Rows of ``n`` (k, 3) scaled to unit length and flipped to z >= 0 (1: a zero row)."""
    for i in range(n.shape[0]):
        a, b, c = n[i, 0], n[i, 1], n[i, 2]
        nn = math.sqrt(a * a + b * b + c * c)
        if not nn > 0.0:
            return 1
        if c < 0.0:
            nn = -nn
        out[i, 0], out[i, 1], out[i, 2] = a / nn, b / nn, c / nn
    return 0


@njit(cache=True, nogil=True)
def centre_velocities(l: float, d: float, h: float, R: np.ndarray, q: np.ndarray,
                      q_dot: np.ndarray, v0: np.ndarray, w0: np.ndarray,
                      out: np.ndarray) -> None:
    """Eq. 14-15: wheel-centre velocities in odom (4, 3) [m/s]; ``q_dot`` (2,) [rad/s]."""
    pb = np.empty((4, 3))
    centres_body(l, d, h, q, pb)
    p0w = np.empty((4, 3))
    rotate_rows(R, pb, p0w)
    e0, e1, e2 = R[0, 1], R[1, 1], R[2, 1]             # rocker axis: body y in odom
    for i in range(4):
        p0, p1, p2 = p0w[i, 0], p0w[i, 1], p0w[i, 2]
        out[i, 0] = v0[0] + w0[1] * p2 - w0[2] * p1
        out[i, 1] = v0[1] + w0[2] * p0 - w0[0] * p2
        out[i, 2] = v0[2] + w0[0] * p1 - w0[1] * p0
        qd = q_dot[ROCKER[i]]
        if qd != 0.0:
            # pivot -> centre: subtract the pivot (0, +-d, 0) rotated into odom
            dy = PIVOT_SIGN[i] * d
            r0, r1, r2 = p0 - R[0, 1] * dy, p1 - R[1, 1] * dy, p2 - R[2, 1] * dy
            out[i, 0] += (e1 * r2 - e2 * r1) * qd
            out[i, 1] += (e2 * r0 - e0 * r2) * qd
            out[i, 2] += (e0 * r1 - e1 * r0) * qd


@njit(cache=True, nogil=True)
def terrain_frames(normals: np.ndarray, phi: np.ndarray, A: np.ndarray) -> int:
    """Eq. 16-17 frames (n, 3, 3) for normals (n, 3) and headings (n,): columns x (the
    heading lifted onto the plane), y = z x x, z (the unit normal)."""
    for i in range(normals.shape[0]):
        a, b, c = normals[i, 0], normals[i, 1], normals[i, 2]
        cp, sp = math.cos(phi[i]), math.sin(phi[i])
        x0, x1, x2 = c * cp, c * sp, -(a * cp + b * sp)
        xn = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
        nn = math.sqrt(a * a + b * b + c * c)
        if not (xn >= 1e-12 and nn >= 1e-12 and xn < math.inf):
            return 1
        x0, x1, x2 = x0 / xn, x1 / xn, x2 / xn
        z0, z1, z2 = a / nn, b / nn, c / nn
        A[i, 0, 0], A[i, 1, 0], A[i, 2, 0] = x0, x1, x2
        A[i, 0, 1], A[i, 1, 1], A[i, 2, 1] = z1 * x2 - z2 * x1, z2 * x0 - z0 * x2, z0 * x1 - z1 * x0
        A[i, 0, 2], A[i, 1, 2], A[i, 2, 2] = z0, z1, z2
    return 0


@njit(cache=True, nogil=True)
def in_frames(A: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
    """Eq. 16: ``out[i] = A[i]^T v[i]`` for (n, 3, 3) frames and (n, 3) vectors."""
    for i in range(A.shape[0]):
        for k in range(3):
            out[i, k] = A[i, 0, k] * v[i, 0] + A[i, 1, k] * v[i, 1] + A[i, 2, k] * v[i, 2]


@njit(cache=True, nogil=True)
def wheel_frames(l: float, d: float, h: float, R: np.ndarray, q: np.ndarray,
                 q_dot: np.ndarray, delta: np.ndarray, v0: np.ndarray, w0: np.ndarray,
                 normals: np.ndarray, vw: np.ndarray, ax: np.ndarray, ay: np.ndarray,
                 A: np.ndarray) -> int:
    """Wheel-centre velocities in odom ``vw``, rocker axes ``ax``/``ay`` and the terrain
    frames ``A`` of the wheels steered by ``delta`` (4,) [rad]."""
    centre_velocities(l, d, h, R, q, q_dot, v0, w0, vw)
    rocker_axes(R, q, ax, ay)
    phi = np.empty(4)
    for i in range(4):
        c, s = math.cos(delta[i]), math.sin(delta[i])
        phi[i] = math.atan2(c * ax[i, 1] + s * ay[i, 1], c * ax[i, 0] + s * ay[i, 0])
    return terrain_frames(normals, phi, A)


@njit(cache=True, nogil=True)
def plane_azimuth(wx: float, wy: float, beta: float, A: np.ndarray
                  ) -> tuple[float, float, float, float]:
    """Eq. 18 in a wheel's terrain plane: from its unsteered terrain-frame velocity
    (wx, wy) [m/s] and slip angle beta [rad], the in-plane steering angle dp [rad], the
    wheel speed v [m/s] and the desired forward direction (u0, u1) in odom [-] (A: the
    wheel's terrain frame rows)."""
    sx = wx if abs(wx) >= 1e-15 else 1e-15
    # arctan (not arctan2): reverse travel keeps |gamma| < 90 deg and v_i < 0
    dp = math.atan(wy / sx) - beta
    cd, sd = math.cos(dp), math.sin(dp)
    return (dp, wx * cd + wy * sd, A[0, 0] * cd + A[0, 1] * sd,
            A[1, 0] * cd + A[1, 1] * sd)


@njit(cache=True, nogil=True)
def plane_target(wx: float, wy: float, beta: float, fallback: float, moving: bool,
                 A: np.ndarray) -> tuple[float, float, float, float]:
    """:func:`plane_azimuth` for a moving wheel; a wheel at standstill keeps the
    ``fallback`` angle [rad] and gets its velocity along it (u0, u1 NaN)."""
    if not moving:
        return (fallback, wx * math.cos(-beta) + wy * math.sin(-beta), math.nan,
                math.nan)
    return plane_azimuth(wx, wy, beta, A)


@njit(cache=True, nogil=True)
def steered_velocities(l: float, d: float, h: float, R: np.ndarray, q: np.ndarray,
                       q_dot: np.ndarray, delta: np.ndarray, v0: np.ndarray, w0: np.ndarray,
                       normals: np.ndarray, out: np.ndarray) -> int:
    """Wheel-centre velocities in each steered wheel's terrain frame (4, 3) [m/s]."""
    vw, ax, ay, A = np.empty((4, 3)), np.empty((4, 3)), np.empty((4, 3)), np.empty((4, 3, 3))
    if wheel_frames(l, d, h, R, q, q_dot, delta, v0, w0, normals, vw, ax, ay, A):
        return 1
    in_frames(A, vw, out)
    return 0


@njit(cache=True, nogil=True)
def ik(l: float, d: float, h: float, R: np.ndarray, q: np.ndarray, q_dot: np.ndarray,
       v0: np.ndarray, w0: np.ndarray, normals: np.ndarray, beta: np.ndarray,
       fallback: np.ndarray, steering_limit: float, standstill: float,
       v_out: np.ndarray, delta_out: np.ndarray, dplane_out: np.ndarray,
       vt_out: np.ndarray, moving_out: np.ndarray) -> int:
    """Eq. 16-18 for a commanded body twist (v0, w0 in odom): wheel velocities [m/s],
    steering angles [rad] (clipped to ``steering_limit`` if >= 0), in-plane angles,
    unsteered terrain-frame velocities and the moving flags."""
    vw, ax, ay, A = np.empty((4, 3)), np.empty((4, 3)), np.empty((4, 3)), np.empty((4, 3, 3))
    if wheel_frames(l, d, h, R, q, q_dot, np.zeros(4), v0, w0, normals, vw, ax, ay, A):
        return 1
    in_frames(A, vw, vt_out)
    for i in range(4):
        wx, wy = vt_out[i, 0], vt_out[i, 1]
        moving = math.hypot(wx, wy) > standstill
        moving_out[i] = moving
        dp, v, u0, u1 = plane_target(wx, wy, beta[i], fallback[i], moving, A[i])
        v_out[i] = v
        dplane_out[i] = dp
        if not moving:
            delta_out[i] = fallback[i]
        else:
            # the steering joint angle giving the wheel the azimuth u (exact on a
            # tilted body)
            ca = ax[i, 0] * u1 - ax[i, 1] * u0
            cb = ay[i, 0] * u1 - ay[i, 1] * u0
            dl = math.atan2(-ca, cb)
            f0 = math.cos(dl) * ax[i, 0] + math.sin(dl) * ay[i, 0]
            f1 = math.cos(dl) * ax[i, 1] + math.sin(dl) * ay[i, 1]
            if f0 * u0 + f1 * u1 < 0.0:
                dl = math.atan2(ca, -cb)
            delta_out[i] = dl
        if steering_limit >= 0.0:
            delta_out[i] = min(max(delta_out[i], -steering_limit), steering_limit)
    return 0
