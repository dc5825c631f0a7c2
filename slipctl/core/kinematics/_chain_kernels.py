"""Compiled kernels of the general Eq. 14-18, for any :class:`~.chain.JointTable`.

Called by :mod:`slipctl.core.kinematics.general`, which validates the inputs and owns
the work arrays.  Every kernel walks the table's arrays (topological order: a parent
before its child), writes into caller-provided arrays and returns nothing or a status.
Positions are relative to the base origin and expressed in the world (odom) frame, so
that the lever arms of Eq. 14 never subtract two large world coordinates.

Array names: ``parent`` (n,), ``origin`` (n, 4, 4), ``axis`` (n, 3), ``kind`` (n,) of
the table; ``jp`` (n, 3) joint-frame origins, ``jr`` (n, 3, 3) joint-frame rotations
(URDF: parent link frame times ``<origin>``, before the joint's own motion), ``lr``
(n, 3, 3) child-link rotations (after it); ``wheels``, ``steering`` (w,); ``fwd``
(w, 3) each wheel's forward direction in its joint frame; ``mates`` (w, 2) the two
wheels spanning each wheel's contact-plane triangle (-1: none, use the body z).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

REVOLUTE, PRISMATIC = 1, 2
#: Status bit of :func:`triangle_normals`: a wheel fell back to the body z axis.
FALLBACK = 1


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
def axis_rotation(k0: float, k1: float, k2: float, a: float, out: np.ndarray) -> None:
    """Rotation matrix (3, 3) by ``a`` [rad] about the unit axis ``k`` (Rodrigues)."""
    c, s = math.cos(a), math.sin(a)
    t = 1.0 - c
    out[0, 0], out[0, 1], out[0, 2] = c + k0 * k0 * t, k0 * k1 * t - k2 * s, k0 * k2 * t + k1 * s
    out[1, 0], out[1, 1], out[1, 2] = k1 * k0 * t + k2 * s, c + k1 * k1 * t, k1 * k2 * t - k0 * s
    out[2, 0], out[2, 1], out[2, 2] = k2 * k0 * t - k1 * s, k2 * k1 * t + k0 * s, c + k2 * k2 * t


@njit(cache=True, nogil=True)
def forward(parent: np.ndarray, origin: np.ndarray, axis: np.ndarray, kind: np.ndarray,
            R: np.ndarray, q: np.ndarray, jp: np.ndarray, jr: np.ndarray,
            lp: np.ndarray, lr: np.ndarray) -> None:
    """Forward kinematics: joint frames (``jp``, ``jr``) and child-link frames (``lp``,
    ``lr``) of every joint, relative to the base origin, in the world frame, for the base
    attitude ``R`` (3, 3) and joint values ``q`` (n,) [rad or m]."""
    m = np.empty((3, 3))
    for j in range(parent.shape[0]):
        p = parent[j]
        P = R if p < 0 else lr[p]
        for r in range(3):
            base = 0.0 if p < 0 else lp[p, r]
            jp[j, r] = base + P[r, 0] * origin[j, 0, 3] + P[r, 1] * origin[j, 1, 3] \
                + P[r, 2] * origin[j, 2, 3]
            for c in range(3):
                jr[j, r, c] = P[r, 0] * origin[j, 0, c] + P[r, 1] * origin[j, 1, c] \
                    + P[r, 2] * origin[j, 2, c]
        if kind[j] == REVOLUTE:
            axis_rotation(axis[j, 0], axis[j, 1], axis[j, 2], q[j], m)
            for r in range(3):
                lp[j, r] = jp[j, r]
                for c in range(3):
                    lr[j, r, c] = jr[j, r, 0] * m[0, c] + jr[j, r, 1] * m[1, c] \
                        + jr[j, r, 2] * m[2, c]
        else:
            s = q[j] if kind[j] == PRISMATIC else 0.0
            for r in range(3):
                lp[j, r] = jp[j, r] + s * (jr[j, r, 0] * axis[j, 0] + jr[j, r, 1] * axis[j, 1]
                                           + jr[j, r, 2] * axis[j, 2])
                for c in range(3):
                    lr[j, r, c] = jr[j, r, c]


@njit(cache=True, nogil=True)
def world_axis(jr: np.ndarray, axis: np.ndarray, j: int, out: np.ndarray) -> None:
    """Joint ``j``'s unit axis in the world (3,)."""
    for r in range(3):
        out[r] = jr[j, r, 0] * axis[j, 0] + jr[j, r, 1] * axis[j, 1] + jr[j, r, 2] * axis[j, 2]


