"""El-Dorado II's wheel frames in closed form: the reference the transform-tree tests
compare against, now that the four-wheel kernels are gone (issue 27).

Wheel i (1 FL, 2 RL on the left rocker; 3 RR, 4 FR on the right) hangs ``(x_i, 0, -h)``
below its rocker's pivot ``(0, y_i, 0)`` (``(x_i, y_i, -h)`` = :data:`OFFSETS`,
``(+-l, +-d, -h)`` of config/rovers/eldorado2.urdf: l 0.25, d 0.22, h 0.20 m); the
rocker turns about its pivot's y axis by its angle q, the steering about the steering
link's z by delta_i, the wheel about its own y.  The numbers are written here, not read
from the rover file: the reference stays independent of the code it checks.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipctl.core.kinematics.rotations import rot_y, rot_z

FloatArray = NDArray[np.float64]
#: Which rocker angle (0: left, 1: right) carries each wheel.
SIDE = (0, 0, 1, 1)
#: Half wheelbase l, half track d, steering-to-wheel drop h [m] (Eq. 15).
L, D, H = 0.25, 0.22, 0.20
#: Wheel centres in base_link at zero joints, wheels 1-4 (4, 3) [m].
OFFSETS = np.array([[L, D, -H], [-L, D, -H], [-L, -D, -H], [L, -D, -H]])
#: Mass [kg]: body 24, rockers 2 x 2, steering brackets 4 x 1, wheels 4 x 2.
MASS = 40.0
#: The joints, as /joint_states names them.
ROCKER_JOINTS = ("rocker_left_joint", "rocker_right_joint")
STEERING_JOINTS = tuple(f"steering_{i}_joint" for i in range(1, 5))
WHEEL_JOINTS = tuple(f"wheel_{i}_joint" for i in range(1, 5))


def wheel_centres(pos: ArrayLike, R: ArrayLike, q: ArrayLike) -> FloatArray:
    """Wheel centres (4, 3) [m] in odom for the base at ``pos`` [m], attitude ``R`` and
    rocker angles ``q`` (2,) [rad]."""
    out = []
    for (x, y, z), side in zip(OFFSETS, SIDE, strict=True):
        local = np.array([0.0, y, 0.0]) + rot_y(float(q[side])) @ np.array([x, 0.0, z])  # type: ignore[index]
        out.append(np.asarray(pos, dtype=float) + np.asarray(R) @ local)
    return np.array(out)


def wheel_forward_axes(R: ArrayLike, q: ArrayLike, delta: ArrayLike) -> FloatArray:
    """Each wheel's rolling direction (4, 3) [-]: ``R Ry(q) Rz(delta) x``."""
    x = np.array([1.0, 0.0, 0.0])
    return np.array([np.asarray(R) @ rot_y(float(q[side])) @ rot_z(float(d)) @ x  # type: ignore[index]
                     for side, d in zip(SIDE, np.asarray(delta, dtype=float), strict=True)])
