"""Eq. 3 inverted (the travel ratio, Eq. 12's wheel speed), driving power (Eq. 5) and
tractive efficiency (Eq. 6): numpy only.

Kept apart from :mod:`slipctl.core.terramechanics.slip` (Eq. 3 itself, a compiled
numba ufunc) so that the command path (:mod:`slipctl.core.control.modes`, the wheel
command mux) imports no numba: the controller's mux is up and commanding before
numba's import (docs/BENCHMARKS.md, "The controller's start").
All functions take numpy arrays or scalars and broadcast.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def travel_ratio(s: ArrayLike) -> FloatArray:
    """``v / (r_s * omega)`` implied by a slip ratio s [-] (Eq. 3 inverted) [-].

    ``1 - s`` for driving (s >= 0) and ``1 / (1 + s)`` for skidding (s < 0);
    continuous at s = 0.  s = -1 (locked wheel) gives ``inf``.
    """
    s_a = np.asarray(s, dtype=float)
    with np.errstate(divide="ignore"):
        return np.asarray(np.where(s_a >= 0.0, 1.0 - s_a, 1.0 / (1.0 + s_a)), dtype=float)


def wheel_speed_for(v: ArrayLike, s: ArrayLike, r_s: ArrayLike) -> FloatArray:
    """Angular velocity [rad/s] giving travel speed v [m/s] at slip s [-] (Eq. 12)."""
    return np.asarray(np.asarray(v, dtype=float)
                      / (np.asarray(r_s, dtype=float) * travel_ratio(s)), dtype=float)


def driving_power(torque: ArrayLike, v: ArrayLike, s: ArrayLike, r_s: ArrayLike) -> FloatArray:
    """Motor power ``P = T*omega = T*v / [r_s*(1 - s)]`` of Eq. 5 [W].

    Parameters: driving torque T [N*m], travel speed v [m/s], slip s [-], shearing
    radius r_s [m].  For skid (s < 0) the inverse of Eq. 3 is used consistently.
    """
    omega = wheel_speed_for(v, s, r_s)
    return np.asarray(np.asarray(torque, dtype=float) * omega, dtype=float)


def tractive_efficiency(drawbar_pull: ArrayLike, torque: ArrayLike, s: ArrayLike,
                        r_s: ArrayLike) -> FloatArray:
    """Tractive efficiency ``TE = F_DP*r_s*(1 - s) / T`` of Eq. 6 [-].

    Parameters: drawbar pull F_DP [N], driving torque T [N*m], slip s [-],
    shearing radius r_s [m].  Returns NaN where T = 0 (efficiency undefined).
    """
    t = np.asarray(torque, dtype=float)
    num = np.asarray(drawbar_pull, dtype=float) * np.asarray(r_s, dtype=float) * travel_ratio(s)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.asarray(np.where(t != 0.0, num / np.where(t == 0.0, 1.0, t), np.nan),
                          dtype=float)