@njit(cache=True, nogil=True)
def centre_velocities(parent: np.ndarray, axis: np.ndarray, kind: np.ndarray,
                      wheels: np.ndarray, jp: np.ndarray, jr: np.ndarray, lp: np.ndarray,
                      q_dot: np.ndarray, v0: np.ndarray, w0: np.ndarray,
                      out: np.ndarray) -> None:
    """Eq. 14: each wheel centre's world velocity (w, 3) [m/s] from the body twist (``v0``
    [m/s], ``w0`` [rad/s], world) and the joint rates ``q_dot`` (n,), after
    :func:`forward`."""
    a = np.empty(3)
    for i in range(wheels.shape[0]):
        c0, c1, c2 = lp[wheels[i], 0], lp[wheels[i], 1], lp[wheels[i], 2]
        out[i, 0] = v0[0] + w0[1] * c2 - w0[2] * c1
        out[i, 1] = v0[1] + w0[2] * c0 - w0[0] * c2
        out[i, 2] = v0[2] + w0[0] * c1 - w0[1] * c0
        j = wheels[i]
        while j >= 0:
            qd = q_dot[j]
            if qd != 0.0 and kind[j] != 0:
                world_axis(jr, axis, j, a)
                if kind[j] == REVOLUTE:
                    r0, r1, r2 = c0 - jp[j, 0], c1 - jp[j, 1], c2 - jp[j, 2]
                    out[i, 0] += (a[1] * r2 - a[2] * r1) * qd
                    out[i, 1] += (a[2] * r0 - a[0] * r2) * qd
                    out[i, 2] += (a[0] * r1 - a[1] * r0) * qd
                else:
                    out[i, 0] += a[0] * qd
                    out[i, 1] += a[1] * qd
                    out[i, 2] += a[2] * qd
            j = parent[j]


@njit(cache=True, nogil=True)
def jacobians(parent: np.ndarray, axis: np.ndarray, kind: np.ndarray, wheels: np.ndarray,
              jp: np.ndarray, jr: np.ndarray, lp: np.ndarray, out: np.ndarray) -> None:
    """Eq. 14 as matrices: ``out[i]`` (3, 6 + n) maps ``(v0, w0, q_dot)`` to wheel ``i``'s
    centre velocity; columns 0-2 the identity, 3-5 ``-[P_0w]x``, then one per joint."""
    out[:] = 0.0
    a = np.empty(3)
    for i in range(wheels.shape[0]):
        c0, c1, c2 = lp[wheels[i], 0], lp[wheels[i], 1], lp[wheels[i], 2]
        for r in range(3):
            out[i, r, r] = 1.0
        out[i, 0, 4], out[i, 0, 5] = c2, -c1
        out[i, 1, 3], out[i, 1, 5] = -c2, c0
        out[i, 2, 3], out[i, 2, 4] = c1, -c0
        j = wheels[i]
        while j >= 0:
            if kind[j] != 0:
                world_axis(jr, axis, j, a)
                col = 6 + j
                if kind[j] == REVOLUTE:
                    r0, r1, r2 = c0 - jp[j, 0], c1 - jp[j, 1], c2 - jp[j, 2]
                    out[i, 0, col] = a[1] * r2 - a[2] * r1
                    out[i, 1, col] = a[2] * r0 - a[0] * r2
                    out[i, 2, col] = a[0] * r1 - a[1] * r0
                else:
                    out[i, 0, col], out[i, 1, col], out[i, 2, col] = a[0], a[1], a[2]
            j = parent[j]


