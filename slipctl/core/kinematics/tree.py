"""El-Dorado II kinematic tree, wheel-terrain frames and inverse kinematics (Eq. 14-18).

Rotations (quaternions, roll-pitch-yaw) are in :mod:`slipctl.core.kinematics.rotations`.

Frames and conventions (see docs/controller-core.md):

* World frame = ``odom`` (REP 105), z up.  Body frame = ``base_link`` (REP 103: x
  forward, y left, z up), origin at the midpoint of the two rocker pivots.
* Body attitude ``R`` is the rotation matrix base_link -> odom (columns = body axes
  in odom).  :func:`rotation_from_rpy` uses the ROS fixed-axis convention
  ``R = Rz(yaw) Ry(pitch) Rx(roll)``.
* Rocker angles ``q = (q_left, q_right)`` [rad] are rotations about the body +y axis
  through the pivots ``(0, +-d, 0)``; positive q lowers the rocker's front wheel
  (right-hand rule about +y).  Wheels 1, 2 are on the left rocker, 3, 4 on the right.
* Steering angles ``delta`` [rad] are rotations about the rocker z axis at the
  steering joint ``(+-l, 0, 0)`` of the rocker (relative to its pivot); positive
  turns the wheel to the left.  The wheel centre lies ``h`` below the steering joint
  along the steering axis, so steering does not move it.
* Wheel order everywhere: 1 front-left, 2 rear-left, 3 rear-right, 4 front-right.

All arrays are numpy float arrays; per-wheel quantities have a leading axis of 4.
"""

from __future__ import annotations

from enum import Enum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipctl.core.kinematics import _kernels as kk
from slipctl.core.kinematics.rotations import _EZ, KinematicsError, rot_y, rot_z
from slipctl.core.rover.preset import RoverGeometry

FloatArray = NDArray[np.float64]

#: Index of the rocker (0 = left, 1 = right) carrying each wheel 1-4 (the kernels' table).
WHEEL_ROCKER: tuple[int, ...] = tuple(int(r) for r in kk.ROCKER)

_ZERO2 = np.zeros(2)
_ZERO2.setflags(write=False)


def _mat(R: ArrayLike) -> FloatArray:
    return np.ascontiguousarray(R, dtype=float).reshape(3, 3)


def _vec3(v: ArrayLike) -> FloatArray:
    return np.ascontiguousarray(v, dtype=float).reshape(3)


# --------------------------------------------------------------------------- forward kinematics


def wheel_rocker_angles(q: ArrayLike) -> FloatArray:
    """Per-wheel rocker angle [rad] (4,) from ``q = (q_left, q_right)``."""
    qa = np.asarray(q, dtype=float).reshape(2)
    return np.asarray(qa[list(WHEEL_ROCKER)], dtype=float)


def rocker_rotations(R: ArrayLike, q: ArrayLike) -> FloatArray:
    """Rocker frame -> odom rotation of each wheel's rocker, shape (4, 3, 3) [-]."""
    m = np.asarray(R, dtype=float)
    return np.stack([m @ rot_y(a) for a in wheel_rocker_angles(q)])


def _pivots(geom: RoverGeometry) -> FloatArray:
    """Rocker pivot of each wheel's rocker in base_link (4, 3) [m]."""
    d = geom.d
    return np.array([[0.0, d, 0.0], [0.0, d, 0.0], [0.0, -d, 0.0], [0.0, -d, 0.0]])


def _arms(geom: RoverGeometry) -> FloatArray:
    """Pivot -> wheel centre in the rocker frame (4, 3) [m]: (+-l, 0, -h)."""
    l, h = geom.l, geom.h
    return np.array([[l, 0.0, -h], [-l, 0.0, -h], [-l, 0.0, -h], [l, 0.0, -h]])


def _q2(q: ArrayLike) -> FloatArray:
    return np.ascontiguousarray(q, dtype=float).reshape(2)


def wheel_centres_body(geom: RoverGeometry, q: ArrayLike) -> FloatArray:
    """Wheel centres in base_link (4, 3) [m] for rocker angles ``q`` [rad]:
    ``pivot_i + Ry(q_i) (+-l, 0, -h)``."""
    out = np.empty((4, 3))
    kk.centres_body(geom.l, geom.d, geom.h, _q2(q), out)
    return out


