"""Time-series helpers on piecewise-linear interpolants (pure numpy)."""

from __future__ import annotations

import numpy as np


def integrate(t: np.ndarray, y: np.ndarray, t0: float, t1: float) -> float:
    """Integral of the piecewise-linear interpolant of ``y(t)`` over ``[t0, t1]``.

    ``y`` may be 1-D or (n, k) (integrated per column, returned summed). Outside
    the sampled range the integrand is taken as zero.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if y.ndim == 2:
        return float(sum(integrate(t, y[:, j], t0, t1) for j in range(y.shape[1])))
    if t.size < 2 or t1 <= t0:
        return 0.0
    a, b = max(t0, float(t[0])), min(t1, float(t[-1]))
    if b <= a:
        return 0.0
    inside = (t > a) & (t < b)
    tt = np.concatenate(([a], t[inside], [b]))
    yy = np.concatenate(([np.interp(a, t, y)], y[inside], [np.interp(b, t, y)]))
    return float(np.trapezoid(yy, tt))


def value_at(t: np.ndarray, y: np.ndarray, at: float) -> float:
    """Linear interpolation of ``y(t)`` at time ``at`` (clamped at the ends)."""
    return float(np.interp(at, np.asarray(t, float), np.asarray(y, float)))