@njit(cache=True, nogil=True)
def triangle_normals(wheels: np.ndarray, mates: np.ndarray, lp: np.ndarray, R: np.ndarray,
                     out: np.ndarray) -> int:
    """Unit upward contact normals (w, 3): the plane through each wheel centre and its two
    mates; the body z axis where a wheel has no mates or its triangle is degenerate
    (then the :data:`FALLBACK` bit of the status is set)."""
    status = 0
    for i in range(wheels.shape[0]):
        m, x = mates[i, 0], mates[i, 1]
        nn = 0.0
        n0 = n1 = n2 = 0.0
        if m >= 0 and x >= 0:
            ci, cm, cx = wheels[i], wheels[m], wheels[x]
            a0, a1, a2 = lp[cm, 0] - lp[ci, 0], lp[cm, 1] - lp[ci, 1], lp[cm, 2] - lp[ci, 2]
            b0, b1, b2 = lp[cx, 0] - lp[ci, 0], lp[cx, 1] - lp[ci, 1], lp[cx, 2] - lp[ci, 2]
            n0, n1, n2 = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
            nn = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
        if not nn >= 1e-12:
            if m >= 0 and x >= 0:
                status |= FALLBACK
            n0, n1, n2 = R[0, 2], R[1, 2], R[2, 2]
            nn = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
        if n2 < 0.0:
            nn = -nn
        out[i, 0], out[i, 1], out[i, 2] = n0 / nn, n1 / nn, n2 / nn
    return status


@njit(cache=True, nogil=True)
def wheel_forward(jr: np.ndarray, wheels: np.ndarray, fwd: np.ndarray, out: np.ndarray
                  ) -> None:
    """Each wheel's forward (rolling) direction in the world (w, 3) at the measured
    steering: ``fwd[i]`` carried by the wheel joint's frame (its spin excluded)."""
    for i in range(wheels.shape[0]):
        j = wheels[i]
        for r in range(3):
            out[i, r] = jr[j, r, 0] * fwd[i, 0] + jr[j, r, 1] * fwd[i, 1] \
                + jr[j, r, 2] * fwd[i, 2]


@njit(cache=True, nogil=True)
def contact_velocities(wheels: np.ndarray, fwd: np.ndarray, jr: np.ndarray,
                       normals: np.ndarray, vw: np.ndarray, out: np.ndarray) -> int:
    """Eq. 16-17 at the measured steering: wheel-centre velocities ``vw`` (w, 3) in each
    wheel's contact frame (x along its heading, y left, z the normal) [m/s]."""
    w = wheels.shape[0]
    f = np.empty((w, 3))
    wheel_forward(jr, wheels, fwd, f)
    phi = np.empty(w)
    for i in range(w):
        phi[i] = math.atan2(f[i, 1], f[i, 0])
    A = np.empty((w, 3, 3))
    if terrain_frames(normals, phi, A):
        return 1
    for i in range(w):
        for k in range(3):
            out[i, k] = A[i, 0, k] * vw[i, 0] + A[i, 1, k] * vw[i, 1] + A[i, 2, k] * vw[i, 2]
    return 0


@njit(cache=True, nogil=True)
def finite(R: np.ndarray, q: np.ndarray, q_dot: np.ndarray, v: np.ndarray,
           w: np.ndarray) -> bool:
    """True when the attitude, joint values and rates and the two 3-vectors are finite."""
    for x in (R.ravel(), q, q_dot, v, w):
        for k in range(x.shape[0]):
            if not math.isfinite(x[k]):
                return False
    return True


