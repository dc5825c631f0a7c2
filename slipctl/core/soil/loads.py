"""Each wheel's vertical load over a run, from the planar quasi-static model (Sec. III,
Eq. 7-10) at the measured pitch and slips.

The approximation (docs/soil.md): at each sample the rover stands on a uniform slope
equal to its measured body pitch (:meth:`PlanarPose.uniform_slope`), with each planar
wheel (an axle pair, :func:`~slipctl.core.quasistatic.from_rover.planar_from_rover`) at
the mean slip of its two wheels; the equilibrium's pair normal force is split equally
between the left and the right wheel (roll is not modelled: on ground that is level
across the track the rockers' differential shares an axle's load equally).  The pitch
sets the normal component of the weight and, with the drawbar pulls and the centre of
mass height, the load transfer between the axles; wheel accelerations and the
contact angles of rough ground under single wheels are not in it.  The equilibrium's
drawbar pulls are the model's soil's: the loads depend on the soil through that
transfer (:meth:`AxleLoads.with_soil`; :mod:`slipctl.core.soil.identify` solves the fit
and the loads in turn).

On rough ground (given the suspension's joint angles and the body roll, as ``bag soil``
gives them) two measured refinements: each side stands on the slope of its own wheels'
line, the body pitch turned by that side's suspension joints (:func:`side_slopes`: a
rocker turned up at the front climbs), and the roll moves load across the track, each
side's share times ``1 -+ roll_gain * sin(roll)`` (left: minus), ``roll_gain = 2 h /
track`` with ``h`` the centre of mass above the contact line (the moment balance of the
weight's lateral component about the downhill wheels).  On ``random_rough`` against the
simulator's true normal forces (the instants with the rockers slower than 0.01 rad/s)
the load error is 3.2 % RMS with the body pitch alone, 2.1 % with both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from slipctl.core.errors import DomainError
from slipctl.core.quasistatic.model import QuasiStaticModel
from slipctl.core.quasistatic.planar import ANGLE_MAX, PlanarPose
from slipctl.core.rover.params import SoilParams
from slipctl.core.rover.rover_file import RoverModel

FloatArray = NDArray[np.float64]

#: Pitch cells of the batched load solve [rad] (0.1 deg: the loads change by < 0.2 %).
PITCH_CELL = math.radians(0.1)


class WheelLoadError(DomainError):
    """The wheels of the data do not match the planar model's axles."""


def slope_of(R: FloatArray) -> FloatArray:
    """Uphill slope of the body's forward axis [rad] from (n, 3, 3) body-to-world rotations
    (nose up positive: the planar model's convention, opposite to ROS's pitch sign)."""
    fwd = R[:, :, 0]
    return np.asarray(np.arctan2(fwd[:, 2], np.hypot(fwd[:, 0], fwd[:, 1])), float)


