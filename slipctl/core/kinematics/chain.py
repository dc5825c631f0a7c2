"""Any rover's kinematic tree as arrays: the joint table of the general Eq. 14.

Eq. 14 of the paper writes a wheel centre's velocity as the body's twist plus, over
every joint between the body and that wheel, the joint's axis crossed with its lever
arm times the joint rate.  :class:`JointTable` holds exactly what that sum needs, for
any tree of revolute, continuous, prismatic and fixed joints rooted at the base link:
each joint's parent, its frame at zero angle relative to its parent's frame (the URDF
``<origin>``), its axis and its kind, and which joints are the wheels and their steering
joints.  Arrays (not objects) so compiled kernels can walk it.

Conventions (REP 103, URDF): lengths [m], angles [rad]; the base frame is the body
frame (x forward, y left, z up); joint ``j``'s frame is ``origin[j]`` in its parent's
frame, rotated by ``q_j`` about ``axis[j]`` (revolute) or shifted by ``q_j axis[j]``
(prismatic) after it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from slipctl.core.errors import DomainError

#: Joint kinds of :attr:`JointTable.kind`.
FIXED, REVOLUTE, PRISMATIC = 0, 1, 2


class JointTableError(DomainError):
    """A joint table is malformed; the message names the joint and the reason."""


@dataclass(frozen=True, eq=False)
class JointTable:
    """A rover's kinematic tree, joints in topological order (a parent before its child).

    Attributes
    ----------
    names : tuple of str
        Joint names (the names in ``sensor_msgs/JointState``), ``n`` of them.
    parent : (n,) int array
        Index of each joint's parent joint; -1 when its parent link is the base link.
    origin : (n, 4, 4) float array
        Each joint's frame at zero joint value in its parent joint's frame (or the base
        frame) [m]: the URDF ``<origin>`` as a homogeneous transform.
    axis : (n, 3) float array
        Each joint's unit axis in its own frame [-]; zeros for fixed joints.
    kind : (n,) int array
        :data:`FIXED`, :data:`REVOLUTE` (continuous joints too) or :data:`PRISMATIC`.
    wheels : (w,) int array
        Index of each wheel's joint (its spin joint), in the rover's wheel order.
    steering : (w,) int array
        Index of each wheel's steering joint, -1 for a wheel without one.
    radius : (w,) float array
        Each wheel's radius [m].
    """

    names: tuple[str, ...]
    parent: NDArray[np.int64]
    origin: NDArray[np.float64]
    axis: NDArray[np.float64]
    kind: NDArray[np.int64]
    wheels: NDArray[np.int64]
    steering: NDArray[np.int64]
    radius: NDArray[np.float64]

    def __post_init__(self) -> None:
        n = len(self.names)
        shapes = {"parent": (n,), "origin": (n, 4, 4), "axis": (n, 3), "kind": (n,)}
        for field, shape in shapes.items():
            if np.shape(getattr(self, field)) != shape:
                raise JointTableError(f"joint table: {field} has shape "
                                      f"{np.shape(getattr(self, field))}, expected {shape}")
        w = len(self.wheels)
        for field in ("steering", "radius"):
            if np.shape(getattr(self, field)) != (w,):
                raise JointTableError(f"joint table: {field} has shape "
                                      f"{np.shape(getattr(self, field))}, expected ({w},)")
        if len(set(self.names)) != n:
            raise JointTableError(f"joint table: repeated joint names in {self.names}")
        for j in range(n):
            p = int(self.parent[j])
            if not -1 <= p < j:
                raise JointTableError(f"joint {self.names[j]}: parent index {p} is not an "
                                      "earlier joint (the table must be topologically "
                                      "ordered)")
            if not np.all(np.isfinite(self.origin[j])):
                raise JointTableError(f"joint {self.names[j]}: non-finite origin")
            if int(self.kind[j]) not in (FIXED, REVOLUTE, PRISMATIC):
                raise JointTableError(f"joint {self.names[j]}: unknown kind {self.kind[j]}")
            if int(self.kind[j]) != FIXED and not np.isclose(
                    float(np.linalg.norm(self.axis[j])), 1.0, atol=1e-9):
                raise JointTableError(f"joint {self.names[j]}: axis {self.axis[j].tolist()} "
                                      "is not a unit vector")
        for i, (wj, sj) in enumerate(zip(self.wheels, self.steering, strict=True)):
            if not 0 <= int(wj) < n:
                raise JointTableError(f"wheel {i}: joint index {wj} out of range")
            if not -1 <= int(sj) < n:
                raise JointTableError(f"wheel {self.names[wj]}: steering index {sj} out "
                                      "of range")
            if not (np.isfinite(self.radius[i]) and self.radius[i] > 0):
                raise JointTableError(f"wheel {self.names[wj]}: radius {self.radius[i]} "
                                      "must be positive [m]")

    @property
    def n_joints(self) -> int:
        """Number of joints ``n``."""
        return len(self.names)

    @property
    def n_wheels(self) -> int:
        """Number of wheels ``w``."""
        return len(self.wheels)

    def chain(self, joint: int) -> list[int]:
        """Indices of the joints from the base to ``joint`` (inclusive), base first."""
        out = []
        j = joint
        while j >= 0:
            out.append(j)
            j = int(self.parent[j])
        return out[::-1]
