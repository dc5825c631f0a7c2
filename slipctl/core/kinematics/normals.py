"""Contact-normal estimates for any number of wheels (used by
:mod:`slipctl.core.kinematics.general`; the choice is explained in its docstring), and
the wheel-terrain frame of a normal and a heading (Eq. 16-17).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipctl.core.kinematics.rotations import KinematicsError
from slipctl.core.lazy import LazyModule

if TYPE_CHECKING:
    from slipctl.core.kinematics import _chain_kernels as kernels
else:   # numba at the first call, not at import (slipctl.core.lazy)
    kernels = LazyModule("slipctl.core.kinematics._chain_kernels", globals(), "kernels")

FloatArray = NDArray[np.float64]

#: Wheels closer than this to the base's x-z plane [m] are on its centre line.
CENTRE_LINE = 1e-6


def mates_from_table(centres: FloatArray) -> NDArray[np.int64]:
    """The two mates (w, 2) of each wheel for the triangle normal, from the wheel centres
    (w, 3) [m] in the base frame at the zero configuration.

    A wheel off the centre line: the nearest other wheel on its side, then the nearest
    wheel on the other side.  A wheel on the centre line: the nearest wheel on the left,
    then the nearest on the right.  -1, -1 (use the body z) when one of them is missing
    or the three centres are (nearly) collinear.  Ties go to the lower wheel index.
    """
    c = np.asarray(centres, dtype=float)
    w = c.shape[0]
    side = np.where(np.abs(c[:, 1]) < CENTRE_LINE, 0, np.sign(c[:, 1])).astype(int)
    out = -np.ones((w, 2), dtype=np.int64)
    for i in range(w):
        dist = np.linalg.norm(c - c[i], axis=1)
        dist[i] = np.inf
        groups = ((side == 1), (side == -1)) if side[i] == 0 else (
            (side == side[i]), (side == -side[i]))
        picks = []
        for g in groups:
            d = np.where(g, dist, np.inf)
            if np.isfinite(d).any():
                picks.append(int(np.argmin(d)))
        if len(picks) != 2:
            continue
        a, b = c[picks[0]] - c[i], c[picks[1]] - c[i]
        if np.linalg.norm(np.cross(a, b)) <= 1e-9 * max(1.0, float(a @ a + b @ b)):
            continue
        out[i] = picks
    return out


def plane_normals(centres: FloatArray, z_body: FloatArray) -> FloatArray:
    """One least-squares plane through all wheel centres (w, 3) [m]: its unit upward normal
    for every wheel (w, 3) [-]; the body z axis ``z_body`` when fewer than three wheels or
    the centres are collinear."""
    c = np.asarray(centres, dtype=float)
    w = c.shape[0]
    n = np.asarray(z_body, dtype=float).reshape(3)
    if w >= 3:
        _, s, vt = np.linalg.svd(c - c.mean(axis=0))
        if s[1] > 1e-9 * max(1.0, float(s[0])):
            n = vt[-1]
    n = n / np.linalg.norm(n)
    if n[2] < 0.0:
        n = -n
    return np.tile(n, (w, 1))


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
        vertically onto the contact plane, ``z_w`` = the unit normal, ``y_w = z_w x x_w``
        (the paper's closed form with its ``tan phi`` divided out, so it also holds at
        ``phi = +-90 deg``).  Velocities transform as ``wv = A^T v`` (Eq. 16).  The
        chain kernels build the same frames (:func:`~._chain_kernels.terrain_frames`).
    """
    n = np.asarray(normal, dtype=float)
    ph = np.asarray(phi, dtype=float)
    shape = np.broadcast_shapes(n.shape[:-1], ph.shape)
    nb = np.ascontiguousarray(np.broadcast_to(n, (*shape, 3))).reshape(-1, 3)
    pb = np.ascontiguousarray(np.broadcast_to(ph, shape)).reshape(-1)
    A = np.empty((nb.shape[0], 3, 3))
    if kernels.terrain_frames(nb, pb, A):
        raise KinematicsError(f"degenerate contact normal {n.tolist()} for heading "
                              f"{ph.tolist()} rad")
    return A.reshape((*shape, 3, 3))


def azimuth(vectors: ArrayLike) -> FloatArray:
    """Heading angle in the odom x-y plane [rad] of each vector (..., 3): atan2(y, x)."""
    v = np.asarray(vectors, dtype=float)
    return np.asarray(np.arctan2(v[..., 1], v[..., 0]), dtype=float)
