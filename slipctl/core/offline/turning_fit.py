"""Fit a skid-steer's effective track from a turning run (``slipctl rover calibrate``).

From the wheel speeds and the measured body motion of a run, at common sample times:

* the wheels' rigid-body twist: each wheel's rolling speed ``u_i = r_s spin_i omega_i``
  [m/s] fitted by least squares to Eq. 14 on flat ground, ``u_i = v_w - yaw_w * y_i``
  (``y_i`` the wheel's lateral offset [m]): ``v_w`` [m/s] and ``yaw_w`` [rad/s], what
  the wheels would drive a rigid rover at;
* the effective track: the measured yaw rate is ``yaw = yaw_w * track / B_eff``, so
  over the turning samples (``|yaw_w|`` and ``|yaw|`` at least ``min_yaw_rate``, the
  same way) the least-squares ``c = sum(yaw_w yaw) / sum(yaw_w^2)`` gives ``B_eff =
  track / c``.  Defined by the yaw rate, it holds the wheels' slip on the turn as well
  as their scrubbing: the inverse kinematics' yaw rate times ``B_eff / track`` turns
  the rover at the commanded rate, and the speed compensator (M3) holds the speed
  independently (``velocity_compensator.keep_curvature`` stays off on a rover without
  steering: docs/rovers.md, "Skid-steer turning"); calibrate from a run of the
  controller itself at the driving speed, so that the wheels' speeds of each point are
  the ones the table will ask for again;
* the forward speed factor ``eta = sum(v_w v) / sum(v_w^2)`` [-] over the same
  samples: the share of the wheels' speed the body keeps on the turn (1 - the mean
  slip), for the report;
* by curvature: the turning samples binned by the wheels' curvature ``|yaw_w / v_w|``
  [1/m] (what was commanded, not the measured curvature: binning on the measured yaw
  rate would pick, within one command, the samples that happened to turn more, and
  bias each bin's ``B_eff``) around the centres of :attr:`TurnFitSettings.curvatures`
  (geometric midpoints between them), those above ``in_place_curvature`` as turning in
  place; each bin with at least ``min_samples`` gets its own ``B_eff`` and ``eta``:
  the rover file's ``effective_track_by_curvature`` (:class:`~slipctl.core.kinematics.
  skid_turning.TurningTracks`), keyed by the bin's median *measured* curvature
  ``|yaw / v|`` (the path the controller is asked for); a bin whose key does not rise
  above the one before is left out with a note;
* with sample times ``t``: a sample counts only once the wheels' twist has held (within
  5 % + 0.005 m/s or rad/s) for :attr:`TurnFitSettings.settle` seconds, so the body's
  lag after each change of command does not enter the fit.

The residuals are the RMS of ``yaw - c yaw_w`` [rad/s] and of ``v - eta v_w`` [m/s],
per fit, and the RMS yaw residual of the table (each sample's ``B_eff`` at its
measured curvature).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from slipctl.core.errors import DomainError
from slipctl.core.kinematics.skid_turning import STANDSTILL, TurningTracks, curvature_of

FloatArray = NDArray[np.float64]


class TurnFitError(DomainError):
    """A run cannot give an effective track (no turning, bad arrays)."""


@dataclass(frozen=True)
class TurnFitSettings:
    """What counts as turning, and the curvature bins.

    Attributes
    ----------
    min_yaw_rate : a sample turns when both the wheels' and the measured |yaw rate|
        reach it [rad/s].
    min_samples : fewest turning samples for a fit, and per curvature bin [-].
    curvatures : bin centres [1/m], increasing.
    in_place_curvature : the wheels' curvature above which a sample turns in place [1/m].
    settle : with sample times, how long the wheels' twist must have held [s].
    """

    min_yaw_rate: float = 0.01
    min_samples: int = 50
    curvatures: tuple[float, ...] = (0.0625, 0.125, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 4.0)
    in_place_curvature: float = 8.0
    settle: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.min_yaw_rate) and self.min_yaw_rate > 0.0):
            raise TurnFitError(f"min_yaw_rate = {self.min_yaw_rate!r} must be > 0 rad/s")
        if self.min_samples < 2:
            raise TurnFitError(f"min_samples = {self.min_samples!r} must be at least 2")
        c = self.curvatures
        if not c or any(not 0.0 < k < math.inf for k in c) or any(
                b <= a for a, b in itertools.pairwise(c)):
            raise TurnFitError(f"curvature bins {list(c)} must be increasing, finite, > 0")
        if not (math.isfinite(self.settle) and self.settle >= 0.0):
            raise TurnFitError(f"settle = {self.settle!r} must be >= 0 s")
        if not c[-1] < self.in_place_curvature < math.inf:
            raise TurnFitError(f"in_place_curvature = {self.in_place_curvature!r} must be "
                               f"finite and above the last bin ({c[-1]:g} 1/m)")


@dataclass(frozen=True)
class TrackFit:
    """One effective-track fit over a set of turning samples.

    Attributes
    ----------
    curvature : median measured curvature |yaw / v| [1/m] (inf: in place).
    effective_track : B_eff [m].
    speed_factor : eta, body speed over the wheels' rigid-body speed [-] (nan in place).
    yaw_ratio : ``track / B_eff``: the measured yaw rate over the wheels' [-].
    yaw_rms : RMS of the yaw-rate residual [rad/s].
    speed_rms : RMS of the speed residual [m/s] (nan in place).
    samples : number of samples.
    """

    curvature: float
    effective_track: float
    speed_factor: float
    yaw_ratio: float
    yaw_rms: float
    speed_rms: float
    samples: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (inf and nan as None)."""
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class TurnFit:
    """The calibration of a run (module docstring).

    Attributes
    ----------
    track : geometric track ``max y - min y`` [m].
    overall : one effective track over every turning sample.
    bins : per curvature bin (increasing curvature, in place last).
    table : the bins as a table (None: fewer than two bins).
    table_yaw_rms : RMS yaw residual with the table [rad/s] (nan: no table).
    turning_samples, samples : turning samples, all samples.
    """

    track: float
    overall: TrackFit
    bins: tuple[TrackFit, ...]
    table: TurningTracks | None
    table_yaw_rms: float
    turning_samples: int
    samples: int
    notes: tuple[str, ...] = field(default_factory=tuple)

    def rover_file_keys(self) -> dict[str, Any]:
        """The rover file's keys: ``effective_track_by_curvature`` when the bins make a
        table, else ``effective_track``."""
        if self.table is not None:
            return {"effective_track_by_curvature": self.table.to_mapping()}
        return {"effective_track": round(self.overall.effective_track, 4)}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"track": self.track, "overall": self.overall.to_dict(),
                "bins": [b.to_dict() for b in self.bins],
                "table_yaw_rms": (None if not math.isfinite(self.table_yaw_rms)
                                  else self.table_yaw_rms),
                "turning_samples": self.turning_samples, "samples": self.samples,
                "rover_file": {k: ({str(kk): vv for kk, vv in v.items()}
                                   if isinstance(v, dict) else v)
                               for k, v in self.rover_file_keys().items()},
                "notes": list(self.notes)}