def wheel_centres(geom: RoverGeometry, position: ArrayLike, R: ArrayLike,
                  q: ArrayLike) -> FloatArray:
    """Forward kinematics: wheel centres in odom (4, 3) [m].

    Parameters: base_link origin ``position`` in odom [m], attitude ``R``
    (base_link -> odom), rocker angles ``q = (q_left, q_right)`` [rad].
    """
    p = np.asarray(position, dtype=float).reshape(3)
    m = np.asarray(R, dtype=float)
    return np.asarray(p + wheel_centres_body(geom, q) @ m.T, dtype=float)


def joint_transforms(geom: RoverGeometry, q: ArrayLike, delta: ArrayLike,
                     spin: ArrayLike | None = None) -> tuple[FloatArray, FloatArray]:
    """Forward kinematics joint by joint: each child link's pose in its parent link.

    Rows: rocker joints (left, right; parent base_link), steering joints of wheels 1-4
    (parent: the wheel's rocker), wheel joints 1-4 (parent: their steering link), as in
    ``sim_bridge/urdf.py``.  Rocker angles ``q`` [rad] about y at the pivots
    ``(0, +-d, 0)``, steering ``delta`` [rad] (4,) about z at ``(+-l, 0, 0)``, wheel
    ``spin`` [rad] (4,) about y at ``(0, 0, -h)`` (None: 0).  Returns origins (10, 3) [m]
    and rotations (10, 3, 3) [-]; a wheel's chain composes to :func:`wheel_centres_body`.
    """
    qa = np.asarray(q, dtype=float).reshape(2)
    dl = np.asarray(delta, dtype=float).reshape(4)
    sp = np.zeros(4) if spin is None else np.asarray(spin, dtype=float).reshape(4)
    arms = _arms(geom)
    origins = np.zeros((10, 3))
    origins[0:2] = _pivots(geom)[[0, 2]]
    origins[2:6, 0] = arms[:, 0]          # steering axis at (+-l, 0, 0) of the rocker
    origins[6:10, 2] = arms[:, 2]         # wheel centre h below the steering joint
    rots = np.stack([rot_y(a) for a in qa] + [rot_z(a) for a in dl] + [rot_y(a) for a in sp])
    return origins, rots


def wheel_forward_axes(R: ArrayLike, q: ArrayLike, delta: ArrayLike) -> FloatArray:
    """Unit forward (rolling) direction of each wheel in odom (4, 3) [-].

    ``R Ry(q_i) Rz(delta_i) x`` for steering angles ``delta`` [rad] (4,).
    """
    rr = rocker_rotations(R, q)
    dl = np.asarray(delta, dtype=float).reshape(4)
    return np.stack([rr[i] @ np.array([np.cos(dl[i]), np.sin(dl[i]), 0.0]) for i in range(4)])


def azimuth(vectors: ArrayLike) -> FloatArray:
    """Heading angle in the odom x-y plane [rad] of each vector (..., 3): atan2(y, x)."""
    v = np.asarray(vectors, dtype=float)
    return np.asarray(np.arctan2(v[..., 1], v[..., 0]), dtype=float)


def wheel_centre_velocities(geom: RoverGeometry, R: ArrayLike, q: ArrayLike,
                            v0: ArrayLike, omega0: ArrayLike,
                            q_dot: ArrayLike | None = None) -> FloatArray:
    """Eq. 14-15: wheel-centre velocities in odom (4, 3) [m/s].

    ``v_wi = v0 + omega0 x P_0wi + (R y q_dot_i) x P_1wi``: body linear velocity
    ``v0`` [m/s] and angular velocity ``omega0`` [rad/s] both *in odom* (convert a
    base_link twist with :func:`body_twist_to_odom`), rocker rates ``q_dot``
    [rad/s] (``None`` = 0).  Steering rates do not move the wheel centre.
    """
    out = np.empty((4, 3))
    kk.centre_velocities(geom.l, geom.d, geom.h, _mat(R), _q2(q),
                         _ZERO2 if q_dot is None else _q2(q_dot), _vec3(v0), _vec3(omega0),
                         out)
    return out


