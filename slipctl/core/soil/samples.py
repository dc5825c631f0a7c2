"""The samples a soil fit uses: screening, binning and the excitation they carry.

A sample is one wheel at one instant: slip ratio s [-] (Eq. 3), vertical load W [N],
driving torque T [N*m] (the motor torque resisting M_R, Eq. 2), optionally the rim
sinkage z [m].  :func:`screen` drops what the model cannot use and counts why
(non-finite values, saturated torques, loads <= 0, slips outside [-1, 1]);
:func:`bin_samples` averages the kept samples in cells of slip x load per wheel, so that a
long stretch at one operating point weighs as one measurement, not as thousands of
correlated ones (the covariance of the fit then means something);
:func:`excitation` measures what the data can tell apart: how many distinct slips, how
far the slips spread and how far the load (hence the normal stress) varies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipctl.core.errors import DomainError

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


class SoilSampleError(DomainError):
    """Samples of different lengths or bad binning settings."""


@dataclass(frozen=True)
class TorqueSamples:
    """Per-sample wheel data (1-D arrays of one length).

    Attributes
    ----------
    slip : slip ratio [-]
    load : vertical (terrain-normal) wheel load W [N]
    torque : driving torque [N*m], positive when it drives the wheel forwards
    wheel : wheel index [-] (0 when unknown)
    sinkage : rim sinkage [m], or None (not measured)
    distance : distance driven at the sample [m], or None
    """

    slip: FloatArray
    load: FloatArray
    torque: FloatArray
    wheel: IntArray = field(default_factory=lambda: np.zeros(0, np.int64))
    sinkage: FloatArray | None = None
    distance: FloatArray | None = None

    def __post_init__(self) -> None:
        n = len(np.asarray(self.slip))
        for name in ("slip", "load", "torque"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), float).ravel())
        wheel = np.asarray(self.wheel, np.int64).ravel()
        object.__setattr__(self, "wheel", wheel if wheel.size else np.zeros(n, np.int64))
        for name in ("sinkage", "distance"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, np.asarray(v, float).ravel())
        for name in ("load", "torque", "wheel", "sinkage", "distance"):
            v = getattr(self, name)
            if v is not None and len(v) != n:
                raise SoilSampleError(f"{name} has {len(v)} samples, slip has {n}")

    def __len__(self) -> int:
        return int(self.slip.size)

    def take(self, mask: ArrayLike) -> TorqueSamples:
        """The samples where ``mask`` (boolean or index array) selects."""
        m = np.asarray(mask)
        return TorqueSamples(self.slip[m], self.load[m], self.torque[m], self.wheel[m],
                             None if self.sinkage is None else self.sinkage[m],
                             None if self.distance is None else self.distance[m])

    @staticmethod
    def concatenate(parts: list[TorqueSamples]) -> TorqueSamples:
        """One sample set of several (sinkage / distance kept only if every part has it)."""
        if not parts:
            return TorqueSamples(np.zeros(0), np.zeros(0), np.zeros(0))

        def cat(name: str) -> FloatArray | None:
            vals = [getattr(p, name) for p in parts]
            return None if any(v is None for v in vals) else np.concatenate(vals)

        return TorqueSamples(np.concatenate([p.slip for p in parts]),
                             np.concatenate([p.load for p in parts]),
                             np.concatenate([p.torque for p in parts]),
                             np.concatenate([p.wheel for p in parts]),
                             cat("sinkage"), cat("distance"))


def screen(samples: TorqueSamples, saturation_torque: float | None = None,
           saturation_fraction: float = 0.98) -> tuple[TorqueSamples, dict[str, int]]:
    """The usable samples and the count of each reason a sample was ignored.

    Parameters
    ----------
    saturation_torque : the motor's torque limit [N*m]; a torque at or above
        ``saturation_fraction`` of it is saturated (the motor, not the soil, set it).
        None: no limit known.

    Reasons (each sample counted once, first reason wins): ``non-finite``,
    ``saturated``, ``no load`` (W <= 0: the wheel is off the ground), ``slip out of
    range`` (outside [-1, 1]).
    """
    s, w, t = samples.slip, samples.load, samples.torque
    finite = np.isfinite(s) & np.isfinite(w) & np.isfinite(t)
    if samples.sinkage is not None:
        finite &= np.isfinite(samples.sinkage)
    with np.errstate(invalid="ignore"):
        sat = (np.zeros(len(samples), bool) if saturation_torque is None
               else np.abs(t) >= saturation_fraction * saturation_torque)
        unloaded = w <= 0.0
        out = np.abs(s) > 1.0
    reasons: dict[str, int] = {}
    bad = np.zeros(len(samples), bool)
    for reason, mask in (("non-finite", ~finite), ("saturated", sat), ("no load", unloaded),
                         ("slip out of range", out)):
        new = mask & ~bad
        if np.any(new):
            reasons[reason] = int(np.count_nonzero(new))
        bad |= mask
    return samples.take(~bad), reasons


@dataclass(frozen=True)
class Binned:
    """Cell means of the samples (one row per occupied wheel x slip x load cell)."""

    slip: FloatArray
    load: FloatArray
    torque: FloatArray
    sinkage: FloatArray | None
    count: IntArray


def bin_samples(samples: TorqueSamples, slip_width: float, load_width: float) -> Binned:
    """Means per cell of ``slip_width`` [-] by ``load_width`` [N] for each wheel."""
    if not (slip_width > 0.0 and load_width > 0.0):
        raise SoilSampleError(f"bin widths must be > 0, got slip {slip_width!r}, "
                              f"load {load_width!r} N")
    if len(samples) == 0:
        z = np.zeros(0)
        return Binned(z, z, z, None if samples.sinkage is None else z, np.zeros(0, np.int64))
    keys = np.stack([samples.wheel, np.floor(samples.slip / slip_width).astype(np.int64),
                     np.floor(samples.load / load_width).astype(np.int64)], axis=1)
    _, inv, count = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    inv = inv.ravel()

    def mean(v: FloatArray) -> FloatArray:
        return np.asarray(np.bincount(inv, weights=v) / count, float)

    return Binned(mean(samples.slip), mean(samples.load), mean(samples.torque),
                  None if samples.sinkage is None else mean(samples.sinkage),
                  count.astype(np.int64))


@dataclass(frozen=True)
class Excitation:
    """What the samples can tell apart.

    Attributes
    ----------
    distinct_slips : slip cells (of the binning width) holding at least the minimum
        share of the samples [-]
    slip_spread : 5-95 % range of the slip [-]
    load_spread : 5-95 % range of the load over its median [-]
    samples : samples [-]
    """

    distinct_slips: int
    slip_spread: float
    load_spread: float
    samples: int


def excitation(samples: TorqueSamples, slip_width: float, min_share: float = 0.02
               ) -> Excitation:
    """The :class:`Excitation` of ``samples``: a slip cell counts as distinct when it holds
    at least ``min_share`` of the samples (a transient passing through does not)."""
    n = len(samples)
    if n == 0:
        return Excitation(0, 0.0, 0.0, 0)
    _, count = np.unique(np.floor(samples.slip / slip_width).astype(np.int64),
                             return_counts=True)
    distinct = int(np.count_nonzero(count >= max(min_share * n, 1.0)))
    p05, p95 = np.percentile(samples.slip, [5.0, 95.0])
    l05, l50, l95 = np.percentile(samples.load, [5.0, 50.0, 95.0])
    spread = float((l95 - l05) / l50) if l50 > 0.0 else 0.0
    return Excitation(distinct, float(p95 - p05), spread if math.isfinite(spread) else 0.0, n)
