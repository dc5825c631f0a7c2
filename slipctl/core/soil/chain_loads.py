"""Per-wheel loads of a drive from a 3D quasi-static balance at the measured pose and
joint angles (rough ground; docs/soil.md).

The planar model (:mod:`slipctl.core.soil.loads`) shares each axle's load between its two
wheels and stands the rover on one slope.  Under single wheels on rough ground each wheel
has its own contact angle and the differential shares the load between the sides.  Here,
at each instant (all vectors in the world frame, from the chain's forward kinematics,
:meth:`~slipctl.core.kinematics.general.ChainKinematics.forward`, at the measured attitude
and joint angles):

* **contact frame of wheel j** (Eq. 16-17 with the contact angle from the wheel's own
  motion): ``t_j`` the direction of the wheel-centre velocity across the axle (the
  ground's tangent under the wheel in steady contact,
  :attr:`~slipctl.core.offline.chain_slip.ChainTravel.travel_dir`), the axle ``a_j``
  (forward-rolling sense), the normal ``n_j = t_j x a_j`` turned upwards and the
  heading ``f_j = a_j x n_j`` (the drawbar pull's direction, as the simulator's);
  without a travel direction (standstill) the body's z axis is the normal;
* **forces at the wheel centre**: ``N_j n_j + T_j f_j + L_j l_j`` (``l_j = n_j x f_j``)
  and the couple ``-M_j a_j``, with ``T_j = F_DP(s_j, N_j)`` and ``M_j = M_R(s_j, N_j)``
  of the wheel-soil model at the measured slip (Eq. 1-6);
* **equations**: the force balance along the body's y and z axes (the one along x is
  left out: with measured slips the drawbar pulls need not balance the weight's
  component, the rover accelerates), the moment balance about the centre of mass (3),
  and each passive joint's: the generalized force ``tau_X`` of the loads on its distal
  links (wheels' forces and couples, the links' weight) about its axis is zero for a
  free joint, and ``tau_a + ratio * tau_b = 0`` for a differential pair (virtual work
  with ``q_b = ratio * q_a``);
* **unknowns**: the normal forces ``N_j`` and a lateral force field ``L_j = l0 + l1 x_j``
  (``x_j`` the wheel's position along the body; the lateral force's distribution is
  statically indeterminate, and it enters the normal forces through the roll moment
  only); least squares (exact when the counts agree: El-Dorado II has 4 + 2 unknowns
  and 5 + 1 equations);
* ``T`` and ``M`` depend on ``N``: fixed-point iteration from ``T = M = 0``.

Wheel accelerations and the body's are left out (quasi-static); the drive's rules keep
the steady instants.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipctl.core.errors import DomainError
from slipctl.core.kinematics.general import ChainKinematics, ChainPose
from slipctl.core.kinematics.rotations import KinematicsError
from slipctl.core.rover.params import SoilParams, WheelParams
from slipctl.core.rover.rover_file import RoverModel
from slipctl.core.terrain.heightfield import Heightfield
from slipctl.core.terramechanics.wheel import WheelSoilModel

FloatArray = NDArray[np.float64]
#: Gravity [m/s^2] (the simulator's).
GRAVITY = 9.81


class ChainLoadError(DomainError, ValueError):
    """Inputs of mismatched shapes, or a rover the balance cannot describe."""


@dataclass(frozen=True)
class ContactGeometry:
    """The balance's equations without the soil's forces, at n instants (w wheels, e
    equations, u unknowns: the w normal forces and the lateral field's two).

    Attributes
    ----------
    A : (n, e, u) coefficients of the unknowns [m or -]
    b : (n, e) the weight's terms [N or N*m]
    A_T : (n, e, w) coefficients of the drawbar pulls T_j [m or -]
    A_M : (n, e, w) coefficients of the resistance moments M_j [-]
    """

    A: FloatArray
    b: FloatArray
    A_T: FloatArray
    A_M: FloatArray

    def __post_init__(self) -> None:
        n, e, u = np.shape(self.A)
        w = u - 2
        for name, want in (("b", (n, e)), ("A_T", (n, e, w)), ("A_M", (n, e, w))):
            if np.shape(getattr(self, name)) != want:
                raise ChainLoadError(f"{name} has shape {np.shape(getattr(self, name))}, "
                                     f"needs {want}")

    def __len__(self) -> int:
        return int(self.A.shape[0])

    def rows(self, mask: ArrayLike) -> ContactGeometry:
        """The instants ``mask`` selects."""
        m = np.asarray(mask)
        return ContactGeometry(self.A[m], self.b[m], self.A_T[m], self.A_M[m])


def _subtrees(rover: RoverModel) -> dict[str, list[str]]:
    """Per passive joint, the links below it."""
    out: dict[str, list[str]] = {}
    for q in rover.roles.passive_joints:
        child = rover.urdf.joint(q).child
        links, todo = [], [child]
        while todo:
            link = todo.pop()
            links.append(link)
            todo += [j.child for j in rover.urdf.joints if j.parent == link]
        out[q] = links
    return out


def _constraints(rover: RoverModel, index: dict[str, int]
                 ) -> list[tuple[tuple[str, float], ...]]:
    """The passive joints' equations: ((joint, factor), ...) whose generalized forces'
    weighted sum is zero (a free joint alone; a differential pair ``(a, 1), (b, ratio)``)."""
    diff, ratio = rover.differential, float(rover.differential_ratio)
    out: list[tuple[tuple[str, float], ...]] = []
    for p in rover.roles.passive_joints:
        if diff is not None and p in diff:
            if p == diff[0]:
                out.append(((diff[0], 1.0), (diff[1], ratio)))
            continue
        out.append(((p, 1.0),))
    missing = [p for c in out for p, _ in c if p not in index]
    if missing:
        raise ChainLoadError(f"passive joints {missing} are not on the wheels' chains")
    return out


@dataclass(frozen=True)
class _Rover:
    """What the balance needs of a rover, once."""

    rover: RoverModel
    kin: ChainKinematics
    index: dict[str, int]
    child: dict[str, int]
    wheel_links: list[str]
    subtrees: dict[str, list[str]]
    constraints: list[tuple[tuple[str, float], ...]]
    signs: FloatArray
    x_body: FloatArray
    total: float
    g: float


def _links_com(r: _Rover, R: FloatArray, pose: ChainPose
               ) -> dict[str, tuple[float, FloatArray]]:
    """Per link, (mass [kg], centre of mass in the world [m]) at the pose."""
    com: dict[str, tuple[float, FloatArray]] = {}
    for link, m in r.rover.link_masses.items():
        c = np.asarray(m.com, float)
        if link == r.rover.base_link:
            com[link] = (m.mass, R @ c)
        elif link in r.child:
            k = r.child[link]
            com[link] = (m.mass, pose.link_positions[k] + pose.link_rotations[k] @ c)
    return com


def _frames(r: _Rover, R: FloatArray, pose: ChainPose, travel: FloatArray,
            ground: FloatArray | None = None
            ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """(axles, normals, heads, laterals) (w, 3) of the wheels at the pose; ``ground``
    (w, 3) the ground's normals where known (NaN rows: the travel's rule)."""
    table = r.kin.table
    axles = np.stack([pose.joint_rotations[int(j)] @ table.axis[int(j)]
                      for j in table.wheels]) * r.signs[:, None]
    normals = np.empty_like(axles)
    for k in range(len(axles)):
        t = travel[k]
        if ground is not None and np.all(np.isfinite(ground[k])):
            nk = np.asarray(ground[k], float)       # tilted across the axle too
        else:
            nk = np.cross(t, axles[k]) if np.all(np.isfinite(t)) else R[:, 2]
        norm = float(np.linalg.norm(nk))
        nk = nk / norm if norm > 1e-9 else R[:, 2]
        normals[k] = nk if nk[2] >= 0.0 else -nk
    heads = np.cross(axles, normals)
    heads /= np.linalg.norm(heads, axis=1)[:, None]
    return axles, normals, heads, np.cross(normals, heads)


def _instant(r: _Rover, R: FloatArray, q: FloatArray, travel: FloatArray,
             out: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
             ground: FloatArray | None = None) -> None:
    """One instant's rows of the balance into ``out`` = (A, b, A_T, A_M)."""
    A, b, A_T, A_M = out
    table = r.kin.table
    w = table.n_wheels
    pose = r.kin.forward(np.zeros(3), R, q)
    com = _links_com(r, R, pose)
    G = sum((mass * c for mass, c in com.values()), np.zeros(3)) / r.total
    centres = pose.wheel_centres
    axles, normals, heads, lats = _frames(r, R, pose, travel, ground)
    ez = np.array([0.0, 0.0, 1.0])
    for row, d in enumerate((R[:, 0], R[:, 1], R[:, 2])):     # force along the body axes
        A[row, :w] = normals @ d
        A[row, w] = float(np.sum(lats @ d))
        A[row, w + 1] = float(np.sum((lats @ d) * r.x_body))
        A_T[row] = heads @ d
        b[row] = r.total * r.g * float(ez @ d)
    lever = centres - G                                          # moments about the com
    mL = np.cross(lever, lats)
    A[3:6, :w] = np.cross(lever, normals).T
    A[3:6, w] = mL.sum(axis=0)
    A[3:6, w + 1] = (mL * r.x_body[:, None]).sum(axis=0)
    A_T[3:6] = np.cross(lever, heads).T
    A_M[3:6] = -axles.T
    for row, cons in enumerate(r.constraints, start=6):          # the passive joints
        for joint, factor in cons:
            j = r.index[joint]
            axis = pose.joint_rotations[j] @ table.axis[j]
            pivot = pose.joint_positions[j]
            links = r.subtrees[joint]
            below = np.array([wl in links for wl in r.wheel_links])
            arm = centres - pivot
            tL = np.cross(arm, lats) @ axis
            A[row, :w] += factor * np.where(below, np.cross(arm, normals) @ axis, 0.0)
            A[row, w] += factor * float(np.sum(np.where(below, tL, 0.0)))
            A[row, w + 1] += factor * float(np.sum(np.where(below, tL * r.x_body, 0.0)))
            A_T[row] += factor * np.where(below, np.cross(arm, heads) @ axis, 0.0)
            A_M[row] += factor * np.where(below, -(axles @ axis), 0.0)
            weight = sum((mass * np.cross(c - pivot, -r.g * ez) for link, (mass, c)
                          in com.items() if link in links), np.zeros(3))
            b[row] -= factor * float(weight @ axis)


