"""Planar rover geometry and the slip-ratio DOF count (paper Sec. III, Eq. 7, Fig. 3, 4).

A rover on terrain symmetric about its mid-plane is reduced to a planar system
of ``n_s`` wheels (Fig. 3): each planar wheel stands for the axle *pair* of
physical wheels (left + right), and ``G`` is the whole rover's weight.  The
equilibrium of this system is :class:`~slipctl.core.quasistatic.model.QuasiStaticModel`;
a rover file's planar model is built by
:func:`slipctl.core.quasistatic.from_rover.planar_from_rover` (the one builder).

Frames and signs (see docs/quasistatic.md):

* body frame: origin on the line of the wheel centres, ``x`` forward along it,
  ``z`` up; wheel 1 is the front (uphill) wheel, wheel ``n_s`` the rear;
  the body is rotated by the pitch ``psi`` (nose up positive);
* contact angle ``gamma_i``: the terrain tangent under wheel i rises by
  ``gamma_i`` (uphill positive).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from slipctl.core.rover.params import SoilParams, WheelParams
from slipctl.core.validation import ParameterError, check_range

FloatArray = NDArray[np.float64]

#: Largest |contact angle| / |pitch| accepted [rad].
ANGLE_MAX = math.radians(60.0)


# --------------------------------------------------------------------------- Eq. 7
@dataclass(frozen=True)
class SlipDOF:
    """The counts of Eq. 7 for a planar robot with ``n_s`` wheels (Fig. 3).

    Attributes
    ----------
    n_s : wheels of the planar system (4-, 6-, 8-wheeled rover: 2, 3, 4)
    n_links : rigid links ``n_s - 1`` (3 equilibrium equations each)
    n_joints : passive joints ``n_s - 2`` (2 unknown reaction forces each)
    wheel_unknowns : ``3*n_s`` soil unknowns (F_N, F_DP, M_R per wheel)
    unknown_forces : ``delta_f = 3 n_s + 2 (n_s - 2) - 3 (n_s - 1) = 2 n_s - 1``
    terramechanics_equations : ``2 n_s`` (F_DP and M_R of Eq. 4 per wheel)
    slip_unknowns : ``n_s`` slip ratios introduced by those equations
    slip_dof : ``delta_s = delta_f + n_s - 2 n_s = n_s - 1``
    """

    n_s: int
    n_links: int
    n_joints: int
    wheel_unknowns: int
    unknown_forces: int
    terramechanics_equations: int
    slip_unknowns: int
    slip_dof: int


def slip_dof(n_s: int) -> SlipDOF:
    """DOF analysis of Eq. 7 for ``n_s >= 2`` planar wheels.

    Raises
    ------
    ParameterError
        ``n_s`` is not an integer >= 2.
    """
    if isinstance(n_s, bool) or not isinstance(n_s, int | np.integer) or n_s < 2:
        raise ParameterError(f"n_s = {n_s!r} must be an integer >= 2")
    n = int(n_s)
    links, joints = n - 1, n - 2
    forces = 3 * n + 2 * joints - 3 * links
    return SlipDOF(n_s=n, n_links=links, n_joints=joints, wheel_unknowns=3 * n,
                   unknown_forces=forces, terramechanics_equations=2 * n, slip_unknowns=n,
                   slip_dof=forces + n - 2 * n)


# --------------------------------------------------------------------------- geometry
@dataclass(frozen=True)
class PlanarJoint:
    """A frictionless pivot carrying a sub-assembly (a bogie) of the planar rover.

    Parameters
    ----------
    pivot : (x, z) of the pivot in the body frame [m].
    wheels : 0-based indices of every wheel distal to the pivot (>= 2).
    weight : weight of the distal sub-assembly [N] (part of the rover's G; 0: massless).
    com : (x, z) of that weight in the body frame [m].
    """

    pivot: tuple[float, float]
    wheels: tuple[int, ...]
    weight: float = 0.0
    com: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        check_range("joint.weight", self.weight, 0.0, None)
        if len(self.wheels) < 2 or len(set(self.wheels)) != len(self.wheels):
            raise ParameterError(f"joint.wheels = {self.wheels!r}: need >= 2 distinct wheels")


@dataclass(frozen=True)
class PlanarRover:
    """The planar (side-symmetric) rover of Fig. 3 / Fig. 4.

    Parameters
    ----------
    wheel_x : wheel-centre positions along the body x axis [m], wheel 1 (front) first,
        strictly decreasing.
    com : (x, z) of the whole rover's centre of mass in the body frame [m].
    weight : the whole rover's weight G [N] (shared by ``n_s * wheels_per_axle``
        physical wheels).
    wheel, soil : the wheel-soil model's parameter sets (one physical wheel).
    t_max : torque limit of one physical wheel's motor [N*m] (Eq. 11 T_max).
    wheels_per_axle : physical wheels one planar wheel stands for (2: left + right).
    wheel_z : wheel-centre heights in the body frame [m] (default all 0).
    joints : passive joints (bogies); ``n_s - 2`` of them make the statics determinate.
    name : a label.
    """

    wheel_x: tuple[float, ...]
    com: tuple[float, float]
    weight: float
    wheel: WheelParams
    soil: SoilParams
    t_max: float
    wheels_per_axle: int = 2
    wheel_z: tuple[float, ...] = ()
    joints: tuple[PlanarJoint, ...] = ()
    name: str = ""

    def __post_init__(self) -> None:
        n = len(self.wheel_x)
        if n < 2:
            raise ParameterError(f"wheel_x = {self.wheel_x!r}: need >= 2 wheels")
        x = np.asarray(self.wheel_x, dtype=float)
        if not np.all(np.isfinite(x)) or np.any(np.diff(x) >= 0.0):
            raise ParameterError(
                f"wheel_x = {self.wheel_x!r} must be finite and strictly decreasing "
                "(wheel 1 = front)")
        if self.wheel_z and len(self.wheel_z) != n:
            raise ParameterError(f"wheel_z = {self.wheel_z!r} needs {n} values")
        check_range("weight", self.weight, 0.0, None, lo_open=True)
        check_range("t_max", self.t_max, 0.0, None, lo_open=True)
        if isinstance(self.wheels_per_axle, bool) or self.wheels_per_axle < 1:
            raise ParameterError(f"wheels_per_axle = {self.wheels_per_axle!r} must be >= 1")
        if len(self.joints) != n - 2:
            raise ParameterError(
                f"{len(self.joints)} joints for {n} wheels: a statically determinate planar "
                f"rover has n_s - 2 = {n - 2} passive joints (Eq. 7)")
        sets = [frozenset(j.wheels) for j in self.joints]
        for j, sj in zip(self.joints, sets, strict=True):
            if not sj <= set(range(n)) or len(sj) == n:
                raise ParameterError(
                    f"joint wheels {j.wheels!r} must be a proper subset of 0..{n - 1}")
        for a in sets:
            for b in sets:
                if a is not b and (a & b) and not (a <= b or b <= a):
                    raise ParameterError(
                        f"joint wheel sets {sorted(a)} and {sorted(b)} overlap without nesting")
        if sum(j.weight for j in self.joints) > self.weight:
            raise ParameterError("joint sub-assembly weights exceed the rover weight "
                                 f"{self.weight!r} N")

    @property
    def n_s(self) -> int:
        """Number of planar wheels."""
        return len(self.wheel_x)

    @property
    def n_wheels(self) -> int:
        """Number of physical wheels ``n_w = n_s * wheels_per_axle``."""
        return self.n_s * self.wheels_per_axle

    def body_points(self) -> FloatArray:
        """Wheel centres in the body frame, shape (n_s, 2) [m]."""
        z = self.wheel_z or (0.0,) * self.n_s
        return np.column_stack([np.asarray(self.wheel_x, float), np.asarray(z, float)])


def multiwheel_rover(base: PlanarRover, n_s: int, pivot_height: float = 0.05) -> PlanarRover:
    """A 6- or 8-wheeled (``n_s`` = 3 or 4) variant of a two-axle planar rover.

    Same wheel, soil, weight, centre of mass and overall wheelbase; the wheels are
    spread evenly between the front and rear wheel of ``base``.  ``n_s = 3``: a
    rocker-bogie (front wheel on the rocker, a massless bogie pivoted midway between
    wheels 2 and 3, ``pivot_height`` [m] above the wheel-centre line);
    ``n_s = 4``: two massless bogies (wheels 1-2 and 3-4) on the main rocker.
    ``n_s = 2`` returns ``base``.
    """
    if n_s == 2:
        return base
    x_front, x_rear = base.wheel_x[0], base.wheel_x[-1]
    if n_s == 3:
        xs = np.linspace(x_front, x_rear, 3)
        joints: tuple[PlanarJoint, ...] = (
            PlanarJoint(pivot=(0.5 * (xs[1] + xs[2]), pivot_height), wheels=(1, 2)),)
    elif n_s == 4:
        xs = np.linspace(x_front, x_rear, 4)
        joints = (PlanarJoint(pivot=(0.5 * (xs[0] + xs[1]), pivot_height), wheels=(0, 1)),
                  PlanarJoint(pivot=(0.5 * (xs[2] + xs[3]), pivot_height), wheels=(2, 3)))
    else:
        raise ParameterError(f"n_s = {n_s!r}: multiwheel_rover builds n_s = 2, 3 or 4")
    return PlanarRover(wheel_x=tuple(float(v) for v in xs), com=base.com, weight=base.weight,
                       wheel=base.wheel, soil=base.soil, t_max=base.t_max,
                       wheels_per_axle=base.wheels_per_axle, joints=joints,
                       name=f"{2 * n_s}-wheeled variant of {base.name}")


@dataclass(frozen=True)
class PlanarPose:
    """Where the planar rover stands: body pitch, contact angles, joint angles [rad].

    ``gammas[i]`` is the terrain slope under wheel i (uphill positive);
    ``joint_angles[j]`` rotates joint j's sub-assembly about its pivot (nose up
    positive).  Use :meth:`uniform_slope` for the simple case.
    """

    pitch: float
    gammas: tuple[float, ...]
    joint_angles: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        for name, vals in (("pitch", (self.pitch,)), ("gammas", self.gammas),
                           ("joint_angles", self.joint_angles)):
            for v in vals:
                if not (math.isfinite(v) and abs(v) <= ANGLE_MAX):
                    raise ParameterError(
                        f"{name} value {v!r} rad is outside [-{ANGLE_MAX:.3f}, {ANGLE_MAX:.3f}]")

    @classmethod
    def uniform_slope(cls, slope: float, n_s: int) -> PlanarPose:
        """All wheels on one straight slope of ``slope`` [rad] (uphill positive)."""
        return cls(pitch=float(slope), gammas=(float(slope),) * n_s,
                   joint_angles=(0.0,) * max(n_s - 2, 0))
