"""``path_follower``: a /cmd_vel source for experiments, standing in for Nav2.

Follows a waypoint list (parameter ``waypoints``: x0, y0, x1, y1, ... in the odom
frame [m]) or, when it is empty, a straight line of ``path_length`` from the first
odometry pose along its heading, at ``speed`` with heading correction; publishes
``/cmd_vel`` (geometry_msgs/Twist) once per odometry message and ``~/done``
(std_msgs/Bool, latched) when the end is reached.  Odometry poses are checked
against the plausibility bounds and a position that jumps further than the rover
can move is refused until it persists (:class:`slipctl.core.inputs.odometry.OdometryIntake`),
so one bad sample cannot end or divert the mission; ``motion_type:=pose`` takes motion
capture instead (:mod:`slipctl.ros.motion`; a twist has no position: not offered).
Fail-safe rules: docs/safety.md.

With ``rover:=FILE`` (a rover file or a shipped rover's name, as the controller nodes
take it) a ``speed`` above that rover's top speed (wheel velocity limit x r_s:
:mod:`slipctl.core.rover.top_speed`) is refused, at start-up and when set: the node
would command a speed the rover cannot reach.  Without it the rover is not known here
and ``speed`` is only bounded by its own range.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from geometry_msgs.msg import Twist
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from std_msgs.msg import Bool

from slipctl.core.control.path_follow import PathFollower, PathFollowerParams, straight_line
from slipctl.core.kinematics.rotations import rpy_from_rotation
from slipctl.core.rover.top_speed import SpeedError, unreachable
from slipctl.ros import topics
from slipctl.ros.convert import twist_bytes
from slipctl.ros.entry import run_nodes
from slipctl.ros.logs import ProblemLog, ros_seconds
from slipctl.ros.motion import motion_intake, motion_specs, subscribe_motion
from slipctl.ros.paramspec import NodeParameterError, ParamSpec, declare_parameters
from slipctl.ros.rover_params import limit_specs, limits_from
from slipctl.ros.rover_source import load_rover_param, rover_spec

LIMITS = ("max_body_speed", "max_body_rate", "max_position", "max_position_jump",
          "max_stamp_lead")
FOLLOW_FIELDS = ("speed", "lookahead", "goal_tolerance", "yaw_rate_max")


def param_specs() -> list[ParamSpec]:
    """The node's parameters (the follower's from :class:`PathFollowerParams`)."""
    return [
        *(ParamSpec.from_field(PathFollowerParams, f) for f in FOLLOW_FIELDS),
        ParamSpec("waypoints", [0.0], "x0, y0, x1, y1, ... in odom [m]; [] or [0.0]: a "
                  "straight line from the start pose", read_only=True),
        ParamSpec("path_length", 5.0, "length of the default straight line [m]", lo=0.01,
                  hi=1e4, read_only=True),
        *motion_specs(("odometry", "pose")),
        *limit_specs(*LIMITS),
        rover_spec(),
    ]


class PathFollowerNode(Node):
    """Thin shell over :class:`slipctl.core.control.path_follow.PathFollower`."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("path_follower", **kwargs)
        self._params = declare_parameters(self, param_specs(), on_change=self._on_change)
        self._rover = (load_rover_param("path_follower", str(self._params["rover"]))
                       if self._params["rover"] else None)
        problem = self._speed_problem(float(self._params["speed"]))
        if problem is not None:
            raise NodeParameterError(f"path_follower: parameter 'speed' = "
                                     f"{self._params['speed']!r} is not allowed: {problem}")
        wp = list(self._params["waypoints"])
        if len(wp) > 1 and (len(wp) % 2 or len(wp) < 4):
            raise NodeParameterError(
                f"path_follower: parameter 'waypoints' = {wp!r} is not allowed: must be "
                "x0, y0, x1, y1, ... (an even count of at least 4)")
        self._waypoints = np.reshape(wp, (-1, 2)) if len(wp) >= 4 else None
        self._limits = limits_from(self._params)
        self._intake = motion_intake(str(self._params["motion_type"]),
                                     float(self._params["pose_window"]), self._limits, gate=True)
        self._log = ProblemLog(self)
        self._follower: PathFollower | None = None
        self._done = False
        self._pub = self.create_publisher(Twist, topics.CMD_VEL, 10)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._pub_done = self.create_publisher(Bool, "~/done", latched)
        self._pub_done.publish(Bool(data=False))
        subscribe_motion(self, str(self._params["motion_type"]), self._on_odom)

    def _follower_params(self, p: dict[str, Any] | None = None) -> PathFollowerParams:
        p = self._params if p is None else p
        return PathFollowerParams(**{f: float(p[f]) for f in FOLLOW_FIELDS})

    def _speed_problem(self, speed: float) -> str | None:
        """Why ``speed`` [m/s] is above the rover's top speed (None: it is not, or no
        rover is named)."""
        if self._rover is None:
            return None
        problem = unreachable([speed], self._rover, what="speed")
        return None if problem is None else f"{problem}; set speed to at most that"

    def _on_change(self, changed: dict[str, Any]) -> None:
        new = {**self._params, **changed}
        params = self._follower_params(new)      # raises before anything changes
        problem = self._speed_problem(params.speed)
        if problem is not None:
            raise SpeedError(problem)
        limits = limits_from(new)
        self._params, self._limits = new, limits
        self._intake.limits = limits
        if self._follower is not None:
            self._follower.params = params

    def _on_odom(self, msg: bytes) -> None:
        got = self._intake.take(msg, ros_seconds(self))
        odom = got.sample
        if odom is None:
            self._log.report(got.problem)
            return
        yaw = rpy_from_rotation(odom.R)[2]
        x, y = odom.position[0], odom.position[1]
        if self._follower is None:
            path = self._waypoints
            if path is None:
                path = straight_line((x, y), yaw, self._params["path_length"])
            self._follower = PathFollower(path, self._follower_params())
        cmd = self._follower.update(x, y, yaw)
        self._pub.publish(twist_bytes(cmd.v_d, cmd.yaw_rate))
        if cmd.done and not self._done:
            self._done = True
            self._pub_done.publish(Bool(data=True))
            self.get_logger().info("end of path reached")


def main(args: list[str] | None = None) -> int:
    """``ros2 run slipctl path_follower``."""
    return run_nodes([PathFollowerNode], args)