def contact_geometry(rover: RoverModel, R: FloatArray, q: FloatArray,
                     travel_dir: FloatArray, spin_signs: ArrayLike | None = None,
                     g: float = GRAVITY, ground_normals: FloatArray | None = None
                     ) -> ContactGeometry:
    """The balance's geometry (module docstring) at n instants.

    Parameters
    ----------
    rover : the rover (its joint table, link masses, passive joints and differential).
    R : (n, 3, 3) body attitude, base_link -> odom [-].
    q : (n, J) joint values in the joint table's order [rad or m].
    travel_dir : (n, w, 3) unit directions of the wheel centres' travel across their
        axles in the world (NaN: unknown; the body's normal is used).
    spin_signs : (w,) +1 where a positive wheel joint speed rolls the wheel forward, -1
        where backward (a mirrored axle; None: +1 for all).
    g : gravity [m/s^2].
    ground_normals : (n, w, 3) unit upward normals of the ground under the wheels in the
        world (:func:`ground_normals` from a terrain map), NaN or None where unknown.
        Where known the wheel's normal force is along it, tilted across the axle as the
        ground is, the drawbar pull along ``a x n``; elsewhere the normal is
        ``travel_dir x a``, in the wheel's plane (docs/soil.md: on ``random_rough`` the
        ground under a wheel tilts 6.4 deg RMS across its axle, and that normal
        under-predicts the front-rear load transfer by 10 %).
    """
    table = rover.joint_table()
    n, w = len(R), table.n_wheels
    if np.shape(q) != (n, table.n_joints) or np.shape(travel_dir) != (n, w, 3):
        raise ChainLoadError(f"q {np.shape(q)} and travel_dir {np.shape(travel_dir)} need "
                             f"({n}, {table.n_joints}) and ({n}, {w}, 3)")
    if ground_normals is not None and np.shape(ground_normals) != (n, w, 3):
        raise ChainLoadError(f"ground_normals has shape {np.shape(ground_normals)}, needs "
                             f"({n}, {w}, 3)")
    index = {nm: i for i, nm in enumerate(table.names)}
    r = _Rover(rover, ChainKinematics(table), index,
               {rover.urdf.joint(nm).child: i for i, nm in enumerate(table.names)},
               [rover.urdf.joint(table.names[int(j)]).child for j in table.wheels],
               _subtrees(rover), _constraints(rover, index),
               np.ones(w) if spin_signs is None else np.asarray(spin_signs, float).reshape(w),
               rover.positions[:, 0] - float(np.mean(rover.positions[:, 0])),
               float(sum(m.mass for m in rover.link_masses.values())), float(g))
    e = 6 + len(r.constraints)
    A, b = np.zeros((n, e, w + 2)), np.zeros((n, e))
    A_T, A_M = np.zeros((n, e, w)), np.zeros((n, e, w))
    for i in range(n):
        try:
            _instant(r, R[i], q[i], travel_dir[i], (A[i], b[i], A_T[i], A_M[i]),
                     None if ground_normals is None else ground_normals[i])
        except KinematicsError:
            A[i] = np.nan
    return ContactGeometry(A, b, A_T, A_M)


