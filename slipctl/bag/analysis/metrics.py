"""The paper's run metrics from recorded time series (pure numpy, no ROS).

Table 3 of the paper compares methods by the *effective work* of the wheel
motors and the *time* taken to traverse ``x0`` from 1.5 m to 4 m.  Here:

* the window ``[t_from, t_to]`` is bounded by the first times the body
  position ``x`` [m] reaches ``x_from`` and ``x_to`` (linear interpolation
  between samples);
* effective work [J] = integral over the window of the motor power
  ``sum_i tau_i * omega_i`` [W] (wheel-joint effort [N*m] times velocity
  [rad/s]), trapezoidal on the piecewise-linear interpolant of the samples;
* chatter: the RMS of the change from one sample to the next of a signal sampled once
  a period (the wheel commands [rad/s], the wheel efforts [N*m]) over the window,
  per wheel: a period-to-period limit cycle shows here and not in a mean;
* slip spread [-] = time mean of ``max_i s_i - min_i s_i`` (how far the
  wheels' slips are from "equal slip"); slip std [-] = time mean of the
  across-wheel standard deviation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slipctl.core.errors import DomainError
from slipctl.core.offline.series import integrate, value_at

__all__ = ["Window", "WindowError", "crossing_time", "integrate", "slip_stats", "step_rms",
           "value_at", "wheel_power", "window", "work"]


class WindowError(DomainError):
    """The requested x range is not covered by the run."""


def crossing_time(t: np.ndarray, x: np.ndarray, level: float) -> float:
    """First time [s] at which ``x`` [m] reaches ``level`` (interpolated).

    Raises WindowError (with the run's x range) if it never does.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.size == 0:
        raise WindowError("no position samples")
    idx = np.flatnonzero(x >= level)
    if idx.size == 0:
        raise WindowError(f"x never reaches {level:g} m (run covers x = "
                          f"{np.nanmin(x):.3f} .. {np.nanmax(x):.3f} m)")
    k = int(idx[0])
    if k == 0:
        if x[0] > level:
            raise WindowError(f"the run starts at x = {x[0]:.3f} m, past {level:g} m: the "
                              "crossing is not in the bag")
        return float(t[0])
    x0, x1 = x[k - 1], x[k]
    frac = 0.0 if x1 == x0 else (level - x0) / (x1 - x0)
    return float(t[k - 1] + frac * (t[k] - t[k - 1]))


@dataclass(frozen=True)
class Window:
    """A time window [s] and the x range [m] that defined it (None: whole run)."""

    t_from: float
    t_to: float
    x_from: float | None = None
    x_to: float | None = None

    @property
    def duration(self) -> float:
        """Window length [s]."""
        return self.t_to - self.t_from


def window(t_x: np.ndarray, x: np.ndarray, x_from: float | None, x_to: float | None,
           t_all: tuple[float, float]) -> Window:
    """The window bounded by the x crossings, or by ``t_all`` where a bound is None."""
    t0 = crossing_time(t_x, x, x_from) if x_from is not None else t_all[0]
    t1 = crossing_time(t_x, x, x_to) if x_to is not None else t_all[1]
    if x_from is not None and x_to is not None and x_to <= x_from:
        raise WindowError(f"--x-to {x_to:g} m must be greater than --x-from {x_from:g} m")
    if t1 <= t0:
        raise WindowError(f"empty window: t_from {t0:.3f} s >= t_to {t1:.3f} s")
    return Window(t0, t1, x_from, x_to)


def wheel_power(effort: np.ndarray, velocity: np.ndarray) -> np.ndarray:
    """Per-sample, per-wheel motor power ``tau * omega`` [W] from (n, k) arrays [N*m], [rad/s]."""
    return np.asarray(effort, float) * np.asarray(velocity, float)


def work(t: np.ndarray, effort: np.ndarray, velocity: np.ndarray, w: Window
         ) -> tuple[float, float, list[float]]:
    """(effective work, positive-power work, per-wheel work) [J] over the window."""
    p = wheel_power(effort, velocity)
    per = [integrate(t, p[:, j], w.t_from, w.t_to) for j in range(p.shape[1])]
    pos = integrate(t, np.clip(p.sum(axis=1), 0.0, None), w.t_from, w.t_to)
    return float(sum(per)), pos, per


def slip_stats(t: np.ndarray, slip: np.ndarray, w: Window) -> dict[str, object]:
    """Per-wheel mean slip, mean spread (max-min) and mean across-wheel std in the window [-].

    The means are time means (integral / covered duration), so uneven sampling, or slip
    samples covering only part of the window, do not bias them.
    """
    s = np.asarray(slip, float)
    t = np.asarray(t, float)
    # average over the part of the window the slip samples cover
    d = min(w.t_to, float(t[-1])) - max(w.t_from, float(t[0]))
    if d <= 0.0:
        raise WindowError(f"no slip samples inside t = {w.t_from:.3f} .. {w.t_to:.3f} s")
    mean = [integrate(t, s[:, j], w.t_from, w.t_to) / d for j in range(s.shape[1])]
    spread = integrate(t, s.max(axis=1) - s.min(axis=1), w.t_from, w.t_to) / d
    std = integrate(t, s.std(axis=1), w.t_from, w.t_to) / d
    return {"mean_per_wheel": mean, "spread_mean": spread, "std_mean": std}


def step_rms(t: np.ndarray, values: np.ndarray, w: Window) -> list[float | None]:
    """Per column, the RMS of the change between consecutive samples inside the window.

    ``values`` (n, k) in the signal's unit (rad/s for commands, N*m for efforts), one
    sample a control period; pairs with a non-finite member are left out, and a column
    with no pair inside ``[t_from, t_to]`` gives None.
    """
    t = np.asarray(t, float)
    v = np.asarray(values, float).reshape(t.size, -1)
    inside = (t >= w.t_from) & (t <= w.t_to)
    d = np.diff(v[inside], axis=0)
    out: list[float | None] = []
    for j in range(v.shape[1]):
        dj = d[np.isfinite(d[:, j]), j]
        out.append(float(np.sqrt(np.mean(dj * dj))) if dj.size else None)
    return out