def wheel_twist(omega: FloatArray, lateral: FloatArray, spin: FloatArray,
                r_s: float) -> tuple[FloatArray, FloatArray]:
    """The rigid-body ``(v_w [m/s], yaw_w [rad/s])`` per sample of the wheel speeds
    ``omega`` (n, k) [rad/s] (module docstring): the least-squares Eq. 14 on flat
    ground over wheels at lateral offsets ``lateral`` (k,) [m]."""
    u = r_s * np.asarray(omega, float) * np.asarray(spin, float)[None, :]
    y = np.asarray(lateral, float)
    dy = y - y.mean()
    yaw_w = -(u - u.mean(axis=1, keepdims=True)) @ dy / float(dy @ dy)
    v_w = u.mean(axis=1) + yaw_w * y.mean()
    return v_w, yaw_w


def steady(t: FloatArray, v_w: FloatArray, yaw_w: FloatArray, settle: float
           ) -> NDArray[np.bool_]:
    """Per sample at times ``t`` (n,) [s]: whether the wheels' twist ``(v_w [m/s],
    yaw_w [rad/s])`` has stayed within 5 % + 0.005 of its value for the ``settle`` [s]
    before it (the first ``settle`` seconds never)."""
    t = np.asarray(t, float)
    out = np.zeros(t.size, dtype=bool)
    # from the last sample at or before t - settle: held since before then
    start = np.maximum(np.searchsorted(t, t - settle, side="right") - 1, 0)
    for i in np.flatnonzero(t - t[0] >= settle):
        ok = True
        for x in (v_w, yaw_w):
            seg = x[start[i]:i + 1]
            ok = ok and float(np.max(np.abs(seg - x[i]))) <= 0.05 * abs(x[i]) + 0.005
        out[i] = ok
    return out