def ground_normals(rover: RoverModel, terrain: Heightfield, position: FloatArray,
                   R: FloatArray, q: FloatArray) -> FloatArray:
    """(n, w, 3) unit upward normals [-] of a terrain map under the wheels, world frame,
    at n instants: the wheel centres ``c`` from the chain's forward kinematics at the
    base_link positions ``position`` (n, 3) [m] (the map's frame: odom), attitudes ``R``
    (n, 3, 3) and joint values ``q`` (n, J) [rad or m]; the ground's plane at the foot
    point ``c - r n0`` (``n0`` the normal below ``c``, r the wheel radius), the
    simulator's rule (``sim_bridge.contact``).  NaN where the pose is unknown."""
    table = rover.joint_table()
    n, w = len(R), table.n_wheels
    if np.shape(position) != (n, 3) or np.shape(q) != (n, table.n_joints):
        raise ChainLoadError(f"position {np.shape(position)} and q {np.shape(q)} need "
                             f"({n}, 3) and ({n}, {table.n_joints})")
    kin, r = ChainKinematics(table), float(rover.wheel.r)
    centres = np.full((n, w, 3), np.nan)
    for i in range(n):
        if not (np.all(np.isfinite(position[i])) and np.all(np.isfinite(R[i]))
                and np.all(np.isfinite(q[i]))):
            continue
        try:
            centres[i] = kin.forward(position[i], R[i], q[i]).wheel_centres
        except KinematicsError:
            continue
    ok = np.all(np.isfinite(centres), axis=2)
    c = np.where(ok[:, :, None], centres, 0.0)
    _, n0 = terrain.height_normal(c[:, :, 0], c[:, :, 1])
    _, nrm = terrain.height_normal(c[:, :, 0] - r * n0[:, :, 0], c[:, :, 1] - r * n0[:, :, 1])
    return np.where(ok[:, :, None], nrm, np.nan)


