"""The rover's transform tree from /odom and /joint_states (pure; no rclpy).

Frames (REP 105, the URDF of ``sim_bridge/urdf.py``)::

    odom -> base_link                       from /odom (pose of base_link in odom)
    base_link -> rocker_left, rocker_right  rocker joints (about y)
    rocker_* -> steering_1..4               steering joints (about z)
    steering_i -> wheel_i                   wheel joints (spin about y)
    odom -> terrain                         static: the terrain grid origin (x0, y0, 0)

The joint transforms come from :func:`slipctl.core.kinematics.tree.joint_transforms`, the
same kinematics the controller uses; child link names are the joint names without
``_joint`` (:func:`sim_bridge.urdf.link_name`).  Joint names and geometry come
from the rover preset, so a bag recorded on a real El-Dorado II gets the same tree.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from sim_bridge.urdf import link_name
from slipctl.core.errors import DomainError
from slipctl.core.kinematics.rotations import (
    KinematicsError,
    quaternion_from_rotation,
    unit_quaternion,
)
from slipctl.core.kinematics.tree import WHEEL_ROCKER, joint_transforms
from slipctl.core.rover.preset import RoverGeometry, RoverParams
from slipctl.foxglove.tfmsg import Transform

ODOM_FRAME = "odom"
BASE_FRAME = "base_link"
TERRAIN_FRAME = "terrain"


class FrameError(DomainError):
    """An /odom or /joint_states message cannot give the transforms (missing joint,
    non-finite value, degenerate quaternion); the message says which."""


@dataclass(frozen=True)
class RoverFrames:
    """Joint names and geometry of the rover tree.

    Attributes
    ----------
    geometry : l, d, h [m].
    rocker_joints : (left, right).
    steering_joints, wheel_joints : wheels 1-4.
    """

    geometry: RoverGeometry
    rocker_joints: tuple[str, str]
    steering_joints: tuple[str, str, str, str]
    wheel_joints: tuple[str, str, str, str]

    @classmethod
    def from_rover(cls, rover: RoverParams) -> RoverFrames:
        """The tree of a rover preset (:func:`slipctl.core.rover.preset.load_rover`)."""
        return cls(rover.geometry, tuple(rover.rocker_joints),  # type: ignore[arg-type]
                   tuple(rover.steering_joints),  # type: ignore[arg-type]
                   tuple(rover.wheel_joints))  # type: ignore[arg-type]

    @property
    def joints(self) -> tuple[str, ...]:
        """Rocker, steering and wheel joints, the row order of ``joint_transforms``."""
        return (*self.rocker_joints, *self.steering_joints, *self.wheel_joints)

    @property
    def parents(self) -> tuple[str, ...]:
        """Parent link of each joint (same order as :attr:`joints`)."""
        rockers = [link_name(j) for j in self.rocker_joints]
        steer = [link_name(j) for j in self.steering_joints]
        return (BASE_FRAME, BASE_FRAME, *(rockers[WHEEL_ROCKER[i]] for i in range(4)), *steer)

    @property
    def children(self) -> tuple[str, ...]:
        """Child link of each joint (same order as :attr:`joints`)."""
        return tuple(link_name(j) for j in self.joints)

    @property
    def wheel_links(self) -> tuple[str, ...]:
        """Wheel links 1-4."""
        return tuple(link_name(j) for j in self.wheel_joints)

    def joint_positions(self, names: Sequence[str], positions: Sequence[float]
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q (2,), delta (4,), spin (4,)) [rad] from a JointState's names and positions.

        A missing wheel joint spins at 0 (it only turns the wheel's picture); a missing
        rocker or steering joint, or a non-finite value, raises FrameError.
        """
        if len(names) != len(positions):
            raise FrameError(f"joint_states has {len(names)} names but {len(positions)} "
                             "positions")
        by_name = dict(zip(names, positions, strict=True))

        def get(joint: str, required: bool) -> float:
            v = by_name.get(joint)
            if v is None:
                if required:
                    raise FrameError(f"joint_states lacks joint {joint!r} (has "
                                     f"{', '.join(names) or 'none'})")
                return 0.0
            v = float(v)
            if not math.isfinite(v):
                raise FrameError(f"joint {joint!r} position {v!r} is not finite")
            return v

        q = np.array([get(j, True) for j in self.rocker_joints])
        delta = np.array([get(j, True) for j in self.steering_joints])
        spin = np.array([get(j, False) for j in self.wheel_joints])
        return q, delta, spin

    def joint_tf(self, names: Sequence[str], positions: Sequence[float],
                 stamp_ns: int) -> list[Transform]:
        """The 10 joint transforms (base_link -> ... -> wheels) at ``stamp_ns`` [ns]."""
        q, delta, spin = self.joint_positions(names, positions)
        origins, rots = joint_transforms(self.geometry, (float(q[0]), float(q[1])), delta, spin)
        return [Transform(p, c, stamp_ns, (float(o[0]), float(o[1]), float(o[2])),
                          quaternion_from_rotation(r))
                for p, c, o, r in zip(self.parents, self.children, origins, rots,
                                      strict=True)]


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