@dataclass(frozen=True)
class AxleLoads:
    """Per-wheel loads of a rover from its planar model.

    Parameters
    ----------
    model : the planar quasi-static model (wheel, soil, masses).
    axles : per planar wheel, front first, the (left, right) wheel joint names.
    wheels_per_axle : physical wheels one planar wheel stands for (2).
    slip_cell : axle slips within this [-] share one equilibrium (0: each its own; the
        live estimate's 0.002 cuts its cost by the repeats of a steady drive).
    roll_gain : relative load moved to the downhill side per unit sin(roll) [-]
        (module docstring; 0: none).
    """

    model: QuasiStaticModel
    axles: tuple[tuple[str, str], ...]
    wheels_per_axle: int = 2
    slip_cell: float = 0.0
    roll_gain: float = 0.0

    def with_soil(self, soil: SoilParams) -> AxleLoads:
        """The same loads with the equilibrium's drawbar pulls on ``soil``."""
        return replace(self, model=QuasiStaticModel(replace(self.model.rover, soil=soil),
                                                    self.model.n_quad))

    def wheel_loads(self, joints: tuple[str, ...], slope: FloatArray, slip: FloatArray,
                    side_slope: FloatArray | None = None, roll: FloatArray | None = None
                    ) -> FloatArray:
        """Vertical load [N] of each wheel, shape (n, k), NaN where not computed.

        Parameters
        ----------
        joints : the k wheel joints, in the column order of ``slip``.
        slope : (n,) uphill slope of the body [rad].
        slip : (n, k) slip ratios [-] (NaN: unknown; the axle partner's is used).
        side_slope : (n, k) the slope of each wheel's side [rad] (:func:`side_slopes`;
            None: the body's for both sides).
        roll : (n,) body roll [rad], left side up positive (None: level across).
        """
        col = {j: i for i, j in enumerate(joints)}
        missing = [j for ax in self.axles for j in ax if j not in col]
        if missing:
            raise WheelLoadError(f"the planar model's wheel joints {missing} are not among "
                                 f"the data's {list(joints)}")
        n = len(slope)
        pair = np.empty((n, len(self.axles)))
        for a, (left, right) in enumerate(self.axles):
            both = np.stack([slip[:, col[left]], slip[:, col[right]]], axis=1)
            n_ok = np.sum(np.isfinite(both), axis=1)
            total = np.nansum(both, axis=1)
            pair[:, a] = np.where(n_ok > 0, total / np.maximum(n_ok, 1), np.nan)
        loads = np.full((n, len(joints)), np.nan)
        if side_slope is None:
            F_left = F_right = self._forces(np.asarray(slope, float), pair)
        else:
            F_left = self._forces(side_slope[:, col[self.axles[0][0]]], pair)
            F_right = self._forces(side_slope[:, col[self.axles[0][1]]], pair)
        shift = (np.zeros(n) if roll is None or self.roll_gain == 0.0
                 else self.roll_gain * np.sin(np.asarray(roll, float)))
        for a, (left, right) in enumerate(self.axles):
            loads[:, col[left]] = (np.maximum(F_left[:, a], 0.0) / self.wheels_per_axle
                                   * np.maximum(1.0 - shift, 0.0))
            loads[:, col[right]] = (np.maximum(F_right[:, a], 0.0) / self.wheels_per_axle
                                    * np.maximum(1.0 + shift, 0.0))
        return loads

    def _forces(self, slope: FloatArray, pair: FloatArray) -> FloatArray:
        """(n, axles) equilibrium pair normal forces [N] at ``slope`` [rad] and the axle
        slips ``pair`` [-] (NaN where either is unknown)."""
        n = len(slope)
        ok = np.isfinite(slope) & np.all(np.isfinite(pair), axis=1)
        cells = np.round(np.clip(np.nan_to_num(slope), -ANGLE_MAX, ANGLE_MAX)
                         / PITCH_CELL).astype(np.int64)
        F = np.full((n, len(self.axles)), np.nan)
        for cell in np.unique(cells[ok]):
            rows = np.flatnonzero(ok & (cells == cell))
            pose = PlanarPose.uniform_slope(float(cell) * PITCH_CELL, len(self.axles))
            s = np.clip(pair[rows], -0.99, 0.99)
            if self.slip_cell > 0.0:
                s, back = np.unique(np.round(s / self.slip_cell) * self.slip_cell, axis=0,
                                    return_inverse=True)
                f_n, _ = self.model.solve_loads(pose, s)
                F[rows] = np.asarray(f_n)[back.ravel()]
            else:
                f_n, _ = self.model.solve_loads(pose, s)
                F[rows] = f_n
        return F


def suspension_pitch(rover: RoverModel, joints: tuple[str, ...]
                     ) -> tuple[tuple[str, ...], FloatArray]:
    """(the rover's passive joints, (k, m) coefficients [-]): the change of each of the k
    wheels' side slope (nose up positive) per radian of each passive joint on its chain,
    minus the joint's axis along the base ``y`` (a turn about +y lowers the front)."""
    passive = tuple(rover.roles.passive_joints)
    chains = {w.joint: w.chain for w in rover.roles.wheels}
    C = np.zeros((len(joints), len(passive)))
    for i, j in enumerate(joints):
        for m, q in enumerate(passive):
            if q in chains.get(j, ()):
                axis = rover.urdf.axis_in(rover.base_link, rover.urdf.joint(q))
                C[i, m] = -float(axis[1])
    return passive, C


def side_slopes(slope: FloatArray, q: FloatArray, coefficients: FloatArray) -> FloatArray:
    """(n, k) each wheel's side slope [rad]: the body's ``slope`` (n,) turned by the
    passive joint angles ``q`` (n, m) [rad] through :func:`suspension_pitch`'s (k, m)
    coefficients."""
    return np.asarray(slope, float)[:, None] + np.asarray(q, float) @ coefficients.T
