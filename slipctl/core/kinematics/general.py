"""Eq. 14-18 for any rover: forward kinematics, wheel-centre velocities, contact frames,
wheel speeds and steering angles of a :class:`~slipctl.core.kinematics.chain.JointTable`.

Two calls serve the controller (docs/controller-core.md, "Any chain"):

* :meth:`ChainKinematics.command`: body command (speed along the body x axis, yaw rate)
  -> every wheel's speed [m/s] and every steered wheel's steering angle [rad] (Eq. 14-18);
* :meth:`ChainKinematics.contact_velocities`: measured body twist and joint rates ->
  every wheel centre's velocity in its contact frame [m/s] (the kinematic part of slip
  estimation: column 0 along the wheel's heading, 1 to its left, 2 along the normal).

How the code follows the paper:

* Eq. 14: ``v_w = v0 + w0 x P_0w + sum_j (a_j x (P_w - P_j)) qdot_j`` over the joints
  between the base and the wheel (revolute and continuous joints); a prismatic joint
  adds ``a_j qdot_j``; fixed joints add nothing.  ``a_j`` is joint ``j``'s axis in the
  world.  The wheel centre is the origin of the wheel (spin) joint's frame.
* Eq. 16-17: the contact frame's x axis is the wheel's heading (the azimuth of its
  forward direction) lifted vertically onto the contact plane, z the contact normal, y
  = z x x: :func:`slipctl.core.kinematics.normals.wheel_terrain_frame`.  A wheel's forward
  direction is ``s x z`` at the zero configuration (``s`` its spin axis, ``z`` the base
  z axis), carried by the wheel joint's frame (the spin excluded): on El-Dorado II the
  steering link's x axis.
* Contact normals (``normals="triangle"``, the default): per wheel, the plane through
  its centre and two mates chosen once from the zero configuration: the nearest other
  wheel on the same side (sign of y) and the nearest wheel on the other side.  On
  El-Dorado II this is the rocker mate and the cross mate (as the four-wheel code it
  replaced, to 1e-9: test/test_golden_paths.py).  On one plane all centres lie one
  loaded radius above it, so the triangle is parallel to the terrain; on rough terrain
  it is the chord slope under the wheel's part of the rover.  A rover with fewer than
  three wheels, a wheel with no wheel on one of the sides (centre line), or a triangle
  degenerate at run time gets the body's z axis (the IMU attitude): no plane can be
  fitted, and the body is the best guess of the terrain it stands on.  ``"body"``: the
  body z for all; ``"plane"``: one least-squares plane through all centres (needs 3 or
  more wheels); or pass measured normals.
* Eq. 18: ``v_i = wx`` along the direction ``arctan(wy / wx) - beta_i`` in the unsteered
  contact frame; the steering joint angle turns the wheel's forward direction to that
  azimuth, about the steering joint's actual axis (exact on a tilted body and a tilted
  axis).  A wheel without a steering joint gets no angle and rolls at ``wx`` of its own
  heading; its lateral velocity ``wy`` is skid.  A skid-steer rover thus turns by its wheel
  speeds alone: the yaw rate enters Eq. 14 as ``w0 x P_0w``, which gives the left and the
  right wheels different ``wx`` (``v - yaw_rate * y_i`` on flat ground).  The wheel centre's
  velocity is taken at the measured steering angles; a steering axis that does not pass
  through the wheel centre moves it as it turns, which Eq. 18 (like the paper) ignores.

Frames: the world is ``odom`` (z up), the base frame ``base_link``; ``R`` is the base
attitude (base_link -> odom).  Joint values ``q`` and rates ``q_dot`` are full vectors
(n,) in table order [rad, m; rad/s, m/s] (spin angles included, ignored; entries of fixed
joints ignored).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipctl.core.kinematics.chain import FIXED, REVOLUTE, JointTable
from slipctl.core.kinematics.normals import mates_from_table, plane_normals
from slipctl.core.kinematics.rotations import KinematicsError
from slipctl.core.lazy import LazyModule
from slipctl.core.validation import all_finite

if TYPE_CHECKING:
    from slipctl.core.kinematics import _chain_kernels as kernels
else:   # numba at the first call, not at construction (slipctl.core.lazy)
    kernels = LazyModule("slipctl.core.kinematics._chain_kernels", globals(), "kernels")

FloatArray = NDArray[np.float64]
NORMAL_METHODS = ("triangle", "body", "plane")


@dataclass(frozen=True)
class ChainPose:
    """Forward kinematics of a joint table, all in the world frame.

    Attributes
    ----------
    joint_positions : ndarray (n, 3)
        Each joint frame's origin (on the joint's axis) [m].
    joint_rotations : ndarray (n, 3, 3)
        Each joint frame (parent link frame times the URDF ``<origin>``) -> world [-].
    link_positions, link_rotations : ndarray (n, 3), (n, 3, 3)
        Each joint's child link frame, after the joint's motion [m], [-].
    wheel_centres : ndarray (w, 3)
        Wheel centres [m] (the wheel joints' frame origins).
    """

    joint_positions: FloatArray
    joint_rotations: FloatArray
    link_positions: FloatArray
    link_rotations: FloatArray
    wheel_centres: FloatArray


@dataclass(frozen=True)
class ChainTargets:
    """Eq. 18 output of :meth:`ChainKinematics.command`.

    Attributes
    ----------
    v : ndarray (w,)
        Each wheel's desired linear speed [m/s] (negative: reverse); divide by the wheel
        radius for a joint velocity [rad/s].
    delta : ndarray (s,)
        Steering joint angle [rad] of each steered wheel, in the order of
        :attr:`ChainKinematics.steered` (joints :attr:`ChainKinematics.steering_joints`).
    delta_plane : ndarray (w,)
        The paper's in-plane angle ``arctan(wy / wx) - beta`` [rad] of every wheel, in its
        unsteered contact frame (for a wheel without steering: its skid angle).
    v_contact : ndarray (w, 3)
        Wheel-centre velocity in the unsteered contact frames [m/s] (Eq. 17).
    normals : ndarray (w, 3)
        Contact normals used [-].
    moving : ndarray (w,) of bool
        False where the in-plane speed was below the standstill speed (steering angle: the
        fallback).
    """

    v: FloatArray
    delta: FloatArray
    delta_plane: FloatArray
    v_contact: FloatArray
    normals: FloatArray
    moving: NDArray[np.bool_]


def _forward_directions(table: JointTable, rotations: FloatArray) -> FloatArray:
    """Each wheel's forward direction in its joint frame (w, 3) from the zero-configuration
    joint-frame rotations: ``s x z`` normalised."""
    out = np.empty((table.n_wheels, 3))
    for i, j in enumerate(table.wheels):
        s = rotations[j] @ table.axis[j]
        f = np.cross(s, [0.0, 0.0, 1.0])
        norm = float(np.linalg.norm(f))
        if not norm > 1e-6 or int(table.kind[j]) == FIXED:
            raise KinematicsError(f"wheel {table.names[j]}: spin axis {s.round(6).tolist()} "
                                  "(base frame, zero configuration) must be a revolute axis "
                                  "not parallel to the base z axis")
        out[i] = rotations[j].T @ (f / norm)
    return out


def _zero_forward(parent: NDArray[np.int64], origin: FloatArray, jp: FloatArray,
                  jr: FloatArray, lp: FloatArray, lr: FloatArray) -> None:
    """The compiled forward kinematics (``_chain_kernels.forward``) at the zero
    configuration and the identity attitude, in numpy: joint frame ``j`` is its
    parent link's frame times the URDF ``<origin>``, and at zero joint values each
    child link's frame is its joint's frame (no rotation, no slide).  Parents come
    before their children in a joint table."""
    for j in range(parent.shape[0]):
        p = int(parent[j])
        rot, base = (np.eye(3), np.zeros(3)) if p < 0 else (lr[p], lp[p])
        jp[j] = base + rot @ origin[j, :3, 3]
        jr[j] = rot @ origin[j, :3, :3]
        lp[j], lr[j] = jp[j], jr[j]


class ChainKinematics:
    """Eq. 14-18 of one rover; build once per joint table, call every control period.

    Parameters
    ----------
    table : JointTable
        The rover's kinematic tree.
    standstill_speed : float
        In-plane wheel speed [m/s] under which :meth:`command` keeps the fallback
        steering angle.

    Not thread-safe: one instance per thread (it reuses work arrays).  Construction
    (the table's checks, the zero configuration) is numpy only; the compiled kernels
    (numba) are imported at the first call.
    """

    def __init__(self, table: JointTable, standstill_speed: float = 1e-4) -> None:
        if not (np.isfinite(standstill_speed) and standstill_speed >= 0.0):
            raise KinematicsError(f"standstill_speed = {standstill_speed} must be >= 0 [m/s]")
        self.table = table
        self.standstill_speed = float(standstill_speed)
        n, w = table.n_joints, table.n_wheels
        self._parent = np.ascontiguousarray(table.parent, dtype=np.int64)
        self._origin = np.ascontiguousarray(table.origin, dtype=float)
        self._axis = np.ascontiguousarray(table.axis, dtype=float)
        self._kind = np.ascontiguousarray(table.kind, dtype=np.int64)
        self._wheels = np.ascontiguousarray(table.wheels, dtype=np.int64)
        self._steering = np.ascontiguousarray(table.steering, dtype=np.int64)
        for i, (wj, sj) in enumerate(zip(self._wheels, self._steering, strict=True)):
            if sj >= 0 and int(sj) not in table.chain(int(wj)):
                raise KinematicsError(f"wheel {table.names[wj]}: steering joint "
                                      f"{table.names[sj]} is not between it and the base")
            if sj >= 0 and int(self._kind[sj]) != REVOLUTE:
                raise KinematicsError(f"wheel {i} ({table.names[wj]}): steering joint "
                                      f"{table.names[sj]} is not revolute")
        #: Indices of the wheels that have a steering joint (s,).
        self.steered = np.flatnonzero(self._steering >= 0)
        #: Names of the steering joints of :attr:`steered` (s,).
        self.steering_joints = tuple(table.names[int(self._steering[i])] for i in self.steered)
        self._R = np.eye(3)
        self._q = np.zeros(n)
        self._q_dot = np.zeros(n)
        self._v3 = np.zeros(3)
        self._w3 = np.zeros(3)
        self._joint_pos, self._link_pos = np.empty((n, 3)), np.empty((n, 3))
        self._joint_rot, self._link_rot = np.empty((n, 3, 3)), np.empty((n, 3, 3))
        _zero_forward(self._parent, self._origin, self._joint_pos, self._joint_rot,
                      self._link_pos, self._link_rot)
        self._forward_directions = _forward_directions(table, self._joint_rot)
        self._mates = mates_from_table(self._link_pos[self._wheels])
        self._zero_w = np.zeros(w)
        self._no_limit = -np.ones(w)

    # ------------------------------------------------------------------ input handling

    def _load(self, R: ArrayLike, q: ArrayLike, q_dot: ArrayLike | None = None,
              fk: bool = True, twist: bool = False) -> None:
        """Copy the inputs into the work arrays (refusing wrong shapes) and, with ``fk``,
        check them (and the twist work arrays, with ``twist``) for finiteness and run the
        forward kinematics."""
        n = self.table.n_joints
        try:
            # len() checks refuse what numpy would broadcast (a scalar, a row)
            if len(R) != 3 or len(R[0]) != 3 or len(q) != n or (  # type: ignore[arg-type,index]
                    q_dot is not None and len(q_dot) != n):  # type: ignore[arg-type]
                raise ValueError("wrong lengths")
            self._R[...] = R
            self._q[...] = q
            if q_dot is None:
                self._q_dot[...] = 0.0
            else:
                self._q_dot[...] = q_dot
        except (TypeError, ValueError, IndexError) as exc:
            raise KinematicsError(f"attitude (3, 3) and joint values "
                                  f"({self.table.n_joints},) expected: {exc}") from None
        if not twist:
            self._v3[...] = 0.0
            self._w3[...] = 0.0
        if fk:
            self._finite()
            kernels.forward(self._parent, self._origin, self._axis, self._kind, self._R,
                            self._q, self._joint_pos, self._joint_rot, self._link_pos,
                            self._link_rot)

    def _finite(self) -> None:
        if not kernels.finite(self._R, self._q, self._q_dot, self._v3, self._w3):
            raise KinematicsError(self._nonfinite())

    def _nonfinite(self) -> str:
        return (f"non-finite attitude {self._R.tolist()}, joint values {self._q.tolist()}, "
                f"joint rates {self._q_dot.tolist()} or twist {self._v3.tolist()}, "
                f"{self._w3.tolist()}")

    def _per_wheel(self, x: ArrayLike | None, default: float, what: str,
                   steered_only: bool) -> FloatArray:
        w = self.table.n_wheels
        out = np.full(w, default)
        if x is None:
            return out
        a = np.asarray(x, dtype=float).reshape(-1)
        idx = self.steered if steered_only else np.arange(w)
        if a.size == 1:
            out[idx] = float(a[0])
        elif a.size == idx.size:
            out[idx] = a
        else:
            raise KinematicsError(f"{what}: {a.size} values, expected {idx.size}")
        if not all_finite(out):
            raise KinematicsError(f"{what}: non-finite value in {a.tolist()}")
        return out

    def _normals(self, normals: ArrayLike | str) -> tuple[FloatArray, bool]:
        w = self.table.n_wheels
        if isinstance(normals, str):
            if normals == "triangle":
                return np.empty((w, 3)), True
            if normals == "body":
                return np.tile(self._R[:, 2], (w, 1)), False
            if normals == "plane":
                self._finite()
                kernels.forward(self._parent, self._origin, self._axis, self._kind, self._R,
                                self._q, self._joint_pos, self._joint_rot, self._link_pos,
                                self._link_rot)
                return plane_normals(self._link_pos[self._wheels], self._R[:, 2]), False
            raise KinematicsError(f"unknown normal method {normals!r}; allowed: "
                                  f"{', '.join(NORMAL_METHODS)} or a ({w}, 3) array")
        n = np.array(normals, dtype=float)
        if n.shape != (w, 3) or not np.isfinite(n).all():
            raise KinematicsError(f"contact normals: shape {n.shape}, expected ({w}, 3) "
                                  "finite")
        return n, False

    # ------------------------------------------------------------------ forward kinematics

    def forward(self, position: ArrayLike, R: ArrayLike, q: ArrayLike) -> ChainPose:
        """Every joint frame, link frame and wheel centre in the world [m] from the base
        ``position`` [m], attitude ``R`` (base_link -> world) and joint values ``q`` (n,)."""
        self._load(R, q)
        p = np.asarray(position, dtype=float).reshape(3)
        return ChainPose(self._joint_pos + p, self._joint_rot.copy(), self._link_pos + p,
                         self._link_rot.copy(), self._link_pos[self._wheels] + p)

    def wheel_jacobians(self, R: ArrayLike, q: ArrayLike) -> FloatArray:
        """Eq. 14 as one matrix per wheel (w, 3, 6 + n): wheel ``i``'s centre velocity
        [m/s] is ``J[i] @ concat(v0, w0, q_dot)`` (body twist in the world [m/s, rad/s],
        joint rates [rad/s, m/s])."""
        self._load(R, q)
        out = np.empty((self.table.n_wheels, 3, 6 + self.table.n_joints))
        kernels.jacobians(self._parent, self._axis, self._kind, self._wheels, self._joint_pos,
                          self._joint_rot, self._link_pos, out)
        return out

    def centre_velocities(self, R: ArrayLike, q: ArrayLike, v0: ArrayLike, w0: ArrayLike,
                          q_dot: ArrayLike | None = None) -> FloatArray:
        """Eq. 14: wheel-centre velocities in the world (w, 3) [m/s] for the body twist
        ``v0`` [m/s], ``w0`` [rad/s] (both in the world) and joint rates ``q_dot`` (n,)."""
        try:
            self._v3[...] = v0
            self._w3[...] = w0
        except (TypeError, ValueError) as exc:
            raise KinematicsError(f"body twist: (3,) vectors expected: {exc}") from None
        self._load(R, q, q_dot, twist=True)
        out = np.empty((self.table.n_wheels, 3))
        kernels.centre_velocities(self._parent, self._axis, self._kind, self._wheels,
                                  self._joint_pos, self._joint_rot, self._link_pos, self._q_dot,
                                  self._v3, self._w3, out)
        return out

    def contact_normals(self, R: ArrayLike, q: ArrayLike,
                        method: str = "triangle") -> FloatArray:
        """Estimated unit upward contact normals (w, 3) [-] (module docstring)."""
        self._load(R, q)
        n, own = self._normals(method)
        if own:
            kernels.triangle_normals(self._wheels, self._mates, self._link_pos, self._R, n)
        return n

    # ------------------------------------------------------------------ the two control calls

    def contact_velocities(self, R: ArrayLike, q: ArrayLike, v_body: ArrayLike,
                           w_body: ArrayLike, q_dot: ArrayLike | None = None,
                           normals: ArrayLike | str = "triangle") -> FloatArray:
        """Measured twist -> wheel-centre velocities in each wheel's contact frame (w, 3)
        [m/s], at the measured steering angles (in ``q``).

        ``v_body`` [m/s], ``w_body`` [rad/s]: the body twist in base_link (the
        ``Odometry.twist``); ``q_dot`` (n,) joint rates.  Column 0 is the velocity along
        the wheel's heading (the ``v`` of the slip ratio, Eq. 3), 1 to its left (the slip
        angle is ``atan2(col1, col0)``), 2 along the normal.
        """
        self._load(R, q, q_dot, fk=False)
        try:
            self._v3[...] = v_body
            self._w3[...] = w_body
        except (TypeError, ValueError) as exc:
            raise KinematicsError(f"body twist: (3,) vectors expected: {exc}") from None
        nrm, own = self._normals(normals)
        out = np.empty((self.table.n_wheels, 3))
        status = kernels.measured(self._parent, self._origin, self._axis, self._kind,
                                  self._wheels, self._forward_directions, self._mates, self._R,
                                  self._q, self._q_dot, self._v3, self._w3, nrm, own, out)
        if status & 4:
            raise KinematicsError(self._nonfinite())
        if status:
            raise KinematicsError(f"degenerate contact normals {nrm.tolist()}")
        return out

    def command(self, R: ArrayLike, q: ArrayLike, v: float, yaw_rate: float, *,
                w_body: ArrayLike | None = None, q_dot: ArrayLike | None = None,
                normals: ArrayLike | str = "triangle", beta: ArrayLike | None = None,
                delta_fallback: ArrayLike | None = None,
                steering_limit: ArrayLike | None = None) -> ChainTargets:
        """Body command -> wheel speeds and steering angles (Eq. 14-18).

        Parameters
        ----------
        R : array_like (3, 3)
            Measured attitude (base_link -> odom).
        q : array_like (n,)
            Measured joint values [rad, m] (the steering angles among them).
        v : float
            Commanded body speed along the body x axis [m/s].
        yaw_rate : float
            Commanded angular velocity about the body z axis [rad/s].
        w_body : array_like (3,), optional
            Measured body angular velocity in base_link [rad/s]: its roll and pitch parts
            enter Eq. 15 (its yaw part is replaced by the command).
        q_dot : array_like (n,), optional
            Measured joint rates [rad/s, m/s] (``None``: 0).
        normals : "triangle", "body", "plane" or array_like (w, 3)
            Contact normals in odom, or how to estimate them (module docstring).
        beta : array_like (w,) or scalar, optional
            Slip angles [rad] subtracted for the steered wheels (Eq. 18); default 0.
        delta_fallback : array_like (s,) or scalar, optional
            Steering angles [rad] kept for steered wheels at standstill (default 0).
        steering_limit : array_like (s,) or scalar, optional
            Clip each steered wheel's ``|delta|`` to this [rad].
        """
        return self.commands(R, q, ((v, yaw_rate),), w_body=w_body, q_dot=q_dot,
                             normals=normals, beta=beta, delta_fallback=delta_fallback,
                             steering_limit=steering_limit)[0]

    def commands(self, R: ArrayLike, q: ArrayLike, body: Sequence[tuple[float, float]], *,
                 w_body: ArrayLike | None = None, q_dot: ArrayLike | None = None,
                 normals: ArrayLike | str = "triangle", beta: ArrayLike | None = None,
                 delta_fallback: ArrayLike | None = None,
                 steering_limit: ArrayLike | None = None) -> tuple[ChainTargets, ...]:
        """:meth:`command` for each body command ``(v [m/s], yaw_rate [rad/s])`` of
        ``body`` at the same measured state and options, in order: the inputs are
        checked and prepared once (the inverse kinematics' v_d and v_c of a period).
        Equal to one :meth:`command` call per command; the first one that fails raises.
        """
        self._load(R, q, q_dot, fk=False)
        try:
            self._w3[...] = 0.0 if w_body is None else w_body
            wanted = [(float(v), float(yaw_rate)) for v, yaw_rate in body]
        except (TypeError, ValueError) as exc:
            raise KinematicsError(f"body command: numbers and a (3,) rate expected: {exc}"
                                  ) from None
        w = self.table.n_wheels
        first = self._normals(normals)          # checked before the per-wheel options
        b = self._zero_w if beta is None else self._per_wheel(beta, 0.0, "beta", False)
        fb = self._zero_w if delta_fallback is None else self._per_wheel(
            delta_fallback, 0.0, "delta_fallback", True)
        lim = self._no_limit if steering_limit is None else self._per_wheel(
            steering_limit, -1.0, "steering_limit", True)
        out: list[ChainTargets] = []
        for (v, yaw_rate), (vc, yr) in zip(body, wanted, strict=True):
            nrm, own = first if not out else self._normals(normals)   # one array each
            vo, do, dp = np.empty(w), np.empty(w), np.empty(w)
            vt, mv = np.empty((w, 3)), np.empty(w, dtype=np.bool_)
            status = kernels.command(self._parent, self._origin, self._axis, self._kind,
                                     self._wheels, self._steering, self._forward_directions,
                                     self._mates, self._R, self._q, self._q_dot, vc, yr,
                                     self._w3, nrm, own, b, fb, lim, self.standstill_speed,
                                     vo, do, dp, vt, mv)
            if status & 4:
                raise KinematicsError(f"non-finite body command v = {v}, yaw_rate = "
                                      f"{yaw_rate}, or {self._nonfinite()}")
            if status & 1:
                raise KinematicsError(f"degenerate contact normals {nrm.tolist()}")
            out.append(ChainTargets(v=vo, delta=do[self.steered], delta_plane=dp,
                                    v_contact=vt, normals=nrm, moving=mv))
        return tuple(out)
