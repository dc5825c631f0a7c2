"""The compiled quaternion -> matrix formula (numba): the one of the project, called
from Python through :func:`slipctl.core.kinematics.rotations.quat_matrix_into` and
from other compiled kernels (the simulator's contact kernel) directly."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def quat_matrix_into(x: float, y: float, z: float, w: float, R: np.ndarray) -> None:
    """Write the rotation matrix of the *unit* quaternion (x, y, z, w) [-] into ``R`` (3, 3).

    The caller guarantees unit length.
    """
    R[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    R[0, 1] = 2.0 * (x * y - z * w)
    R[0, 2] = 2.0 * (x * z + y * w)
    R[1, 0] = 2.0 * (x * y + z * w)
    R[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    R[1, 2] = 2.0 * (y * z - x * w)
    R[2, 0] = 2.0 * (x * z - y * w)
    R[2, 1] = 2.0 * (y * z + x * w)
    R[2, 2] = 1.0 - 2.0 * (x * x + y * y)
