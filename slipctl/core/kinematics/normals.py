"""Contact-normal estimates for any number of wheels (used by
:mod:`slipctl.core.kinematics.general`; the choice is explained in its docstring).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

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