Groups = list[tuple[str, NDArray[np.intp]]]


def _curvature_bins(kappa_w: FloatArray, in_place: NDArray[np.bool_],
                    centres: tuple[float, ...]) -> Groups:
    """The samples by the wheels' curvature ``kappa_w`` [1/m] around ``centres``
    (geometric midpoints between them), the in-place ones last."""
    c = np.asarray(centres, float)
    which = np.where(in_place, len(c), np.searchsorted(np.sqrt(c[1:] * c[:-1]), kappa_w))
    return [("in place" if b == len(c) else f"near {c[b]:g} 1/m", np.flatnonzero(which == b))
            for b in range(len(c) + 1) if np.any(which == b)]


def _held_groups(index: NDArray[np.intp], kappa_w: FloatArray,
                 in_place: NDArray[np.bool_]) -> Groups:
    """The samples of a timed run by held command: a run of consecutive samples
    (``index`` into the run, all steady) is one command; commands whose wheels'
    curvature ``kappa_w`` [1/m] agrees within 5 % are one group; by increasing
    curvature, in place last."""
    breaks = np.flatnonzero(np.diff(index) != 1) + 1
    runs = np.split(np.arange(index.size), breaks)
    merged: list[tuple[float, list[NDArray[np.intp]]]] = []
    for r in runs:
        k = math.inf if bool(np.all(in_place[r])) else float(np.median(kappa_w[r]))
        for i, (k0, parts) in enumerate(merged):
            if k == k0 or (math.isfinite(k) and math.isfinite(k0)
                           and abs(k - k0) <= 0.05 * k0):
                parts.append(r)
                merged[i] = (k0, parts)
                break
        else:
            merged.append((k, [r]))
    merged.sort(key=lambda m: m[0])
    return [("in place" if not math.isfinite(k) else f"{k:.3g} 1/m",
             np.concatenate(parts)) for k, parts in merged]


def _fit(kappa: float, v_w: FloatArray, yaw_w: FloatArray, v: FloatArray,
         yaw: FloatArray, track: float, in_place: bool) -> TrackFit:
    c = float(yaw_w @ yaw / (yaw_w @ yaw_w))
    model = c * yaw_w
    yaw_rms = float(np.sqrt(np.mean((yaw - model) ** 2)))
    if in_place or float(v_w @ v_w) <= 0.0:
        eta, v_rms = math.nan, math.nan
    else:
        eta = float(v_w @ v / (v_w @ v_w))
        v_rms = float(np.sqrt(np.mean((v - eta * v_w) ** 2)))
    b_eff = track / c if c > 0.0 else math.inf
    return TrackFit(kappa, b_eff, eta, c, yaw_rms, v_rms, int(v.size))


