"""The planar quasi-static rover of a rover file (paper Sec. III, Fig. 3, Eq. 7-8).

:func:`planar_from_rover` reduces a :class:`~slipctl.core.rover.rover_file.RoverModel`
(a URDF with its joint roles, masses, wheel and soil) to the side view of Fig. 3: a
:class:`~slipctl.core.quasistatic.planar.PlanarRover` whose ``n_s`` planar wheels are
the rover's axle pairs (one left and one right wheel each), front first, and whose
passive joints are its bogies.  The reduction, at zero joint angles:

* **sides**: wheels with a centre at ``y > 0`` are the left side, ``y < 0`` the right
  one; both sides must mirror each other (same ``x``, ``z`` within
  :data:`MIRROR_TOLERANCE`) and carry ``n_s >= 2`` wheels at distinct ``x``;
* **the planar frame**: origin at the midpoint of the front and rear wheel centres,
  ``x`` from the rear towards the front wheel centre, ``z`` up; every wheel centre
  within :data:`LINE_TOLERANCE` of that line (the uniform-slope pose puts them on it);
* **joints**: on each wheel's chain, steering, held and fixed joints are rigid; a
  passive joint must turn about the lateral axis (within :data:`AXIS_TOLERANCE_DEG` of
  the base ``y`` axis) and carry two or more wheels of one side.  One that carries a
  whole side is a rocker: with the rockers coupled by the rover's ``differential`` and
  the terrain symmetric, the body pitches with them, so it is rigid with the body
  (El-Dorado II: one rigid link with two wheels at ``x = +-l``, no joint).  The others
  are the bogies, the planar system's ``n_s - 2`` joints (Eq. 7): pivot at the joint's
  origin, weight and centre of mass of the links below it on both sides;
* **masses**: ``G`` is the whole rover's weight (every link below the base, at its
  inertial's centre of mass), and each planar wheel stands for two physical wheels
  (``wheels_per_axle = 2``), so the wheel-soil model sees ``F_N / 2`` per wheel;
* **torque limit** ``T_max`` (Eq. 11): the smallest effort limit of the wheel joints.

This is the one way a :class:`~slipctl.core.quasistatic.planar.PlanarRover` is built
from a rover; :func:`default_planar` is El-Dorado II's (of
:func:`slipctl.core.rover.rover_file.default_rover`), built once.

Whatever has no planar meaning is refused with a :class:`PlanarTopologyError` naming
the element: a wheel on the mid-plane, unmatched sides, a sliding or rolling passive
joint, a passive joint carrying one wheel or both sides, a rocker without a
differential, more or fewer bogies than ``n_s - 2`` (statically indeterminate or a
mechanism), a wheel joint without an effort limit.
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from slipctl.core.quasistatic.planar import PlanarJoint, PlanarRover, SlipDOF, slip_dof
from slipctl.core.rover.rover_file import RoverModel, default_rover
from slipctl.core.validation import ParameterError

FloatArray = NDArray[np.float64]

#: Largest |y| of a wheel centre taken as on the mid-plane [m].
MID_PLANE_TOLERANCE = 1e-3
#: Largest difference of a left wheel's (x, z) from its right mirror [m].
MIRROR_TOLERANCE = 2e-3
#: Largest distance of a wheel centre from the front-rear wheel line, over the wheelbase [-].
LINE_TOLERANCE = 0.05
#: Largest angle between a passive joint's axis and the base's lateral (y) axis [deg].
AXIS_TOLERANCE_DEG = 5.0
#: Standard gravity [m/s^2].
GRAVITY = 9.81


class PlanarTopologyError(ParameterError):
    """A rover has no planar quasi-static model; the message names the element."""


@dataclass(frozen=True)
class PlanarFromRover:
    """A rover's planar model and how its wheels map onto it.

    Attributes
    ----------
    planar : the planar rover (Fig. 3).
    axles : per planar wheel, front first, the (left, right) wheel joint names.
    rockers : passive joints taken rigid with the body (coupled by the differential).
    bogies : per planar joint, the (left, right) passive joint names.
    dof : the Eq. 7 count for the planar wheels (``dof.slip_dof = n_s - 1``, Eq. 8).
    """

    planar: PlanarRover
    axles: tuple[tuple[str, str], ...]
    rockers: tuple[str, ...]
    bogies: tuple[tuple[str, str], ...]
    dof: SlipDOF

    @property
    def n_s(self) -> int:
        """Planar wheels = wheels per side."""
        return self.planar.n_s


def _where(rover: RoverModel) -> str:
    return f"rover {rover.name!r}" + (f" ({rover.path})" if rover.path else "")


def _link_coms(rover: RoverModel) -> dict[str, tuple[float, FloatArray]]:
    """Per link, its mass [kg] and centre of mass in the base frame at zero joints [m]."""
    out = {}
    for name, lm in rover.link_masses.items():
        T = rover.urdf.pose_in(rover.base_link, name)
        out[name] = (lm.mass, T[:3, :3] @ np.asarray(lm.com, dtype=float) + T[:3, 3])
    return out


def _below(rover: RoverModel, link: str) -> list[str]:
    """``link`` and every link under it."""
    return [n for n in rover.link_masses if rover.urdf.chain(link, n) is not None]


def _sides(rover: RoverModel) -> tuple[list[int], list[int]]:
    """Wheel indices of the left and right sides, each front first (mirrored pairs)."""
    where = _where(rover)
    wheels = rover.roles.wheels
    pos = rover.positions
    for w, p in zip(wheels, pos, strict=True):
        if abs(p[1]) <= MID_PLANE_TOLERANCE:
            raise PlanarTopologyError(
                f"{where}: wheel {w.joint!r} lies on the mid-plane (y = {p[1]:.4g} m): the "
                "planar analysis pairs a left and a right wheel per axle")
    left = sorted((i for i in range(len(wheels)) if pos[i, 1] > 0), key=lambda i: -pos[i, 0])
    right = sorted((i for i in range(len(wheels)) if pos[i, 1] < 0), key=lambda i: -pos[i, 0])
    if len(left) != len(right):
        raise PlanarTopologyError(
            f"{where}: {len(left)} wheels on the left ("
            + ", ".join(wheels[i].joint for i in left) + f") but {len(right)} on the right ("
            + ", ".join(wheels[i].joint for i in right) + "): the sides must mirror")
    if len(left) < 2:
        raise PlanarTopologyError(f"{where}: {len(left)} wheel per side; the planar "
                                  "analysis needs n_s >= 2 (Eq. 7)")
    for side in (left, right):
        for a, b in itertools.pairwise(side):
            if pos[a, 0] - pos[b, 0] <= MIRROR_TOLERANCE:
                raise PlanarTopologyError(
                    f"{where}: wheels {wheels[a].joint!r} and {wheels[b].joint!r} stand at "
                    f"the same x = {pos[a, 0]:.4g} m on one side (dual wheels have no "
                    "planar model)")
    for a, b in zip(left, right, strict=True):
        d = float(np.max(np.abs(pos[a, [0, 2]] - pos[b, [0, 2]])))
        if d > MIRROR_TOLERANCE:
            raise PlanarTopologyError(
                f"{where}: left wheel {wheels[a].joint!r} at (x, z) = "
                f"({pos[a, 0]:.4g}, {pos[a, 2]:.4g}) m and right wheel {wheels[b].joint!r} at "
                f"({pos[b, 0]:.4g}, {pos[b, 2]:.4g}) m differ by {d:.3g} m > "
                f"{MIRROR_TOLERANCE:g} m: the sides must mirror")
    return left, right


def _side_joints(rover: RoverModel, side: list[int], other: list[int]
                 ) -> dict[frozenset[int], str]:
    """The passive joints on one side's chains, keyed by the planar wheels they carry."""
    where = _where(rover)
    wheels = rover.roles.wheels
    passive = set(rover.roles.passive_joints)
    other_chains = {n for i in other for n in wheels[i].chain}
    carried: dict[str, set[int]] = {}
    for k, i in enumerate(side):
        for name in wheels[i].chain[:-1]:
            if name in passive:
                carried.setdefault(name, set()).add(k)
    out: dict[frozenset[int], str] = {}
    for name, ks in carried.items():
        j = rover.urdf.joint(name)
        if j.kind == "prismatic":
            raise PlanarTopologyError(
                f"{where}: passive joint {name!r} slides (prismatic): a sliding suspension "
                "has no pivot in the planar model of Eq. 7")
        axis = rover.urdf.axis_in(rover.base_link, j)
        angle = math.degrees(math.acos(min(1.0, abs(float(axis[1])))))
        if angle > AXIS_TOLERANCE_DEG:
            raise PlanarTopologyError(
                f"{where}: passive joint {name!r} turns about "
                f"({axis[0]:.3g}, {axis[1]:.3g}, {axis[2]:.3g}) in {rover.base_link!r}, "
                f"{angle:.1f} deg from the lateral axis: it has no planar meaning (a "
                "locked joint belongs in held_joints)")
        if name in other_chains:
            raise PlanarTopologyError(
                f"{where}: passive joint {name!r} carries wheels of both sides: the planar "
                "model needs one rocker or bogie per side")
        if len(ks) == 1:
            w = wheels[side[next(iter(ks))]].joint
            raise PlanarTopologyError(
                f"{where}: passive joint {name!r} carries only wheel {w!r}: a single-wheel "
                "pivot has no planar meaning in Eq. 7 (a locked one belongs in held_joints)")
        if len(ks) == len(side) and (rover.differential is None
                                     or name not in rover.differential):
            raise PlanarTopologyError(
                f"{where}: passive joint {name!r} carries the whole side but no "
                "differential couples it to the other side's: the body's pitch is "
                "undetermined (name the pair in 'differential')")
        key = frozenset(ks)
        if key in out:
            raise PlanarTopologyError(
                f"{where}: passive joints {out[key]!r} and {name!r} carry the same wheels "
                "in series: the planar statics is a mechanism")
        out[key] = name
    return out