@njit(cache=True, nogil=True)
def measured(parent: np.ndarray, origin: np.ndarray, axis: np.ndarray, kind: np.ndarray,
             wheels: np.ndarray, fwd: np.ndarray, mates: np.ndarray, R: np.ndarray,
             q: np.ndarray, q_dot: np.ndarray, v_body: np.ndarray, w_body: np.ndarray,
             normals: np.ndarray, own_normals: bool, out: np.ndarray) -> int:
    """Measured body twist (base_link) and joint rates -> wheel-centre velocities in each
    wheel's contact frame at the measured steering (w, 3) [m/s]; normals estimated into
    ``normals`` when ``own_normals``.  Status 1: degenerate frame; 4: non-finite input."""
    if not finite(R, q, q_dot, v_body, w_body):
        return 4
    n, w = parent.shape[0], wheels.shape[0]
    jp, jr = np.empty((n, 3)), np.empty((n, 3, 3))
    lp, lr = np.empty((n, 3)), np.empty((n, 3, 3))
    forward(parent, origin, axis, kind, R, q, jp, jr, lp, lr)
    if own_normals:
        triangle_normals(wheels, mates, lp, R, normals)
    v0, w0 = np.empty(3), np.empty(3)
    for r in range(3):
        v0[r] = R[r, 0] * v_body[0] + R[r, 1] * v_body[1] + R[r, 2] * v_body[2]
        w0[r] = R[r, 0] * w_body[0] + R[r, 1] * w_body[1] + R[r, 2] * w_body[2]
    vw = np.empty((w, 3))
    centre_velocities(parent, axis, kind, wheels, jp, jr, lp, q_dot, v0, w0, vw)
    return contact_velocities(wheels, fwd, jr, normals, vw, out)


@njit(cache=True, nogil=True)
def _steer_angle(ax: np.ndarray, k: np.ndarray, u0: float, u1: float) -> float:
    """Steering angle [rad] about the unit axis ``k`` turning the forward direction ``ax``
    (at zero steering) to the azimuth of ``(u0, u1)``, facing it (cos > 0)."""
    kf = k[0] * ax[0] + k[1] * ax[1] + k[2] * ax[2]
    p0, p1, p2 = ax[0] - kf * k[0], ax[1] - kf * k[1], ax[2] - kf * k[2]
    q0, q1 = k[1] * p2 - k[2] * p1, k[2] * p0 - k[0] * p2      # (k x p), x and y
    # z of f(delta) x u = a cos + b sin + c, f = kf k + cos p + sin (k x p)
    a = p0 * u1 - p1 * u0
    b = q0 * u1 - q1 * u0
    c = kf * (k[0] * u1 - k[1] * u0)
    if c == 0.0:
        cands = (math.atan2(-a, b), math.atan2(a, -b))
    else:
        rho = math.hypot(a, b)
        ph = math.atan2(b, a)
        ac = math.acos(min(max(-c / rho, -1.0), 1.0)) if rho > 0.0 else 0.0
        d1, d2 = ph + ac, ph - ac
        cands = (math.atan2(math.sin(d1), math.cos(d1)), math.atan2(math.sin(d2), math.cos(d2)))
    best, score = cands[0], -math.inf
    for d in cands:
        cd, sd = math.cos(d), math.sin(d)
        f0 = kf * k[0] + cd * p0 + sd * q0
        f1 = kf * k[1] + cd * p1 + sd * q1
        dot = f0 * u0 + f1 * u1
        if dot > score + 1e-15:
            best, score = d, dot
    return best


