"""Soil identification of a drive: the fit and the loads it implies, solved in turn.

Each wheel's load comes from the planar quasi-static model (:mod:`slipctl.core.soil.loads`),
whose load transfer between the axles depends on the drawbar pulls, hence on the soil
being identified: on El-Dorado II up a 9 deg slope at front/rear slips 0.25/0.07 the
prior soil puts 75.2/118.0 N on a front/rear wheel where the true soil (phi + 12 %)
gives 72.5/121.3 N, a 4 % load error that biased phi by 9 %.  :func:`identify` fits
with the prior soil's loads, recomputes the loads with the fitted soil and refits,
until the loads move by less than ``load_tolerance`` (relative) or after
``max_rounds`` fits.  The prior of every round stays the rover's soil.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipctl.core.errors import DomainError
from slipctl.core.rover.params import SoilParams, WheelParams
from slipctl.core.soil.chain_loads import ChainLoads, ContactGeometry
from slipctl.core.soil.fit import FitSettings, SoilFit, fit_soil, map_soil
from slipctl.core.soil.loads import AxleLoads
from slipctl.core.soil.samples import TorqueSamples

FloatArray = NDArray[np.float64]


#: First-stage rounds before the fits with the 3D loads (:func:`identify`).
MAP_ROUNDS = 3


class DriveSampleError(DomainError):
    """Drive arrays of mismatched shapes."""


@dataclass(frozen=True)
class DriveSamples:
    """A drive's wheel samples before their loads (n instants, k wheels).

    Attributes
    ----------
    joints : the k wheel joints (columns)
    slope : (n,) uphill slope of the body [rad]
    slip : (n, k) slip ratios [-] (NaN: unknown)
    torque : (n, k) driving torques [N*m]
    kept : (n, k) whether the sample enters the fit (the slip rules' exclusions)
    distance : (n,) distance driven [m], or None
    side_slope : (n, k) the slope of each wheel's side [rad]
        (:func:`~slipctl.core.soil.loads.side_slopes`), or None (the body's)
    roll : (n,) body roll [rad] (left side up positive), or None (level across)
    geometry : the 3D balance's geometry at the n instants
        (:func:`~slipctl.core.soil.chain_loads.contact_geometry`), or None; needed by
        :class:`~slipctl.core.soil.chain_loads.ChainLoads`
    """

    joints: tuple[str, ...]
    slope: FloatArray
    slip: FloatArray
    torque: FloatArray
    kept: NDArray[np.bool_]
    distance: FloatArray | None = None
    side_slope: FloatArray | None = None
    roll: FloatArray | None = None
    geometry: ContactGeometry | None = None

    def __post_init__(self) -> None:
        n, k = len(self.slope), len(self.joints)
        for name in ("slip", "torque", "kept"):
            if np.shape(getattr(self, name)) != (n, k):
                raise DriveSampleError(f"{name} has shape {np.shape(getattr(self, name))}, "
                                       f"needs ({n}, {k}): {n} instants x {k} wheels")
        for name in ("distance", "roll"):
            v = getattr(self, name)
            if v is not None and len(v) != n:
                raise DriveSampleError(f"{name} has {len(v)} instants, needs {n}")
        if self.side_slope is not None and np.shape(self.side_slope) != (n, k):
            raise DriveSampleError(f"side_slope has shape {np.shape(self.side_slope)}, "
                                   f"needs ({n}, {k})")
        if self.geometry is not None and len(self.geometry) != n:
            raise DriveSampleError(f"geometry has {len(self.geometry)} instants, needs {n}")

    def rows(self, mask: ArrayLike) -> DriveSamples:
        """The instants ``mask`` selects."""
        m = np.asarray(mask)

        def pick(v: FloatArray | None) -> FloatArray | None:
            return None if v is None else v[m]

        return DriveSamples(self.joints, self.slope[m], self.slip[m], self.torque[m],
                            self.kept[m], pick(self.distance), pick(self.side_slope),
                            pick(self.roll),
                            None if self.geometry is None else self.geometry.rows(m))

    def with_torque(self, torque: FloatArray) -> DriveSamples:
        """The same drive with other torques [N*m] (n, k)."""
        return replace(self, torque=torque)

    def loads(self, loads: AxleLoads | ChainLoads) -> FloatArray:
        """(n, k) wheel loads [N] of ``loads`` at this drive's slopes, slips and roll
        (planar), or at its geometry and slips (3D)."""
        if isinstance(loads, ChainLoads):
            if self.geometry is None:
                raise DriveSampleError("the 3D loads need the drive's contact geometry "
                                       "(the joint angles and the attitude)")
            return loads.wheel_loads(self.geometry, self.slip,
                                     self.torque if loads.measured_moments else None)
        return loads.wheel_loads(self.joints, self.slope, self.slip, self.side_slope,
                                 self.roll)

    def samples(self, loads: FloatArray) -> TorqueSamples:
        """The kept samples with the (n, k) loads [N]."""
        r, c = np.nonzero(self.kept)
        return TorqueSamples(self.slip[r, c], loads[r, c], self.torque[r, c],
                             c.astype(np.int64), None,
                             None if self.distance is None else self.distance[r])


@dataclass(frozen=True)
class Identification:
    """The outcome of :func:`identify`.

    Attributes
    ----------
    fit : the last fit
    samples : its samples (loads of the soil of the fit before it)
    rounds : fits made [-]
    load_change : largest relative change of a mean wheel load in the last round [-]
    """

    fit: SoilFit
    samples: TorqueSamples
    rounds: int
    load_change: float


def identify(wheel: WheelParams, prior: SoilParams, loads: AxleLoads | ChainLoads,
             drive: DriveSamples,
             settings: FitSettings | None = None, max_rounds: int = 4,
             load_tolerance: float = 0.002, start: SoilParams | None = None
             ) -> Identification:
    """Fit the soil of ``drive`` with the loads of the fitted soil (module docstring).

    Parameters
    ----------
    wheel, prior : the rover's wheel and soil (the fit's prior and first loads).
    loads : the rover's load model: planar, or the 3D balance (the drive's geometry).
    drive : slopes [rad], slips [-] and torques [N*m] of the drive.
    settings : the fit's settings (None: the defaults).
    max_rounds : fits at most [-]; load_tolerance : relative load change that ends [-].
    start : the soil of the first loads (None: the prior); the fit's prior stays
        ``prior``.

    With the 3D loads and no ``start``, :data:`MAP_ROUNDS` rounds of the first stage's
    soil (:func:`~slipctl.core.soil.fit.map_soil`, identified or not) and its loads come
    before the fits: their load transfer depends on the soil's drawbar pulls more than a
    fit with the prior's loads can bear (on ``random_rough`` the prior soil's loads are
    9.7 % RMS off the simulator's, the true soil's 0.9 %, and the first fit misfits).
    """
    settings = settings or FitSettings()
    soil = prior if start is None else start
    W = drive.loads(loads.with_soil(soil))
    rounds_map = MAP_ROUNDS if isinstance(loads, ChainLoads) and start is None else 0
    for _ in range(rounds_map):
        guess = map_soil(wheel, prior, drive.samples(W), settings)
        if guess is None:
            break
        W = drive.loads(loads.with_soil(guess))
    change, rounds = float("inf"), 0
    while True:
        samples = drive.samples(W)
        fit = fit_soil(wheel, prior, samples, settings)
        rounds += 1
        if not fit.converged or not fit.identified() or rounds >= max_rounds:
            break
        W_new = drive.loads(loads.with_soil(fit.soil))
        change = _change(W, W_new, drive.kept)
        W = W_new
        if change < load_tolerance:
            samples = drive.samples(W)
            fit = fit_soil(wheel, prior, samples, settings)
            rounds += 1
            break
    return Identification(fit, samples, rounds, change)


def identify_drive(wheel: WheelParams, prior: SoilParams, planar: AxleLoads,
                   loads: AxleLoads | ChainLoads, drive: DriveSamples,
                   settings: FitSettings | None = None) -> Identification:
    """:func:`identify` of ``drive`` with ``loads`` (``bag soil`` and the live
    ``soil_estimator`` alike); with the 3D loads, started from the soil the ``planar``
    loads identify (when they identify one; the prior's otherwise)."""
    start = None
    if isinstance(loads, ChainLoads):
        first = identify(wheel, prior, planar, replace(drive, geometry=None), settings)
        if first.fit.converged and first.fit.identified():
            start = first.fit.soil
    return identify(wheel, prior, loads, drive, settings, start=start)


def _change(old: FloatArray, new: FloatArray, kept: NDArray[np.bool_]) -> float:
    """Largest relative change of a wheel's mean load over the kept samples."""
    worst = 0.0
    for j in range(old.shape[1]):
        m = kept[:, j] & np.isfinite(old[:, j]) & np.isfinite(new[:, j])
        if np.any(m):
            a, b = float(np.mean(old[m, j])), float(np.mean(new[m, j]))
            worst = max(worst, abs(b - a) / max(abs(a), 1e-9))
    return worst
