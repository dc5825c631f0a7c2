"""A rover file's rover as the controller drives it: which joints it reads, in which
order it commands, and its limits.

The controller nodes (inverse kinematics, slip estimation, the mux) all read the same
facts of a :class:`~slipctl.core.rover.rover_file.RoverModel`; :class:`DrivenRover` is
them, computed once:

* the wheel joints (the order of every wheel command and every per-wheel array) and
  the steering joints (the order of the steering command; unsteered wheels have none);
* the chain joints: every moving joint on the chains from the body to the wheels but
  the wheels' spin (steering, suspension), whose angles Eq. 14 needs, and their
  places in the kinematics' full joint vector;
* the joints the driver may also send (every other moving joint of the URDF);
* the shearing radius r_s [m], the wheels' speed limit [rad/s] and each steered
  wheel's angle limit [rad]: the rover model's, i.e. the URDF's, the rover file's, or
  the defaults of :mod:`slipctl.core.rover.limits` where neither gives one;
* for a skid-steer (no steering joint) with an ``effective_track`` in its rover file:
  the yaw gain ``effective_track / track``.  A skid-steer's wheels scrub sideways as it
  turns, so its speed difference turns it less than the rigid-body Eq. 14 says; on flat
  ground Eq. 14 gives ``v_i = v - yaw_rate * y_i``, and scaling the yaw rate by the gain
  is the wheels at ``y_i * effective_track / track``: the same model the bag tools use
  (docs/bags.md, "Skid-steer").  With ``effective_track_by_curvature`` (the
  effective track by path curvature, :mod:`slipctl.core.kinematics.skid_turning`) the
  gain is that of the command's curvature: :meth:`DrivenRover.yaw_gain_at`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from slipctl.core.kinematics.chain import FIXED
from slipctl.core.kinematics.general import ChainKinematics
from slipctl.core.kinematics.skid_turning import TurningTracks
from slipctl.core.rover.roles import spin_sign
from slipctl.core.rover.rover_file import RoverModel

FloatArray = NDArray[np.float64]


def wheel_speed_limit(model: RoverModel) -> float:
    """The tightest wheel velocity limit of ``model`` [rad/s] (inf: none)."""
    speeds = [abs(float(v)) for w in model.wheel_joints
              if (v := model.limits.get(w, {}).get("velocity")) is not None and v]
    return min(speeds) if speeds else math.inf


def steering_limits(model: RoverModel) -> tuple[float, ...]:
    """Per steered wheel of ``model``, the smaller of its |lower|, |upper| [rad] (inf:
    none)."""
    out = []
    for s in model.steering_joints:
        lim = model.limits.get(s, {})
        lo, hi = lim.get("lower"), lim.get("upper")
        out.append(math.inf if lo is None or hi is None
                   else min(abs(float(lo)), abs(float(hi))))
    return tuple(out)


def _cot(gamma: float | None) -> float:
    """``1 / tan(gamma)`` of a roller angle [rad], 0 for none (a standard wheel)."""
    return 0.0 if gamma is None else 1.0 / math.tan(gamma)


@dataclass(frozen=True)
class DrivenRover:
    """The controller's view of a rover (module docstring).

    Attributes
    ----------
    name : rover name.
    kinematics : Eq. 14-18 of its joint table.
    wheel_joints, steering_joints : command orders.
    chain_joints : joints whose angles [rad, m] and rates Eq. 14 reads.
    chain_index : their places in the kinematics' joint vector.
    other_joints : the URDF's other moving joints (a driver may send them too).
    r_s : shearing radius of the wheels [m] (Eq. 3).
    omega_max : the tightest wheel velocity limit of the URDF [rad/s] (inf: none).
    steering_limits : per steered wheel, the smaller of its |lower|, |upper| [rad] (inf:
        none).
    yaw_gain : factor on the commanded yaw rate (1 but for a skid-steer with an
        effective track) [-].
    lateral : each wheel's y in the body frame at zero joints [m].
    spin : each wheel's spin sign [-]: +1 when its joint axis points along the body's +y
        at zero joints (a positive speed rolls it forward), -1 along -y (M1's sign; the
        inverse kinematics' speeds carry it already).
    effort_limits : each wheel joint's effort limit [N m] (inf: none), for the torque
        saturation on /diagnostics.
    turning : a skid-steer's effective track by curvature (None: ``yaw_gain`` at every
        curvature).
    track : the geometric track ``max y - min y`` [m].
    roller_cot : each wheel's ``1 / tan(roller_angle)`` [-] (0: a standard wheel): a
        mecanum or omni wheel is driven by ``v_lon + roller_cot * v_lat`` (docs/bags.md).
    """

    name: str
    kinematics: ChainKinematics
    wheel_joints: tuple[str, ...]
    steering_joints: tuple[str, ...]
    chain_joints: tuple[str, ...]
    chain_index: tuple[int, ...]
    other_joints: tuple[str, ...]
    r_s: float
    omega_max: float
    steering_limits: tuple[float, ...]
    yaw_gain: float = 1.0
    lateral: tuple[float, ...] = ()
    spin: tuple[int, ...] = ()
    effort_limits: tuple[float, ...] = ()
    turning: TurningTracks | None = None
    track: float = 0.0
    roller_cot: tuple[float, ...] = ()

    @classmethod
    def from_model(cls, model: RoverModel, warm_up: bool = True) -> DrivenRover:
        """The driven rover of ``model``; with ``warm_up`` its kernels compiled, or
        loaded, here (:meth:`warm_up`), else at their first call (the mux, which calls
        none: no numba in its process until the rest of the controller loads it)."""
        table = model.joint_table()
        kin = ChainKinematics(table)
        wheels = {int(w) for w in table.wheels}
        index = tuple(j for j in range(table.n_joints)
                      if int(table.kind[j]) != FIXED and j not in wheels)
        chain = tuple(table.names[j] for j in index)
        used = set(chain) | set(model.wheel_joints)
        other = tuple(j.name for j in model.urdf.joints if j.movable and j.name not in used)
        gain = 1.0
        ys = model.positions[:, 1]
        track = float(np.max(ys) - np.min(ys))
        if not model.steering_joints and model.effective_track and track > 0.0:
            gain = float(model.effective_track) / track
        rover = cls(model.name, kin, tuple(model.wheel_joints), tuple(model.steering_joints),
                    chain, index, other, float(model.wheel.r_s),
                    wheel_speed_limit(model), steering_limits(model), gain,
                    tuple(float(y) for y in ys),
                    tuple(spin_sign(model.urdf, model.base_link, w.joint)
                          for w in model.roles.wheels),
                    tuple(float(model.limits.get(w, {}).get("effort") or math.inf)
                          for w in model.wheel_joints),
                    None if model.steering_joints or track <= 0.0
                    else model.effective_track_by_curvature, track,
                    tuple(_cot(model.wheel_kinds.get(j, ("standard", None))[1])
                          for j in model.wheel_joints))
        if warm_up:
            rover.warm_up()
        return rover

    @property
    def n_wheels(self) -> int:
        """Number of wheels."""
        return len(self.wheel_joints)

    @property
    def n_steering(self) -> int:
        """Number of steered wheels."""
        return len(self.steering_joints)

    def yaw_gain_at(self, v: float, yaw_rate: float) -> float:
        """The factor [-] on the commanded yaw rate for the command ``(v [m/s],
        yaw_rate [rad/s])``: ``B_eff(|yaw_rate / v|) / track`` with a table of effective
        tracks, else :attr:`yaw_gain`."""
        if self.turning is None:
            return self.yaw_gain
        return self.turning.track_for(v, yaw_rate) / self.track

    @property
    def side_lateral(self) -> tuple[float, ...] | None:
        """For a rover without steering joints (it steers by its wheel speeds alone):
        each wheel's y [m] times the yaw gain, what M1 steers by
        (:func:`slipctl.core.control.modes.m1_wheel_speeds`); None for a steered rover."""
        if self.n_steering:
            return None
        return tuple(self.yaw_gain * y for y in self.lateral)

    def side_lateral_at(self, v: float, yaw_rate: float) -> tuple[float, ...] | None:
        """:attr:`side_lateral` for the command ``(v [m/s], yaw_rate [rad/s])``: each
        wheel's y [m] times :meth:`yaw_gain_at`; None for a steered rover."""
        if self.n_steering:
            return None
        gain = self.yaw_gain_at(v, yaw_rate)
        return tuple(gain * y for y in self.lateral)

    @property
    def required_joints(self) -> tuple[str, ...]:
        """Every joint the driver must send: the wheels and the chain joints."""
        return self.wheel_joints + tuple(j for j in self.chain_joints
                                         if j not in self.wheel_joints)

    def joint_vectors(self, angles: Sequence[float], rates: Sequence[float] | None,
                      max_rate: float = math.inf) -> tuple[FloatArray, FloatArray]:
        """The kinematics' full joint vectors ``(q, q_dot)`` [rad, m; rad/s, m/s] from
        the chain joints' ``angles`` and ``rates`` (None, non-finite or above
        ``max_rate``: 0)."""
        n = self.kinematics.table.n_joints
        q, q_dot = np.zeros(n), np.zeros(n)
        idx = list(self.chain_index)
        q[idx] = angles
        if rates is not None:
            q_dot[idx] = [v if math.isfinite(v) and abs(v) <= max_rate else 0.0
                          for v in rates]
        return q, q_dot

    def drives_like(self, other: DrivenRover) -> bool:
        """Whether ``other`` is driven exactly as this rover: the same joints in the same
        orders, the same joint table (every origin, axis and radius), r_s, limits, yaw
        gain and spin signs.  Joint names alone do not make two rovers the same."""
        a, b = self.kinematics.table, other.kinematics.table
        arrays = ("parent", "origin", "axis", "kind", "wheels", "steering", "radius")
        return (a.names == b.names
                and all(np.array_equal(getattr(a, k), getattr(b, k)) for k in arrays)
                and (self.wheel_joints, self.steering_joints, self.chain_joints,
                     self.chain_index, self.other_joints, self.r_s, self.omega_max,
                     self.steering_limits, self.yaw_gain, self.lateral, self.spin,
                     self.turning)
                == (other.wheel_joints, other.steering_joints, other.chain_joints,
                    other.chain_index, other.other_joints, other.r_s, other.omega_max,
                    other.steering_limits, other.yaw_gain, other.lateral, other.spin,
                    other.turning))

    def warm_up(self) -> None:
        """Run both kernels once (compiled, or loaded from the cache, now and not at the
        first message)."""
        n = self.kinematics.table.n_joints
        eye, z3, zn = np.eye(3), np.zeros(3), np.zeros(n)
        self.kinematics.contact_velocities(eye, zn, z3, z3, zn)
        self.kinematics.command(eye, zn, 0.1, 0.0, normals="body")