@njit(cache=True, nogil=True)
def command(parent: np.ndarray, origin: np.ndarray, axis: np.ndarray, kind: np.ndarray,
            wheels: np.ndarray, steering: np.ndarray, fwd: np.ndarray, mates: np.ndarray,
            R: np.ndarray, q: np.ndarray, q_dot: np.ndarray, v_c: float, yaw_rate: float,
            w_body: np.ndarray, normals: np.ndarray, own_normals: bool, beta: np.ndarray,
            fallback: np.ndarray, limit: np.ndarray, standstill: float,
            v_out: np.ndarray, delta_out: np.ndarray, dplane_out: np.ndarray,
            vt_out: np.ndarray, moving_out: np.ndarray) -> int:
    """Eq. 14-18 for a body command: ``v_c`` [m/s] along the body x axis, ``yaw_rate``
    [rad/s] about the body z axis, the measured body rate ``w_body`` (base_link) giving
    the roll and pitch parts; normals estimated into ``normals`` when ``own_normals``.
    Outputs per wheel: speed [m/s], steering angle [rad] (NaN: no steering joint),
    in-plane angle [rad], unsteered contact-frame velocity [m/s], moving flag.
    Status bit 1: degenerate contact frame; bit 2: a normal fell back to the body z;
    4: non-finite input."""
    if not (finite(R, q, q_dot, w_body, w_body) and math.isfinite(v_c)
            and math.isfinite(yaw_rate)):
        return 4
    n, w = parent.shape[0], wheels.shape[0]
    jp, jr = np.empty((n, 3)), np.empty((n, 3, 3))
    lp, lr = np.empty((n, 3)), np.empty((n, 3, 3))
    forward(parent, origin, axis, kind, R, q, jp, jr, lp, lr)
    status = 0
    if own_normals and triangle_normals(wheels, mates, lp, R, normals):
        status |= 2
    v0, w0 = np.empty(3), np.empty(3)
    wm0 = R[0, 0] * w_body[0] + R[0, 1] * w_body[1] + R[0, 2] * w_body[2]
    wm1 = R[1, 0] * w_body[0] + R[1, 1] * w_body[1] + R[1, 2] * w_body[2]
    wm2 = R[2, 0] * w_body[0] + R[2, 1] * w_body[1] + R[2, 2] * w_body[2]
    wz = wm0 * R[0, 2] + wm1 * R[1, 2] + wm2 * R[2, 2]
    for r in range(3):
        v0[r] = v_c * R[r, 0]
        w0[r] = yaw_rate * R[r, 2] + (w_body[0] * R[r, 0] + w_body[1] * R[r, 1]
                                      + w_body[2] * R[r, 2]) - wz * R[r, 2]
    vw = np.empty((w, 3))
    centre_velocities(parent, axis, kind, wheels, jp, jr, lp, q_dot, v0, w0, vw)
    f = np.empty((w, 3))
    wheel_forward(jr, wheels, fwd, f)
    ax = np.empty((w, 3))
    k = np.empty((w, 3))
    rot = np.empty((3, 3))
    for i in range(w):
        s = steering[i]
        if s >= 0:
            world_axis(jr, axis, s, k[i])
            axis_rotation(k[i, 0], k[i, 1], k[i, 2], -q[s], rot)
            for r in range(3):
                ax[i, r] = rot[r, 0] * f[i, 0] + rot[r, 1] * f[i, 1] + rot[r, 2] * f[i, 2]
        else:
            ax[i] = f[i]
    phi = np.empty(w)
    for i in range(w):
        phi[i] = math.atan2(ax[i, 1], ax[i, 0])
    A = np.empty((w, 3, 3))
    if terrain_frames(normals, phi, A):
        return status | 1
    for i in range(w):
        for c in range(3):
            vt_out[i, c] = A[i, 0, c] * vw[i, 0] + A[i, 1, c] * vw[i, 1] + A[i, 2, c] * vw[i, 2]
    for i in range(w):
        wx, wy = vt_out[i, 0], vt_out[i, 1]
        moving = math.hypot(wx, wy) > standstill
        moving_out[i] = moving
        sx = wx if abs(wx) >= 1e-15 else 1e-15
        if steering[i] < 0:
            # no steering joint: the wheel rolls along its own heading (Eq. 18, v = wx)
            v_out[i] = wx
            delta_out[i] = math.nan
            dplane_out[i] = math.atan(wy / sx) if moving else 0.0
            continue
        dp, v, u0, u1 = plane_target(wx, wy, beta[i], fallback[i], moving, A[i])
        v_out[i] = v
        dplane_out[i] = dp
        delta_out[i] = _steer_angle(ax[i], k[i], u0, u1) if moving else fallback[i]
        if limit[i] >= 0.0:
            delta_out[i] = min(max(delta_out[i], -limit[i]), limit[i])
    return status
