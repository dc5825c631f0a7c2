"""Pure-pursuit follower of a waypoint polyline: the experiments' ``/cmd_vel`` source.

From the planar pose (x, y, yaw) in odom it returns ``(v_d, yaw_rate)``: the desired
speed along the heading and the yaw rate ``v_d * kappa`` with the pure-pursuit
curvature ``kappa = 2 sin(alpha) / L`` towards the point one look-ahead distance
further along the path than the robot's projection on it (``alpha`` = bearing of
that point in the body frame, ``L`` = distance to it).  Progress along the path is
monotonic (the segment index never decreases), so a path that crosses itself is
followed in order.  The follower stops (0, 0) and latches ``done`` once the robot
is within ``goal_tolerance`` of the last waypoint or has passed it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipctl.core.validation import ParameterError, bounded, check_bounds, check_range

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PathFollowerParams:
    """Pure-pursuit settings.

    Attributes
    ----------
    speed : float
        Desired speed v_d [m/s] (> 0).
    lookahead : float
        Look-ahead distance [m] (> 0).
    goal_tolerance : float
        Distance to the last waypoint [m] at which the follower stops.
    yaw_rate_max : float
        Yaw-rate limit [rad/s].
    slow_down_distance : float
        Within this distance of the goal [m] the speed falls linearly to
        ``min_speed_fraction * speed`` (0 = no slow-down).
    min_speed_fraction : float
        Speed floor of the slow-down [-], in (0, 1].
    """

    speed: float = bounded(0.1, "desired body speed v_d [m/s]", lo=0.0, lo_open=True,
                           hi=5.0)
    lookahead: float = bounded(0.5, "pure-pursuit lookahead distance [m]", lo=0.0,
                               lo_open=True, hi=100.0)
    goal_tolerance: float = bounded(0.05, "distance to the end that counts as arrived [m]",
                                    lo=0.0, lo_open=True, hi=10.0)
    yaw_rate_max: float = bounded(0.5, "heading-correction yaw rate limit [rad/s]", lo=0.0,
                                  lo_open=True, hi=10.0)
    slow_down_distance: float = bounded(0.0, "speed falls linearly within this distance "
                                        "of the goal [m] (0: no slow-down)", lo=0.0,
                                        hi=1.0e4)
    min_speed_fraction: float = bounded(0.3, "speed floor of the slow-down [-]", lo=0.0,
                                        lo_open=True, hi=1.0)

    def __post_init__(self) -> None:
        check_bounds(self, "path")


@dataclass(frozen=True)
class FollowCommand:
    """Follower output: v_d [m/s], yaw_rate [rad/s], done, cross-track error [m]
    (positive = path to the robot's left), remaining path length [m], segment index."""

    v_d: float
    yaw_rate: float
    done: bool
    cross_track: float
    remaining: float
    segment: int


def straight_line(start: ArrayLike, heading: float, length: float) -> FloatArray:
    """Two waypoints (2, 2) [m]: from ``start`` (x, y) [m] along ``heading`` [rad].

    ``length`` [m] > 0.
    """
    check_range("path length", length, 0.0, None, lo_open=True)
    s = np.asarray(start, dtype=float).reshape(2)
    return np.stack([s, s + length * np.array([math.cos(heading), math.sin(heading)])])


class PathFollower:
    """Pure pursuit along a polyline of waypoints (N, 2) in odom [m], N >= 2."""

    def __init__(self, waypoints: ArrayLike, params: PathFollowerParams | None = None) -> None:
        w = np.asarray(waypoints, dtype=float)
        if w.ndim != 2 or w.shape[1] != 2 or w.shape[0] < 2 or not np.all(np.isfinite(w)):
            raise ParameterError(f"waypoints must be a finite (N >= 2, 2) array, got shape "
                                 f"{w.shape}")
        seg = np.diff(w, axis=0)
        lengths = np.linalg.norm(seg, axis=1)
        if np.any(lengths < 1e-9):
            raise ParameterError("waypoints contain repeated points (zero-length segment "
                                 f"{int(np.argmin(lengths))})")
        self.waypoints = w
        self.params = params or PathFollowerParams()
        self._seg = seg
        self._len = lengths
        self._cum = np.concatenate([[0.0], np.cumsum(lengths)])
        self.reset()

    @property
    def length(self) -> float:
        """Total path length [m]."""
        return float(self._cum[-1])

    def reset(self) -> None:
        """Start again from the first segment."""
        self._segment = 0
        self._done = False

    def _point_at(self, s: float) -> FloatArray:
        s = min(max(s, 0.0), self.length)
        i = min(int(np.searchsorted(self._cum, s, side="right")) - 1, len(self._len) - 1)
        return np.asarray(self.waypoints[i] + self._seg[i] * ((s - self._cum[i]) / self._len[i]),
                          dtype=float)

    def update(self, x: float, y: float, yaw: float) -> FollowCommand:
        """Command for the pose (x [m], y [m], yaw [rad]) in odom.

        A non-finite pose returns a stop (0, 0) without changing the state.
        """
        p = self.params
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(yaw)):
            return FollowCommand(0.0, 0.0, self._done, 0.0, 0.0, self._segment)
        pos = np.array([x, y])
        last = len(self._len) - 1
        # advance while the projection lies beyond the current segment's end
        while True:
            j = self._segment
            t = float((pos - self.waypoints[j]) @ self._seg[j]) / float(self._len[j]) ** 2
            if t > 1.0 and self._segment < last:
                self._segment += 1
                continue
            break
        i = self._segment
        rel = pos - self.waypoints[i]
        cross = float(self._seg[i, 0] * rel[1] - self._seg[i, 1] * rel[0]) / self._len[i]
        s_proj = self._cum[i] + min(max(t, 0.0), 1.0) * self._len[i]
        remaining = self.length - s_proj
        goal_dist = float(np.linalg.norm(self.waypoints[-1] - pos))
        if self._done or goal_dist <= p.goal_tolerance or (i == last and t >= 1.0):
            self._done = True
            return FollowCommand(0.0, 0.0, True, -cross, 0.0, i)
        target = self._point_at(s_proj + p.lookahead)
        d = target - pos
        c, s = math.cos(yaw), math.sin(yaw)
        bx, by = c * d[0] + s * d[1], -s * d[0] + c * d[1]
        L = math.hypot(bx, by)
        v = p.speed
        if p.slow_down_distance > 0.0:
            v *= max(p.min_speed_fraction, min(1.0, remaining / p.slow_down_distance))
        kappa = 2.0 * by / (L * L) if L > 1e-9 else 0.0          # 2 sin(alpha)/L
        yaw_rate = float(min(max(v * kappa, -p.yaw_rate_max), p.yaw_rate_max))
        return FollowCommand(float(v), yaw_rate, False, -cross, float(remaining), i)
