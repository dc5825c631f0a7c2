"""Body motion from what a real rover sends, as the slip estimator's OdomSample.

``motion_type`` of the slip estimator (docs/bags.md, "The live estimator on a
recording"): ``odometry`` (nav_msgs/Odometry, :func:`slipctl.ros.convert.odom_sample`),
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

import numpy as np
from geometry_msgs.msg import PoseStamped, TwistStamped
from rclpy.serialization import deserialize_message

from slipctl.core.errors import DomainError
from slipctl.core.inputs.plausibility import InputLimits, check_components
from slipctl.core.inputs.pose_rate import BodyMotion
from slipctl.core.kinematics.rotations import (
    QUATERNION_NORM_TOLERANCE,
    quaternion_from_rotation,
    unit_quaternion,
)
from slipctl.ros.cdr import MessageError
from slipctl.ros.convert import OdomSample, stamp_ns

MOTION_TYPES = ("odometry", "pose", "twist")
_LEVEL = np.eye(3)
_LEVEL.setflags(write=False)


def pose_values(msg: PoseStamped | bytes, limits: InputLimits
                ) -> tuple[int, tuple[float, float, float], tuple[float, float, float, float]]:
    """``(stamp [ns], position [m], unit quaternion x, y, z, w)`` of a PoseStamped (or its
    serialized bytes); MessageError when not finite or not a unit quaternion,
    ImplausibleInputError beyond ``max_position``."""
    if isinstance(msg, bytes | memoryview):
        msg = deserialize_message(bytes(msg), PoseStamped)
    p, q = msg.pose.position, msg.pose.orientation
    pos = (float(p.x), float(p.y), float(p.z))
    quat = (float(q.x), float(q.y), float(q.z), float(q.w))
    if not all(math.isfinite(c) for c in (*pos, *quat)):
        raise MessageError(f"pose is not finite: position {pos}, orientation {quat}")
    try:
        unit = unit_quaternion(*quat, tolerance=QUATERNION_NORM_TOLERANCE)
    except DomainError as exc:
        raise MessageError(f"pose orientation: {exc}") from None
    check_components("pose position", pos, limits.max_position, "m")
    return stamp_ns(msg.header.stamp), pos, unit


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
