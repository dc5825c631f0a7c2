"""A desired-speed schedule for a closed-loop run: v_d steps at given times (issue 28).

:class:`SpeedSchedule` is pure data: ``(t, v_d)`` steps from t = 0, each held until
the next, the last one for good (``0`` is a stop).  :class:`ScheduleCommander` is the
``/cmd_vel`` source of such a run in place of the path follower: the pure-pursuit
follower of :mod:`slipctl.core.control.path_follow` on a straight line from the first
pose (the same heading correction), its speed scaled to the schedule's v_d at the
odometry stamp, so a stop is exactly ``(0, 0)`` (the mux's commanded standstill).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

from nav_msgs.msg import Odometry
from rclpy.node import Node

from slipctl.core.errors import DomainError

#: The straight line the commander follows [m]: longer than any scheduled run.
LINE_LENGTH = 100.0


class ScheduleError(DomainError, ValueError):
    """A speed schedule is empty, does not start at t = 0, goes back in time or holds a
    non-finite value."""


@dataclass(frozen=True)
class SpeedSchedule:
    """v_d [m/s] against the time [s] since the run's first odometry sample.

    Attributes
    ----------
    steps : ``((0, v0), (t1, v1), ...)``: v_d is ``v_i`` from ``t_i`` [s] to the next
        step's time, the last one to the end of the run; times strictly increasing.
    """

    steps: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        steps = tuple((float(t), float(v)) for t, v in self.steps)
        if not steps:
            raise ScheduleError("speed schedule: no steps; give ((0, v0), (t1, v1), ...)")
        for t, v in steps:
            if not (math.isfinite(t) and math.isfinite(v)):
                raise ScheduleError(f"speed schedule: step ({t!r}, {v!r}) is not finite")
        if steps[0][0] != 0.0:
            raise ScheduleError(f"speed schedule: the first step is at t = {steps[0][0]!r} "
                                "s; it must be at 0")
        for (t0, _), (t1, _) in itertools.pairwise(steps):
            if not t1 > t0:
                raise ScheduleError(f"speed schedule: step at t = {t1!r} s does not follow "
                                    f"t = {t0!r} s; times must increase")
        object.__setattr__(self, "steps", steps)

    def speed_at(self, t: float) -> float:
        """v_d [m/s] at time ``t`` [s] (the first step's before 0)."""
        v = self.steps[0][1]
        for t_i, v_i in self.steps:
            if t >= t_i:
                v = v_i
            else:
                break
        return v

    def phases(self, t_end: float) -> list[tuple[float, float, float]]:
        """``(t_from, t_to, v_d)`` [s, s, m/s] of each step, the last one up to ``t_end``."""
        times = [t for t, _ in self.steps[1:]] + [float(t_end)]
        return [(t, t_next, v) for (t, v), t_next in zip(self.steps, times, strict=True)]

    @property
    def last(self) -> float:
        """The time of the last step [s]."""
        return self.steps[-1][0]


class ScheduleCommander(Node):
    """``/cmd_vel`` of a scheduled run: one command per ``/odom``, the straight-line
    follower's ``(v, v kappa)`` at the schedule's v_d."""

    def __init__(self, schedule: SpeedSchedule, **kwargs: Any) -> None:
        from geometry_msgs.msg import Twist

        from slipctl.core.control.path_follow import PathFollowerParams

        super().__init__("speed_schedule", **kwargs)
        self.schedule = schedule
        self._params = PathFollowerParams(speed=1.0)       # scaled by v_d below
        self._follower: Any = None
        self._t0: float | None = None
        self._twist = Twist
        self._pub = self.create_publisher(Twist, "/cmd_vel", 10)
        self.create_subscription(Odometry, "/odom", self._on_odom, 10)

    def _on_odom(self, msg: Odometry) -> None:
        from slipctl.core.control.path_follow import PathFollower, straight_line

        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
        if self._follower is None:
            self._t0 = stamp
            self._follower = PathFollower(straight_line((p.x, p.y), yaw, LINE_LENGTH),
                                          self._params)
        assert self._t0 is not None
        v_d = self.schedule.speed_at(stamp - self._t0)
        cmd = self._follower.update(p.x, p.y, yaw)
        out = self._twist()
        out.linear.x = float(v_d * cmd.v_d)
        out.angular.z = float(v_d * cmd.yaw_rate) if v_d != 0.0 else 0.0
        self._pub.publish(out)
