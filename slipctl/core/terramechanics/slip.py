"""Slip ratio (Eq. 3), compiled (numba): the ufunc, its scalar kernel, and Eq. 3
inverted as a kernel for the terramechanics loops.

Eq. 3 inverted for arrays, driving power (Eq. 5) and tractive efficiency (Eq. 6) are
in :mod:`slipctl.core.terramechanics.travel` (numpy only: the command path imports
no numba).  All functions take numpy arrays or scalars and broadcast.
"""

from __future__ import annotations

import numpy as np
from numba import njit, vectorize
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

#: Speeds below this [m/s] count as standstill in :func:`slip_ratio`.
STANDSTILL_SPEED = 1e-6


@njit(cache=True, nogil=True)
def slip_ratio_scalar(v: float, omega: float, r_s: float, eps: float) -> float:
    """Eq. 3 for one wheel (see :func:`slip_ratio`): v [m/s], omega [rad/s], r_s [m]."""
    u = r_s * omega
    if u + v < 0.0:              # reverse travel: mirror so both move forwards on balance
        u, v = -u, -v
    if abs(u) <= eps and abs(v) <= eps:
        return 0.0
    den = u if u >= v else v
    if not abs(den) > eps:
        return 0.0
    s = (u - v) / den
    return min(max(s, -1.0), 1.0)


_slip_ratio = vectorize(["float64(float64, float64, float64, float64)"], cache=True,
                        nopython=True)(slip_ratio_scalar.py_func)


def slip_ratio(v: ArrayLike, omega: ArrayLike, r_s: ArrayLike,
               eps: float = STANDSTILL_SPEED) -> FloatArray:
    """Slip ratio of Eq. 3 [-], in [-1, 1].

    Parameters
    ----------
    v : array_like
        Longitudinal travel velocity of the wheel centre [m/s].
    omega : array_like
        Wheel angular velocity [rad/s].
    r_s : array_like
        Shearing radius [m].
    eps : float
        Speed [m/s] under which both ``r_s*omega`` and ``v`` count as zero.

    Returns
    -------
    ndarray
        ``(r_s*omega - v) / (r_s*omega)`` when ``r_s*omega >= v`` (driving,
        0 <= s <= 1) and ``(r_s*omega - v) / v`` otherwise (skidding, -1 <= s < 0).
        Both speeds below ``eps`` give 0 (standstill: defined and finite).
        Reverse motion is handled by symmetry: the slip of (-v, -omega) equals
        that of (v, omega); the direction of travel is that of ``r_s*omega + v``,
        so a locked wheel sliding backwards is a skid (s = -1) like one sliding
        forwards.  Broadcasts (a compiled ufunc of :func:`slip_ratio_scalar`).
    """
    return np.asarray(_slip_ratio(v, omega, r_s, float(eps)), dtype=float)


@njit(cache=True, nogil=True)
def travel_speed_scalar(r_s: float, s: float) -> float:
    """Travel speed per unit wheel rate, ``v / omega`` [m/rad], at slip s [-] (Eq. 3
    inverted): ``r_s (1 - s)`` driving (s >= 0), ``r_s / (1 + s)`` skidding (s < 0)."""
    return r_s * (1.0 - s) if s >= 0.0 else r_s / (1.0 + s)
