"""The clock offset between a motion recording and the encoders, found or refused (no ROS).

Two recorders rarely share a clock: motion capture stamps on its own, a driver
on the robot's.  Slip compares the two at the same instant, so the offset must
be known.  It is found from the speeds over the whole run: the lag ``L`` that
best correlates, averaged over the wheels, the driven speed of each wheel centre
``|v_drive,i(t + L)|`` (from the motion) with its circumferential speed
``|r_s omega_i(t)|`` (from the encoders).  Magnitudes, so that the starts, stops
and speed changes of the whole run all count (not only windows of straight
driving), and slip, which scales the circumferential speed, does not shift the
peak.  The lag grid is 10 ms over ``+- max_offset``, refined by golden section to
0.1 ms.

The fit is reported (:class:`OffsetFit`: the correlation at the lag, and at the
lag 0), and an offset is *found* only when the correlation reaches
``min_correlation`` (0.8) inside the search range; otherwise the estimate says
why it was not found, and the caller refuses to compute slip on a guess.
Clocks that do not overlap within the search range are said as such.

Units: times [s], speeds [m/s].
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from slipctl.core.offline.trajectory import Motion

FloatArray = NDArray[np.float64]

#: An estimated offset is accepted from this correlation on [-].
MIN_CORRELATION = 0.8
#: The time grid of the coarse search [s].
GRID = 0.01


@dataclass(frozen=True)
class OffsetFit:
    """The clock offset search: the best lag and how well it fits.

    Attributes
    ----------
    offset : motion clock minus encoder clock at the best lag [s].
    correlation : pooled correlation of the speed magnitudes there [-].
    at_zero : the same correlation at lag 0 [-].
    found : True if ``correlation >= min_correlation`` and the lag is not at the
        end of the search range.
    why : empty if found; else one clause saying why not.
    """

    offset: float
    correlation: float
    at_zero: float
    found: bool
    why: str = ""


def pooled_correlation(u: FloatArray, v: FloatArray) -> float:
    """Mean over the columns of the Pearson correlation of the finite pairs of two
    (n, k) arrays [-] (a column with fewer than 10 pairs or no variation is left
    out; NaN if every column is)."""
    rs = []
    for j in range(u.shape[1]):
        ok = np.isfinite(u[:, j]) & np.isfinite(v[:, j])
        if ok.sum() < 10:
            continue
        a, b = u[ok, j] - u[ok, j].mean(), v[ok, j] - v[ok, j].mean()
        den = float(np.sqrt((a @ a) * (b @ b)))
        if den > 0.0:
            rs.append(float(a @ b) / den)
    return float(np.mean(rs)) if rs else float("nan")


def overlap_problem(t_enc: FloatArray, m: Motion, max_offset: float) -> str:
    """Empty if the two clocks can overlap by at least 10 % of the shorter record
    within ``+- max_offset`` [s]; else the sentence that says they do not."""
    a, b = float(t_enc[0]), float(t_enc[-1])
    c, d = float(m.t[0]), float(m.t[-1])
    shortest = max(min(b - a, d - c), 1e-9)
    best = max(min(b + lag, d) - max(a + lag, c) for lag in (-max_offset, 0.0, max_offset,
                                                           float(np.clip(0.5 * (c + d - a - b),
                                                                         -max_offset,
                                                                         max_offset))))
    if best >= 0.1 * shortest:
        return ""
    return (f"the encoder clock (t = {a:.3f} .. {b:.3f} s) and the motion clock "
            f"({c:.3f} .. {d:.3f} s) do not overlap within the offset search range "
            f"+-{max_offset:g} s (their midpoints differ by {0.5 * (c + d - a - b):+.3f} s)")


def find_offset(score: Callable[[float], float], max_offset: float,
                min_correlation: float = MIN_CORRELATION) -> OffsetFit:
    """Maximise ``score(lag)`` over ``+- max_offset`` [s] (see the module docstring)."""
    def s(lag: float) -> float:
        v = score(lag)
        return v if math.isfinite(v) else -2.0

    lags = (np.arange(-max_offset, max_offset + 1e-9, GRID) if max_offset > 0
            else np.zeros(1))
    scores = np.array([s(float(x)) for x in lags])
    best = int(np.argmax(scores))
    a = float(lags[max(best - 1, 0)])
    b = float(lags[min(best + 1, len(lags) - 1)])
    g = (math.sqrt(5.0) - 1.0) / 2.0
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = s(c), s(d)
    while b - a > 1e-4:
        if fc > fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = s(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = s(d)
    lag = 0.5 * (a + b)
    corr, zero = score(lag), score(0.0)
    why = ""
    if not corr >= min_correlation:
        why = (f"the wheel speeds and the motion do not match at any clock offset in "
               f"+-{max_offset:g} s (best correlation {corr:.2f} at {lag:+.3f} s, needs "
               f"{min_correlation:g})")
    elif max_offset > 0 and abs(abs(lag) - max_offset) < 1.1 * GRID:
        why = (f"the best clock offset {lag:+.3f} s (correlation {corr:.2f}) is at the end "
               f"of the search range +-{max_offset:g} s: widen --max-offset")
    return OffsetFit(lag, corr, zero, not why, why)
