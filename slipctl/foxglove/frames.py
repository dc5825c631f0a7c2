"""Transforms of the 3-D view: odom -> base_link, odom -> terrain, chains (pure; no rclpy).

Frames (REP 105)::

    odom -> base_link                       from /odom (pose of base_link in odom)
    base_link -> ... -> wheel links         the rover's joints, from /joint_states
                                            (:class:`slipctl.foxglove.rover_tree.RoverTree`)
    odom -> terrain                         static: the terrain grid origin (x0, y0, 0)

:func:`compose` and :func:`by_child` walk a chain of transforms (tests, markers).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from slipctl.core.errors import DomainError
from slipctl.core.kinematics.rotations import KinematicsError, unit_quaternion
from slipctl.foxglove.tfmsg import Transform

ODOM_FRAME = "odom"
BASE_FRAME = "base_link"
TERRAIN_FRAME = "terrain"


class FrameError(DomainError):
    """An /odom or /joint_states message cannot give the transforms (missing joint,
    non-finite value, degenerate quaternion); the message says which."""


def odom_tf(position: Sequence[float], orientation: Sequence[float], stamp_ns: int,
            parent: str = ODOM_FRAME, child: str = BASE_FRAME) -> Transform:
    """odom -> base_link from an Odometry pose: position [m], quaternion (x, y, z, w) [-].

    Raises FrameError for a non-finite position or a quaternion that is not of unit
    length (within 1 %).
    """
    p = tuple(float(v) for v in position)
    if len(p) != 3 or not all(math.isfinite(v) for v in p):
        raise FrameError(f"odometry position {p} is not 3 finite numbers")
    o = tuple(float(v) for v in orientation)
    if len(o) != 4:
        raise FrameError(f"odometry orientation {o} is not 4 numbers")
    try:
        q = unit_quaternion(o[0], o[1], o[2], o[3], tolerance=0.01)
    except KinematicsError as exc:
        raise FrameError(f"odometry orientation: {exc}") from None
    return Transform(parent, child, stamp_ns, (p[0], p[1], p[2]), q)


def terrain_tf(x0: float, y0: float, stamp_ns: int = 0) -> Transform:
    """Static odom -> terrain: the terrain grid's origin (x0, y0, 0) [m]."""
    return Transform(ODOM_FRAME, TERRAIN_FRAME, stamp_ns, (float(x0), float(y0), 0.0),
                     (0.0, 0.0, 0.0, 1.0))


def compose(chain: Sequence[Transform]) -> tuple[np.ndarray, np.ndarray]:
    """Pose (origin [m] (3,), rotation (3, 3)) of the last child in the first parent.

    The transforms must be consecutive (each child is the next one's parent).
    """
    from slipctl.core.kinematics.rotations import rotation_from_quaternion

    p, R = np.zeros(3), np.eye(3)
    for i, t in enumerate(chain):
        if i and chain[i - 1].child != t.parent:
            raise FrameError(f"chain broken: {chain[i - 1].child} is not {t.parent}")
        p = p + R @ np.asarray(t.translation)
        R = R @ rotation_from_quaternion(*t.rotation)
    return p, R


def by_child(transforms: Mapping[str, Transform] | Sequence[Transform], frame: str,
             root: str = ODOM_FRAME) -> list[Transform]:
    """The chain root -> ... -> ``frame`` from transforms keyed (or listed) by child."""
    table = transforms if isinstance(transforms, Mapping) else {
        t.child: t for t in transforms}
    chain: list[Transform] = []
    while frame != root:
        t = table.get(frame)
        if t is None or len(chain) > 64:
            raise FrameError(f"no transform to frame {frame!r} from {root!r}")
        chain.append(t)
        frame = t.parent
    return chain[::-1]
