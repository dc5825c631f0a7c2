"""Scene geometry for a 3-D panel: the terrain mesh and the wheel-soil contact arrows.

Pure numpy (no rclpy): :mod:`slipctl.foxglove.markers` wraps the results in
visualization_msgs messages.

* :func:`terrain_triangles`: the heightfield resampled every ``step`` metres and
  split into triangles the way Bullet splits its cells (diagonal from ``(i+1, j)`` to
  ``(i, j+1)``, see :mod:`slipctl.core.terrain.heightfield`), vertices in the terrain frame (origin
  at the grid corner ``(x0, y0)``), coloured by height.
* :func:`contact_arrows`: each wheel's contact force, any number of wheels (the
  ``/sim/wheel_wrench/wheel_N`` force, given in the wheel-terrain frame forward /
  lateral / normal) as an arrow in odom from the contact point ``r`` below the wheel
  centre along the terrain normal.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipctl.core.errors import DomainError
from slipctl.core.kinematics.normals import azimuth, wheel_terrain_frame
from slipctl.core.kinematics.rotations import KinematicsError
from slipctl.core.terrain.heightfield import Heightfield

FloatArray = NDArray[np.float64]

#: Height colours [r, g, b] [-] at the lowest and the highest vertex (sand to dark).
LOW_COLOUR = (0.86, 0.76, 0.58)
HIGH_COLOUR = (0.45, 0.33, 0.22)


class SceneError(DomainError):
    """A scene cannot be built from the inputs (bad step, degenerate wheel state)."""


def terrain_triangles(hf: Heightfield, step: float = 0.1) -> tuple[FloatArray, FloatArray]:
    """Triangle list of the terrain: ``(points (3M, 3) [m], colours (3M, 4) [-])``.

    ``step`` [m] is the wanted vertex spacing; the grid is sampled every
    ``max(1, round(step / dx))`` samples (the last row and column always kept), so
    vertices are exact heightfield samples.  Points are in the terrain frame (grid
    corner at the origin); every three consecutive points form one triangle,
    counter-clockwise seen from above.
    """
    if not np.isfinite(step) or step <= 0.0:
        raise SceneError(f"terrain step {step!r} m must be finite and > 0")
    h = hf.heights
    ny, nx = h.shape

    def picks(n: int, spacing: float) -> NDArray[np.int64]:
        stride = max(1, round(step / spacing))
        idx = np.arange(0, n, stride)
        return idx if idx[-1] == n - 1 else np.append(idx, n - 1)

    ix, iy = picks(nx, hf.dx), picks(ny, hf.dy)
    xs, ys = ix * hf.dx, iy * hf.dy
    z = h[np.ix_(iy, ix)]
    gx, gy = np.meshgrid(xs, ys)
    verts = np.stack([gx, gy, z], axis=-1)                     # (len(iy), len(ix), 3)
    a, b = verts[:-1, :-1], verts[:-1, 1:]                     # (i, j), (i+1, j)
    c, d = verts[1:, :-1], verts[1:, 1:]                       # (i, j+1), (i+1, j+1)
    lower = np.stack([a, b, c], axis=2).reshape(-1, 3)
    upper = np.stack([b, d, c], axis=2).reshape(-1, 3)
    tri = np.stack([lower.reshape(-1, 3, 3), upper.reshape(-1, 3, 3)], axis=1)
    points = tri.reshape(-1, 3)
    lo, hi = float(z.min()), float(z.max())
    t = (points[:, 2] - lo) / (hi - lo) if hi > lo else np.zeros(len(points))
    rgb = np.outer(1.0 - t, LOW_COLOUR) + np.outer(t, HIGH_COLOUR)
    colours = np.column_stack([rgb, np.ones(len(points))])
    return np.asarray(points, dtype=float), np.asarray(colours, dtype=float)


def contact_arrows(centres: ArrayLike, forward: ArrayLike, normals: ArrayLike,
                   radius: float, forces: ArrayLike, scale: float = 0.002
                   ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Contact-force arrows of the ``w`` wheels of any rover in odom.

    Parameters
    ----------
    centres : (w, 3) wheel centres in odom [m].
    forward : (w, 3) each wheel's forward (rolling) direction in odom [-].
    normals : (w, 3) terrain normals in odom (/sim/contact_normals, or an estimate) [-].
    radius : wheel radius [m].
    forces : (w, 3) wheel-soil force [N] in each wheel-terrain frame (forward,
        lateral, normal), as /sim/wheel_wrench/wheel_N carries it.
    scale : arrow length per newton [m/N].

    Returns
    -------
    (starts, ends, centres) : (w, 3) each [m]: arrow tail at the contact point ``radius``
    below the centre along the normal, head at ``tail + scale * force`` (odom), and the
    wheel centres.
    """
    c = np.asarray(centres, dtype=float)
    w = c.shape[0]
    try:
        f = np.asarray(forces, dtype=float).reshape(w, 3)
        n = np.asarray(normals, dtype=float).reshape(w, 3)
        fwd = np.asarray(forward, dtype=float).reshape(w, 3)
    except ValueError as exc:
        raise SceneError(f"wheel forces, normals and directions must be ({w}, 3): {exc}"
                         ) from None
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(n))):
        raise SceneError(f"non-finite wheel forces {f.tolist()} or normals {n.tolist()}")
    try:
        A = wheel_terrain_frame(n, azimuth(fwd))
    except KinematicsError as exc:       # a degenerate normal
        raise SceneError(str(exc)) from None
    unit = A[:, :, 2]
    starts = c - radius * unit
    ends = starts + scale * np.einsum("wij,wj->wi", A, f)
    return np.asarray(starts, dtype=float), np.asarray(ends, dtype=float), c
