"""Body motion from what a real rover sends, as the controller's OdomSample.

``motion_type`` of the slip estimator, the inverse kinematics, the velocity
compensator and the path follower (:func:`motion_specs`, :func:`motion_intake`,
:func:`subscribe_motion`; docs/bags.md, "The live estimator on a recording"):
``odometry`` (nav_msgs/Odometry, :func:`slipctl.ros.convert.odom_sample`),
``pose`` (geometry_msgs/PoseStamped, motion capture: differentiated by
:class:`slipctl.core.inputs.pose_rate.PoseDifferentiator`, stamped at its window's
mean time) or ``twist`` (geometry_msgs/TwistStamped, visual odometry: the twist in
the body frame; a TwistStamped carries no attitude, so the rover is taken level,
R = identity: on a slope the contact normals are then those of level ground).
Every reader checks finiteness and plausibility and raises a DomainError, as
:mod:`slipctl.ros.convert` does.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from slipctl.core.errors import DomainError
from slipctl.core.inputs.odometry import OdometryIntake, PoseIntake
from slipctl.core.inputs.plausibility import InputLimits, check_components
from slipctl.core.inputs.pose_rate import BodyMotion, PoseRateParams
from slipctl.core.kinematics.rotations import (
    QUATERNION_NORM_TOLERANCE,
    quaternion_from_rotation,
    unit_quaternion,
)
from slipctl.ros import cdr, topics
from slipctl.ros.cdr import MessageError
from slipctl.ros.convert import OdomSample, odometry, stamp_ns
from slipctl.ros.intake import drop_copies
from slipctl.ros.paramspec import ParamSpec

MOTION_TYPES = ("odometry", "pose", "twist")
#: The message class of each ``motion_type`` on /odom.
MOTION_CLASSES = {"odometry": Odometry, "pose": PoseStamped, "twist": TwistStamped}
_LEVEL = np.eye(3)
_LEVEL.setflags(write=False)


def pose_values(msg: PoseStamped | bytes, limits: InputLimits
                ) -> tuple[int, tuple[float, float, float], tuple[float, float, float, float]]:
    """``(stamp [ns], position [m], unit quaternion x, y, z, w)`` of a PoseStamped (or its
    serialized bytes); MessageError when not finite or not a unit quaternion,
    ImplausibleInputError beyond ``max_position``."""
    raw = cdr.pose_stamped(msg) if isinstance(msg, bytes | memoryview) else None
    if raw is not None:            # the fields off the bytes (slipctl.ros.cdr), ~20x faster
        ns, v = raw
        pos, quat = (v[0], v[1], v[2]), (v[3], v[4], v[5], v[6])
    else:
        if isinstance(msg, bytes | memoryview):
            msg = deserialize_message(bytes(msg), PoseStamped)
        p, q = msg.pose.position, msg.pose.orientation
        pos = (float(p.x), float(p.y), float(p.z))
        quat = (float(q.x), float(q.y), float(q.z), float(q.w))
        ns = stamp_ns(msg.header.stamp)
    if not all(math.isfinite(c) for c in (*pos, *quat)):
        raise MessageError(f"pose is not finite: position {pos}, orientation {quat}")
    try:
        unit = unit_quaternion(*quat, tolerance=QUATERNION_NORM_TOLERANCE)
    except DomainError as exc:
        raise MessageError(f"pose orientation: {exc}") from None
    check_components("pose position", pos, limits.max_position, "m")
    return ns, pos, unit


def _checked(ns: int, position: tuple[float, ...], R: np.ndarray, v: tuple[float, ...],
             w: tuple[float, ...], limits: InputLimits, what: str) -> OdomSample:
    if not all(math.isfinite(c) for c in (*v, *w)):
        raise MessageError(f"{what} is not finite: linear {v}, angular {w}")
    check_components(f"{what} linear velocity", v, limits.max_body_speed, "m/s")
    check_components(f"{what} angular velocity", w, limits.max_body_rate, "rad/s")
    quat = quaternion_from_rotation(R)
    return OdomSample(position=position, quaternion=quat, R=R,  # type: ignore[arg-type]
                      v_body=v, w_body=w, stamp=ns * 1e-9, stamp_ns=ns)  # type: ignore[arg-type]


def motion_sample(m: BodyMotion, limits: InputLimits) -> OdomSample:
    """The differentiated pose ``m`` as an OdomSample stamped at ``m.stamp``; raises
    ImplausibleInputError for a twist beyond ``limits`` (a glitch that got through)."""
    R = np.array(m.R, dtype=float)
    R.setflags(write=False)
    return _checked(round(m.stamp * 1e9), tuple(float(c) for c in m.position), R,
                    tuple(float(c) for c in m.v_body), tuple(float(c) for c in m.w_body),
                    limits, "differentiated pose")


def twist_sample(msg: TwistStamped | bytes, limits: InputLimits) -> OdomSample:
    """A TwistStamped (body frame) as an OdomSample: level attitude, position 0."""
    if isinstance(msg, bytes | memoryview):
        msg = deserialize_message(bytes(msg), TwistStamped)
    t = msg.twist
    v = (float(t.linear.x), float(t.linear.y), float(t.linear.z))
    w = (float(t.angular.x), float(t.angular.y), float(t.angular.z))
    return _checked(stamp_ns(msg.header.stamp), (0.0, 0.0, 0.0), _LEVEL, v, w, limits,
                    "twist")


def motion_specs(choices: tuple[str, ...] = MOTION_TYPES) -> list[ParamSpec]:
    """``motion_type`` and ``pose_window``: the message on /odom, read-only (every
    controller node that takes the body motion, as the slip estimator does)."""
    kinds = {"odometry": "odometry (nav_msgs/Odometry)",
             "pose": "pose (geometry_msgs/PoseStamped, motion capture: differentiated over "
                     "pose_window, stamped at the window's mean time)",
             "twist": "twist (geometry_msgs/TwistStamped in the body frame, visual "
                      "odometry; the rover is taken level)"}
    return [ParamSpec("motion_type", "odometry", "message on the motion topic (/odom): "
                      + ", ".join(kinds[c] for c in choices), choices=choices,
                      read_only=True),
            ParamSpec.from_field(PoseRateParams, "window", "pose_window", read_only=True)]


def motion_intake(motion_type: str, pose_window: float, limits: InputLimits,
                  gate: bool = False) -> OdometryIntake | PoseIntake:
    """The intake of ``motion_type``'s messages on /odom (``gate``: an odometry
    position jump refused until it persists, :class:`OdometryIntake`)."""
    if motion_type == "pose":
        return PoseIntake(pose_values, motion_sample, limits,
                          PoseRateParams(window=pose_window))
    if motion_type == "twist":
        holder: list[OdometryIntake] = []
        intake = OdometryIntake(lambda m: twist_sample(m, holder[0].limits), limits,
                                what="twist", key="twist")
        holder.append(intake)
        return intake
    return OdometryIntake(odometry, limits, gate=gate)


def subscribe_motion(node: Node, motion_type: str, callback: Callable[[Any], None]) -> Any:
    """``node``'s subscription to /odom in ``motion_type``'s message class (raw bytes;
    a deep queue for a pose stream: a burst from a tracker or a replay kept; a stuck
    relay's copies dropped: :func:`slipctl.ros.intake.drop_copies`; a managed node's is
    its share of the process's one reader, :func:`slipctl.ros.shared_intake.tap_sensor`)."""
    cls = MOTION_CLASSES[motion_type]
    depth = 200 if cls is PoseStamped else 100
    make = getattr(node, "create_sensor_subscription", None)
    if make is not None:        # a managed node: the process's one reader, off the executor
        return make(cls, topics.ODOM, callback, depth)
    # exact copies of recent messages dropped undecoded (slipctl.ros.intake)
    return node.create_subscription(cls, topics.ODOM, drop_copies(callback), depth, raw=True)
