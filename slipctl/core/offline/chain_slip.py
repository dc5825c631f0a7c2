"""Per-wheel slip of a recording through the joint chain (Eq. 14-17), batch.

``bag slip``'s rule (:mod:`slipctl.core.offline.wheel_slip`) takes each wheel centre as a
point of the rigid body and the encoder speed as the wheel's spin.  On rough ground a
passive suspension joint that turns (a rocker) moves the wheel centres relative to the
body and turns the wheels with it: the encoder measures the spin relative to the
wheel's parent link, not about the axle in the world.  Here, per sample:

* **travel**: each wheel centre's velocity from the body twist and the joint rates
  (Eq. 14, :meth:`~slipctl.core.kinematics.general.ChainKinematics.contact_velocities`),
  in the wheel's contact frame (Eq. 16-17): the component along its heading lifted onto
  the contact plane, the normal from the chain's wheel centres (the triangle estimate);
* **spin**: the encoder speed plus the angular velocity of the wheel's parent link about
  the wheel's axle, ``a_w . (omega_0 + sum_j a_j qdot_j)`` over the joints between the
  base and the wheel (the body's rate and, on El-Dorado II, the rocker's: both about
  axes parallel to the axle);
* the slip by Eq. 3 (:func:`slipctl.core.terramechanics.slip.slip_ratio`) of the two.

Besides the contact-frame speed (Eq. 16-17, the contact normal estimated from the wheel
centres), :attr:`ChainTravel.v_travel` is the centre velocity's component across the
axle: in steady contact the centre moves parallel to the ground under its wheel, so this
is the speed along that ground whatever its slope, where the triangle's normal is the
chord's under the rover.  On ``random_rough`` against the simulator's true slips
(docs/soil.md) the slips' error is 0.0066 RMS with the contact-frame speed and 0.0021
with this one over the steady samples (0.011 over all: in a transient the centre also
moves along the normal).

No filter: the caller smooths its inputs (``bag slip``'s local line).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from slipctl.core.errors import DomainError
from slipctl.core.kinematics.general import ChainKinematics
from slipctl.core.kinematics.rotations import KinematicsError
from slipctl.core.terramechanics.slip import slip_ratio

FloatArray = NDArray[np.float64]


class ChainSlipError(DomainError, ValueError):
    """Inputs of mismatched shapes."""


@dataclass(frozen=True)
class ChainTravel:
    """Travel of the w wheels at n instants.

    Attributes
    ----------
    v_lon : (n, w) wheel-centre velocity along each wheel's heading in its contact
        plane [m/s] (NaN where the pose is degenerate or an input non-finite)
    v_travel : (n, w) the wheel-centre velocity's component across the wheel's axle
        [m/s], signed as ``v_lon``: the travel speed when the centre moves parallel to
        the ground under the wheel (steady contact), whatever the ground's slope there
    travel_dir : (n, w, 3) its direction in the world (unit; NaN where not moving):
        the ground's tangent under the wheel in steady contact
    axle : (n, w, 3) each wheel's axle in the world (the wheel joint's axis) [-]
    link_spin : (n, w) angular velocity of each wheel's parent link about the wheel's
        axle, signed as the wheel joint's axis [rad/s] (add it to the joint's encoder
        speed for the wheel's spin in the world)
    """

    v_lon: FloatArray
    link_spin: FloatArray
    v_travel: FloatArray
    travel_dir: FloatArray
    axle: FloatArray


def chain_travel(kin: ChainKinematics, R: FloatArray, v_body: FloatArray,
                 w_body: FloatArray, q: FloatArray, q_dot: FloatArray,
                 normals: str = "triangle") -> ChainTravel:
    """Eq. 14-17 at n instants (module docstring).

    Parameters
    ----------
    kin : the rover's chain kinematics.
    R : (n, 3, 3) body attitude, base_link -> odom [-].
    v_body, w_body : (n, 3) body twist in base_link [m/s], [rad/s].
    q, q_dot : (n, J) joint values [rad or m] and rates [rad/s or m/s] in the joint
        table's order (wheel spins ignored).
    """
    table = kin.table
    n, J, w = len(R), table.n_joints, table.n_wheels
    shapes = {"R": (np.shape(R), (n, 3, 3)), "v_body": (np.shape(v_body), (n, 3)),
              "w_body": (np.shape(w_body), (n, 3)), "q": (np.shape(q), (n, J)),
              "q_dot": (np.shape(q_dot), (n, J))}
    for name, (got, want) in shapes.items():
        if got != want:
            raise ChainSlipError(f"{name} has shape {got}, needs {want}")
    chains = [[j for j in table.chain(int(wj)) if j != int(wj)] for wj in table.wheels]
    v_lon = np.full((n, w), np.nan)
    spin = np.full((n, w), np.nan)
    v_travel = np.full((n, w), np.nan)
    travel_dir = np.full((n, w, 3), np.nan)
    axle = np.full((n, w, 3), np.nan)
    wheels = np.asarray(table.wheels)
    zero = np.zeros(3)
    for i in range(n):
        qd = np.array(q_dot[i], float)
        qd[np.asarray(table.wheels)] = 0.0
        try:
            v = kin.contact_velocities(R[i], q[i], v_body[i], w_body[i], qd, normals)
            pose = kin.forward(zero, R[i], q[i])
            vc = kin.centre_velocities(R[i], q[i], R[i] @ v_body[i], R[i] @ w_body[i], qd)
        except KinematicsError:
            continue
        axes = np.einsum("jab,jb->ja", pose.joint_rotations, table.axis)
        w0 = R[i] @ w_body[i]
        v_lon[i] = v[:, 0]
        a = axes[wheels]
        perp = vc - a * np.sum(a * vc, axis=1)[:, None]
        speed = np.linalg.norm(perp, axis=1)
        sign = np.where(v[:, 0] < 0.0, -1.0, 1.0)
        v_travel[i] = sign * speed
        axle[i] = a
        with np.errstate(invalid="ignore", divide="ignore"):
            travel_dir[i] = np.where(speed[:, None] > 1e-9, perp / speed[:, None], np.nan)
        for k, wj in enumerate(table.wheels):
            link = w0 + axes[chains[k]].T @ qd[chains[k]]
            spin[i, k] = float(axes[int(wj)] @ link)
    return ChainTravel(v_lon, spin, v_travel, travel_dir, axle)


def chain_slips(travel: ChainTravel, surface_speed: FloatArray, spin_signs: FloatArray,
                r_s: float) -> FloatArray:
    """(n, w) slips [-] through the joint chain (``bag soil`` and the live
    ``soil_estimator`` alike): :func:`chain_travel`'s travel speed across each axle
    (:attr:`ChainTravel.v_travel`) against the spin, the encoder's ``surface_speed``
    (n, w) [m/s] over the shearing radius ``r_s`` [m] plus ``spin_signs`` (w,) times the
    parent link's (:attr:`ChainTravel.link_spin`)."""
    spin = (np.asarray(surface_speed, float) / r_s
            + np.asarray(spin_signs, float)[None, :] * travel.link_spin)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.asarray(slip_ratio(travel.v_travel, spin, r_s), float)