# --------------------------------------------------------------------------- wheel-terrain frame


def wheel_terrain_frame(normal: ArrayLike, phi: ArrayLike) -> FloatArray:
    """Eq. 16-17: the wheel-terrain frame ``A_wi`` (wheel frame -> odom), shape (..., 3, 3).

    Parameters
    ----------
    normal : array_like (..., 3)
        Contact-plane normal ``[A, B, C]`` in odom (any length, ``C > 0``) [-].
    phi : array_like (...)
        Wheel heading angle [rad]: azimuth of the wheel's forward direction in the
        odom x-y plane (the paper's ``phi_wi``).

    Returns
    -------
    ndarray
        Columns: ``x_w`` = the heading direction ``(cos phi, sin phi, 0)`` lifted
        vertically onto the contact plane, ``z_w`` = the unit normal, ``y_w = z_w x x_w``.
        This equals the paper's closed form (its ``tan phi`` divided out, so it also
        holds at ``phi = +-90 deg`` and keeps the direction for ``cos phi < 0``).
        Velocities transform as ``wv = A^T v`` (Eq. 16).
    """
    n = np.asarray(normal, dtype=float)
    ph = np.asarray(phi, dtype=float)
    shape = np.broadcast_shapes(n.shape[:-1], ph.shape)
    nb = np.ascontiguousarray(np.broadcast_to(n, (*shape, 3))).reshape(-1, 3)
    pb = np.ascontiguousarray(np.broadcast_to(ph, shape)).reshape(-1)
    A = np.empty((nb.shape[0], 3, 3))
    if kk.terrain_frames(nb, pb, A):
        raise KinematicsError(f"degenerate contact normal {n.tolist()} for heading "
                              f"{ph.tolist()} rad")
    return A.reshape((*shape, 3, 3))


def to_wheel_terrain(A: ArrayLike, v: ArrayLike) -> FloatArray:
    """Eq. 16: vectors ``v`` (..., 3) in odom expressed in frames ``A`` (..., 3, 3)."""
    a = np.asarray(A, dtype=float)
    vv = np.asarray(v, dtype=float)
    shape = np.broadcast_shapes(a.shape[:-2], vv.shape[:-1])
    ab = np.ascontiguousarray(np.broadcast_to(a, (*shape, 3, 3))).reshape(-1, 3, 3)
    vb = np.ascontiguousarray(np.broadcast_to(vv, (*shape, 3))).reshape(-1, 3)
    out = np.empty((ab.shape[0], 3))
    kk.in_frames(ab, vb, out)
    return out.reshape((*shape, 3))


# --------------------------------------------------------------------------- contact normals


class NormalMethod(Enum):
    """How the wheel-terrain contact normals are estimated from measurable data."""

    #: The body z axis (IMU attitude only).  Exact only when the body is parallel to
    #: the terrain (flat plane, rockers at zero).
    BODY = "body"
    #: One least-squares plane through the four wheel centres (IMU + rocker angles).
    PLANE = "plane"
    #: Per wheel: the plane through the wheel, its rocker mate and the wheel at the
    #: same end on the other side (IMU + rocker angles).  Default.
    TRIANGLE = "triangle"

    @classmethod
    def parse(cls, text: str) -> NormalMethod:
        """Parse ``"body"``, ``"plane"`` or ``"triangle"`` (case-insensitive)."""
        key = str(text).strip().lower()
        for m in cls:
            if m.value == key:
                return m
        raise KinematicsError(f"unknown normal method {text!r}; allowed: "
                         f"{', '.join(m.value for m in cls)}")


def _upward(n: ArrayLike) -> FloatArray:
    """Unit vectors (..., 3) with a non-negative z component."""
    a = np.asarray(n, dtype=float)
    rows = np.ascontiguousarray(a).reshape(-1, 3)
    out = np.empty_like(rows)
    if kk.unit_upward(rows, out):
        raise KinematicsError(f"normal vectors {a.tolist()} hold a zero row")
    return out.reshape(a.shape)