@dataclass(frozen=True)
class ChainLoads:
    """Per-wheel normal forces of the 3D balance (module docstring) on a soil.

    Parameters
    ----------
    wheel, soil : the wheel and the soil whose drawbar pulls and resistance moments
        enter the balance.
    iterations : fixed-point rounds of the soil's forces [-].
    pull_balance : scale the drawbar pulls to balance the force along the body (the
        soil's pulls at the measured slips otherwise).
    measured_moments : the drive's measured wheel torques as the resistance moments
        (the soil's at the slips and loads otherwise).
    """

    wheel: WheelParams
    soil: SoilParams
    iterations: int = 4
    pull_balance: bool = False
    measured_moments: bool = False

    def with_soil(self, soil: SoilParams) -> ChainLoads:
        """The same loads on ``soil``."""
        return replace(self, soil=soil)

    def wheel_loads(self, geometry: ContactGeometry, slip: FloatArray,
                    torque: FloatArray | None = None) -> FloatArray:
        """(n, w) normal forces [N] at the (n, w) slips [-] (NaN: the soil's forces
        taken as 0 for that wheel; NaN loads where the geometry is).  ``torque``: the
        (n, w) measured wheel torques [N*m] as the resistance moments (NaN: the
        model's); with :attr:`pull_balance` the drawbar pulls are scaled to balance
        the force along the body."""
        A, b = geometry.A, geometry.b
        n, _, u = A.shape
        w = u - 2
        if np.shape(slip) != (n, w):
            raise ChainLoadError(f"slip has shape {np.shape(slip)}, needs ({n}, {w})")
        ok = np.all(np.isfinite(A), axis=(1, 2)) & np.all(np.isfinite(b), axis=1)
        s = np.clip(np.nan_to_num(np.asarray(slip, float)), -0.99, 0.99)[ok]
        known = np.isfinite(slip)[ok]
        meas = (np.full((int(ok.sum()), w), np.nan) if torque is None
                else np.asarray(torque, float)[ok])
        model = WheelSoilModel(self.wheel, self.soil)
        m = int(ok.sum())
        T = np.zeros((m, w))
        M = np.where(np.isfinite(meas), meas, 0.0)
        rows = slice(0, None) if self.pull_balance else slice(1, None)
        Ak, bk = A[ok][:, rows], b[ok][:, rows]
        ATk, AMk = geometry.A_T[ok][:, rows], geometry.A_M[ok][:, rows]
        N = np.full((n, w), np.nan)
        for it in range(self.iterations + 1):
            pull = np.einsum("new,nw->ne", ATk, T)
            rhs = bk - np.einsum("new,nw->ne", AMk, M)
            if self.pull_balance and it > 0:
                x = _solve(np.concatenate([Ak, pull[:, :, None]], axis=2), rhs)
            else:
                x = _solve(Ak, rhs - pull)
            N[ok] = np.maximum(x[:, :w], 0.0)
            if it == self.iterations:
                break
            st = model.solve_load(N[ok].ravel(), s.ravel())
            T = np.where(known, np.nan_to_num(st.F_DP.reshape(-1, w)), 0.0)
            M = np.where(np.isfinite(meas), meas,
                         np.where(known, np.nan_to_num(st.M_R.reshape(-1, w)), 0.0))
        return N