def fit_turning(omega: FloatArray, v: FloatArray, yaw: FloatArray, lateral: FloatArray,
                spin: FloatArray, r_s: float,
                settings: TurnFitSettings | None = None, t: FloatArray | None = None
                ) -> TurnFit:
    """Fit the effective track of a steering-less rover (module docstring).

    Parameters
    ----------
    omega : (n, k) wheel joint speeds [rad/s] at the motion's sample times.
    v, yaw : (n,) measured body forward speed [m/s] and yaw rate [rad/s].
    lateral : (k,) wheel lateral offsets y_i [m] (base frame, +y left).
    spin : (k,) each wheel's spin sign (+1: a positive joint speed rolls it forward).
    r_s : shearing radius [m] (the one the inverse kinematics divides by).
    settings : what counts as turning, the bins (None: the defaults).
    t : (n,) sample times [s], increasing (None: every sample steady).

    Raises
    ------
    TurnFitError : bad shapes, no track, or fewer than ``min_samples`` turning samples.
    """
    omega = np.asarray(omega, float)
    v, yaw = np.asarray(v, float).ravel(), np.asarray(yaw, float).ravel()
    lateral, spin = np.asarray(lateral, float), np.asarray(spin, float)
    n = v.size
    if omega.ndim != 2 or omega.shape != (n, lateral.size) or yaw.size != n \
            or spin.size != lateral.size:
        raise TurnFitError(f"wheel speeds {omega.shape}, speeds ({n},), yaw rates "
                           f"({yaw.size},), {lateral.size} lateral offsets and {spin.size} "
                           "spin signs do not match")
    track = float(lateral.max() - lateral.min()) if lateral.size else 0.0
    if not track > 0.0:
        raise TurnFitError("the wheels have no lateral offset (track 0 m): nothing "
                           "turns a rover by its wheel speeds")
    if not (math.isfinite(r_s) and r_s > 0.0):
        raise TurnFitError(f"shearing radius {r_s!r} must be > 0 m")
    v_w, yaw_w = wheel_twist(np.nan_to_num(omega, nan=0.0), lateral, spin, r_s)
    finite = np.isfinite(v) & np.isfinite(yaw) & np.all(np.isfinite(omega), axis=1)
    s = settings or TurnFitSettings()
    if t is not None:
        finite &= steady(np.asarray(t, float).ravel(), v_w, yaw_w, s.settle)
    with np.errstate(invalid="ignore"):
        kappa_all = np.asarray(curvature_of(np.nan_to_num(v), np.nan_to_num(yaw)), float)
        # in place: the wheels' own curvature (what the command was), not the body's (a
        # skid-steer turning on the spot may drift)
        kappa_w = np.asarray(curvature_of(v_w, yaw_w), float)
        spot = kappa_w >= s.in_place_curvature
        # moving: the wheels roll the way the body goes (their curvature is defined)
        rolling = (v * v_w > 0.0) & (np.abs(v_w) >= STANDSTILL)
        turning = (finite & (np.abs(yaw_w) >= s.min_yaw_rate)
                   & (np.abs(yaw) >= s.min_yaw_rate) & (np.sign(yaw_w) == np.sign(yaw))
                   & (spot | rolling))
    count = int(np.count_nonzero(turning))
    if count < s.min_samples:
        peak = float(np.nanmax(np.abs(yaw_w[finite]))) if np.any(finite) else 0.0
        raise TurnFitError(f"no turning: {count} samples turn (wheels' and measured "
                           f"|yaw rate| >= {s.min_yaw_rate:g} rad/s, the same way) of "
                           f"{n}, {s.min_samples} needed; the wheels' largest yaw rate "
                           f"is {peak:.3g} rad/s: record a run that turns")
    vt, yt, vwt, ywt = v[turning], yaw[turning], v_w[turning], yaw_w[turning]
    kappa = kappa_all[turning]
    in_place = spot[turning]
    overall = _fit(float(np.median(kappa)), vwt, ywt, vt, yt, track, bool(np.all(in_place)))
    kw_t = kappa_w[turning]
    groups = (_held_groups(np.flatnonzero(turning), kw_t, in_place) if t is not None
              else _curvature_bins(kw_t, in_place, s.curvatures))
    bins: list[TrackFit] = []
    notes: list[str] = []
    for label, sel in groups:
        if sel.size < s.min_samples:
            notes.append(f"{sel.size} samples at wheels' curvature {label}: fewer than "
                         f"{s.min_samples}, not fitted")
            continue
        spot_bin = bool(np.all(in_place[sel]))
        k_med = math.inf if spot_bin else float(np.median(kappa[sel]))
        if bins and math.isfinite(k_med) and not k_med > bins[-1].curvature:
            notes.append(f"wheels' curvature {label}: measured {k_med:.3g} 1/m, not above "
                         f"the one before ({bins[-1].curvature:.3g}): not fitted")
            continue
        bins.append(_fit(k_med, vwt[sel], ywt[sel], vt[sel], yt[sel], track, spot_bin))
    usable = [f for f in bins if math.isfinite(f.effective_track) and f.effective_track > 0]
    table: TurningTracks | None = None
    table_rms = math.nan
    if len(usable) >= 2:
        moving = [f for f in usable if math.isfinite(f.curvature)]
        on_spot = [f for f in usable if not math.isfinite(f.curvature)]
        table = TurningTracks(tuple(round(f.curvature, 4) for f in moving),
                              tuple(round(f.effective_track, 4) for f in moving),
                              round(on_spot[0].effective_track, 4) if on_spot else None)
        b_k = np.asarray(table.track_at(np.where(in_place, math.inf, kappa)), float)
        model = ywt * track / b_k
        table_rms = float(np.sqrt(np.mean((yt - model) ** 2)))
    return TurnFit(track, overall, tuple(bins), table, table_rms, count, n, tuple(notes))