def planar_from_rover(rover: RoverModel, g: float = GRAVITY) -> PlanarFromRover:
    """The planar quasi-static model of a rover file's rover (module docstring).

    Parameters
    ----------
    rover : the rover (:func:`~slipctl.core.rover.rover_file.load_rover_file`).
    g : gravity [m/s^2] for the weight ``G``.

    Raises
    ------
    PlanarTopologyError
        The rover has no planar model; the message names the wheel or joint.
    """
    where = _where(rover)
    wheels = rover.roles.wheels
    pos = rover.positions
    left, right = _sides(rover)
    n_s = len(left)
    front, rear = pos[left[0], [0, 2]], pos[left[-1], [0, 2]]
    origin = 0.5 * (front + rear)
    e = (front - rear) / float(np.linalg.norm(front - rear))
    to_planar = np.array([[e[0], e[1]], [-e[1], e[0]]])   # rotation by -atan2(e_z, e_x)

    def planar(p: FloatArray) -> FloatArray:
        return np.asarray(to_planar @ (np.asarray(p, dtype=float)[[0, 2]] - origin))

    xz = np.array([planar(pos[i]) for i in left])
    base = float(np.linalg.norm(front - rear))
    for k, i in enumerate(left):
        if abs(xz[k, 1]) > LINE_TOLERANCE * base:
            raise PlanarTopologyError(
                f"{where}: wheel {wheels[i].joint!r} is {xz[k, 1]:.3g} m off the line of the "
                f"front and rear wheel centres (> {LINE_TOLERANCE:g} x the wheelbase "
                f"{base:.3g} m) at zero joints: the slope pose needs the wheels on one line")
    jl, jr = _side_joints(rover, left, right), _side_joints(rover, right, left)
    for key, name in jl.items():
        if key not in jr:
            raise PlanarTopologyError(
                f"{where}: passive joint {name!r} on the left has no mirror on the right "
                "carrying the same axles: the sides must mirror")
    for key, name in jr.items():
        if key not in jl:
            raise PlanarTopologyError(
                f"{where}: passive joint {name!r} on the right has no mirror on the left "
                "carrying the same axles: the sides must mirror")
    coms = _link_coms(rover)
    m_total = sum(m for m, _ in coms.values())
    com = planar(np.sum([m * c for m, c in coms.values()], axis=0) / m_total)
    rockers = tuple(n for key, n in [*jl.items(), *jr.items()] if len(key) == n_s)
    joints, bogies = [], []
    for key in sorted((k for k in jl if len(k) < n_s), key=lambda k: (len(k), min(k))):
        names = (jl[key], jr[key])
        links = [n for j in names for n in _below(rover, rover.urdf.joint(j).child)]
        m = sum(coms[n][0] for n in links)
        c = (np.sum([coms[n][0] * coms[n][1] for n in links], axis=0) / m if m > 0
             else np.asarray(rover.urdf.pose_in(rover.base_link,
                                                rover.urdf.joint(jl[key]).child)[:3, 3]))
        pivot = planar(rover.urdf.pose_in(rover.base_link, rover.urdf.joint(jl[key]).child)
                       [:3, 3])
        joints.append(PlanarJoint(pivot=(float(pivot[0]), float(pivot[1])),
                                  wheels=tuple(sorted(key)), weight=m * g,
                                  com=tuple(float(v) for v in planar(c))))  # type: ignore[arg-type]
        bogies.append(names)
    efforts = []
    for w in wheels:
        eff = rover.limits.get(w.joint, {}).get("effort")
        if eff is None or not eff > 0.0:
            raise PlanarTopologyError(
                f"{where}: wheel joint {w.joint!r} has no effort limit (effort = {eff!r}): "
                "Eq. 11's torque limit T_max needs one (limits: {joint: {effort: N m}})")
        efforts.append(float(eff))
    # all on the line (to rounding): the default, no heights
    wheel_z = (() if np.all(np.abs(xz[:, 1]) < 1e-12)
               else tuple(float(v) for v in xz[:, 1]))
    try:
        rv = PlanarRover(wheel_x=tuple(float(v) for v in xz[:, 0]),
                         com=(float(com[0]), float(com[1])), weight=m_total * g,
                         wheel=rover.wheel, soil=rover.soil, t_max=min(efforts),
                         wheels_per_axle=2, wheel_z=wheel_z,
                         joints=tuple(joints), name=f"{rover.name} (planar, {n_s} axle pairs)")
    except ParameterError as exc:
        raise PlanarTopologyError(
            f"{where}: {n_s} wheels per side (" + ", ".join(wheels[i].joint for i in left)
            + f") on bogie joints [{', '.join(b[0] for b in bogies)}]: {exc}") from None
    return PlanarFromRover(rv, tuple((wheels[a].joint, wheels[b].joint)
                                     for a, b in zip(left, right, strict=True)),
                           rockers, tuple(bogies), slip_dof(n_s))


@functools.cache
def default_planar() -> PlanarFromRover:
    """The planar model of the default rover, El-Dorado II
    (:func:`~slipctl.core.rover.rover_file.default_rover`), built once (frozen: every
    caller may share it).  Its centre of mass is the URDF's: 0.18 m above the
    wheel-centre line."""
    return planar_from_rover(default_rover())