def _solve(A: FloatArray, b: FloatArray) -> FloatArray:
    """Least-squares solutions (n, u) of the (n, e, u) systems ``A x = b``."""
    return np.asarray(np.einsum("nue,ne->nu", np.linalg.pinv(A), b), float)


#: Median spread of the wheels' contact angles over which the ground is rough [rad]: the
#: planar model stands every wheel on one slope (``random_rough``: 7.4 deg, ``slope_12``
#: and ``flat``: 0.0 deg; docs/soil.md).
ROUGH_SPREAD = float(np.radians(2.0))


def contact_spread(travel_dir: FloatArray) -> FloatArray:
    """(n,) spread [rad] (largest minus smallest over the wheels) of the elevation of
    the wheels' travel directions (n, w, 3) in the world: 0 on one plane, the contact
    angles' differences under single wheels on rough ground (NaN: a wheel unknown)."""
    t = np.asarray(travel_dir, float)
    elevation = np.arcsin(np.clip(t[:, :, 2], -1.0, 1.0))
    return np.asarray(np.max(elevation, axis=1) - np.min(elevation, axis=1), float)


def rough_spread(travel_dir: FloatArray, moving: ArrayLike) -> float:
    """Median :func:`contact_spread` [rad] over the ``moving`` (n,) instants with every
    wheel known (0 when none): the ground is rough over :data:`ROUGH_SPREAD` (``bag
    soil`` and the live ``soil_estimator`` alike)."""
    spread = contact_spread(travel_dir)
    m = np.asarray(moving, bool) & np.isfinite(spread)
    return float(np.median(spread[m])) if np.any(m) else 0.0