def estimate_contact_normals(centres: ArrayLike, R: ArrayLike | None = None,
                             method: NormalMethod = NormalMethod.TRIANGLE) -> FloatArray:
    """Estimated unit contact normals in odom (4, 3) [-], pointing up.

    Parameters
    ----------
    centres : array_like (4, 3)
        Wheel centres in odom [m] (:func:`wheel_centres`; only their relative
        positions matter, so the body position may be zero).
    R : array_like (3, 3), optional
        Body attitude; needed for :attr:`NormalMethod.BODY` only.
    method : NormalMethod
        The estimate, see :class:`NormalMethod`.

    Notes
    -----
    On a single plane every wheel centre lies one loaded radius above it, so the
    plane through the centres is parallel to the terrain and PLANE and TRIANGLE are
    exact (for equal sinkage).  On rough terrain they give chord slopes between the
    contact points, not the local tangent under each wheel; see docs/controller-core.md.
    """
    c = np.asarray(centres, dtype=float).reshape(4, 3)
    if method is NormalMethod.BODY:
        if R is None:
            raise KinematicsError("NormalMethod.BODY needs the body attitude R")
        z = np.asarray(R, dtype=float) @ _EZ
        return np.asarray(np.tile(_upward(z), (4, 1)), dtype=float)
    if method is NormalMethod.PLANE:
        centred = c - c.mean(axis=0)
        _, _, vt = np.linalg.svd(centred)
        return np.asarray(np.tile(_upward(vt[-1]), (4, 1)), dtype=float)
    out = np.empty((4, 3))
    if kk.triangle_normals(np.ascontiguousarray(c), out):
        raise KinematicsError(f"wheel centres {c.tolist()} are collinear")
    return out


# ------------------------------------------------------------------------ terrain-frame velocities


def normals_or_estimate(geom: RoverGeometry, R: FloatArray, q: ArrayLike,
             normals: ArrayLike | None) -> FloatArray:
    """The given contact normals made unit and upward, or the TRIANGLE estimate."""
    if normals is None:
        return contact_normals(geom, R, q)
    return _upward(np.asarray(normals, dtype=float).reshape(4, 3))


def wheel_terrain_velocities(geom: RoverGeometry, R: ArrayLike, q: ArrayLike,
                             delta: ArrayLike, v0: ArrayLike, omega0: ArrayLike,
                             q_dot: ArrayLike | None = None,
                             normals: ArrayLike | None = None) -> FloatArray:
    """Wheel-centre velocities in each *steered* wheel's terrain frame (4, 3) [m/s].

    Columns: longitudinal (along the wheel heading), lateral (left), normal.  Body
    twist ``v0`` [m/s], ``omega0`` [rad/s] in odom, measured steering ``delta`` [rad];
    ``normals`` default: TRIANGLE estimate.  This is what slip estimation needs.
    """
    m = _mat(R)
    nrm = normals_or_estimate(geom, m, q, normals)
    out = np.empty((4, 3))
    if kk.steered_velocities(geom.l, geom.d, geom.h, m, _q2(q),
                             _ZERO2 if q_dot is None else _q2(q_dot),
                             np.ascontiguousarray(delta, dtype=float).reshape(4),
                             _vec3(v0), _vec3(omega0), nrm, out):
        raise KinematicsError(f"degenerate contact normals {nrm.tolist()}")
    return out


def contact_normals(geom: RoverGeometry, R: ArrayLike, q: ArrayLike) -> FloatArray:
    """The controller's contact-normal estimate (4, 3) [-]: TRIANGLE from attitude ``R``
    (base_link -> odom) and rocker angles ``q`` [rad].

    The one estimate both the inverse kinematics and the slip estimator use (the
    other :class:`NormalMethod` values are kept for comparisons, docs/controller-core.md).
    """
    m = _mat(R)
    centres = np.empty((4, 3))
    kk.rotate_rows(m, wheel_centres_body(geom, q), centres)
    out = np.empty((4, 3))
    if kk.triangle_normals(centres, out):
        raise KinematicsError(f"wheel centres {centres.tolist()} are collinear")
    return out
