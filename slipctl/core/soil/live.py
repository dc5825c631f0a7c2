"""The live soil estimate and each wheel's traction reserve (issue 30 item 2's logic).

:class:`LiveSoilEstimator` holds the instants of the last ``window`` seconds (one body
slope, and per wheel a slip, a torque and whether the slip rules kept it) and, when
asked, identifies the soil of the window by :func:`slipctl.core.soil.identify.identify`
(the same fit as ``bag soil``): the estimate is "identified" with the fitted soil, or
"not identifiable yet" with the prior's and the reason, never a value the data cannot
fix.  :func:`traction_reserve` is each wheel's drawbar-pull margin at its slip and
load on a soil: ``1 - F_DP(s, W) / max_s F_DP(s, W)`` [-] (0: the wheel pulls all the
soil gives; slipping more gains nothing: how close it is to immobilisation), 0 past the
peak and where the soil gives no positive pull.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipctl.core.errors import DomainError
from slipctl.core.kinematics.general import ChainKinematics
from slipctl.core.offline.chain_slip import chain_slips, chain_travel
from slipctl.core.offline.trajectory import local_linear
from slipctl.core.offline.wheel_slip import SlipSettings
from slipctl.core.quasistatic.from_rover import planar_from_rover
from slipctl.core.quasistatic.model import QuasiStaticModel
from slipctl.core.rover.params import SoilParams, WheelParams
from slipctl.core.rover.rover_file import RoverModel
from slipctl.core.soil.chain_loads import (
    ROUGH_SPREAD,
    ChainLoads,
    ContactGeometry,
    contact_geometry,
    rough_spread,
)
from slipctl.core.soil.fit import FitSettings, SoilFit
from slipctl.core.soil.identify import DriveSamples, identify_drive
from slipctl.core.soil.loads import AxleLoads
from slipctl.core.terramechanics.wheel import WheelSoilModel
from slipctl.core.validation import bounded, check_bounds

FloatArray = NDArray[np.float64]

#: The live estimate's load cell in axle slip [-] (:class:`AxleLoads`): a 0.002 slip
#: moves a wheel's load by well under 0.1 %.
LIVE_SLIP_CELL = 0.002

#: The live fit's misfit gate [-]: twice the assumed 3 % effort noise (offline: 10 %).  A
#: window across a soil change holds two soils; on El-Dorado II's slope -> slope_b drive
#: one fit at 0.6 m after the change misfit by 7.4 % and put phi 34 % off.
LIVE_MAX_TORQUE_RMS = 0.06

#: The units of a wheel joint's effort: the wheel torque, or the motor current.
EFFORT_UNITS = ("N*m", "A")


class EffortUnitError(DomainError):
    """An effort unit, torque constant or gear ratio that gives no wheel torque."""


def effort_factor(unit: str, torque_constant: float | None, gear_ratio: float) -> float:
    """Wheel torque [N*m] per unit of a recorded effort: 1 for ``N*m``; for a motor
    current ``A``, the motor's torque constant [N*m/A] times the gear ratio (motor
    revolutions per wheel revolution; the gearbox's losses are not modelled).
    EffortUnitError (naming the value) for another unit or a missing or non-positive
    constant or ratio."""
    if unit not in EFFORT_UNITS:
        raise EffortUnitError(f"effort unit {unit!r}: one of {', '.join(EFFORT_UNITS)}")
    if not (math.isfinite(gear_ratio) and gear_ratio > 0.0):
        raise EffortUnitError(f"gear ratio {gear_ratio}: must be a positive number")
    if unit == "N*m":
        return 1.0
    if torque_constant is None or not (math.isfinite(torque_constant)
                                       and torque_constant > 0.0):
        raise EffortUnitError(f"effort unit A needs a torque constant [N*m/A] > 0, got "
                              f"{torque_constant}")
    return float(torque_constant) * float(gear_ratio)


#: Slips [-] at which the drawbar-pull peak is searched.
SLIP_GRID = np.linspace(0.0, 0.95, 96)


def rover_loads(rover: RoverModel, slip_cell: float = 0.0) -> AxleLoads:
    """The planar load model of ``rover`` (its rover file's quasi-static model; axle
    slips within ``slip_cell`` [-] sharing one equilibrium: :class:`AxleLoads`)."""
    p = planar_from_rover(rover)
    # the roll's load transfer: 2 h / track, h the centre of mass above the contact line
    # (the planar centre of mass above the wheel centres plus the wheel radius)
    track = 2.0 * float(np.mean(np.abs(rover.positions[:, 1])))
    gain = 2.0 * (float(p.planar.com[1]) + rover.wheel.r) / track
    return AxleLoads(QuasiStaticModel(p.planar), p.axles, p.planar.wheels_per_axle,
                     slip_cell, gain)


def wheel_torque_limit(rover: RoverModel) -> float | None:
    """The smallest effort limit of the rover's wheel joints [N*m], or None."""
    vals = [rover.limits.get(w.joint, {}).get("effort") for w in rover.roles.wheels]
    got = [float(v) for v in vals if v is not None]
    return min(got) if got else None


@dataclass(frozen=True)
class LiveSettings:
    """Settings of the live estimate (each field's description: ``bounded``)."""

    window: float = bounded(120.0, "seconds of samples the soil fit holds [s]",
                            lo=0.0, hi=3600.0, lo_open=True)
    window_distance: float = bounded(3.0, "metres driven of samples the soil fit holds [m] "
                                     "(after a soil change the old soil is gone within "
                                     "this)", lo=0.0, hi=1e4, lo_open=True)
    min_instants: int = bounded(100, "instants held before a soil fit is tried [-]",
                                lo=1, hi=10 ** 7)
    warn_reserve: float = bounded(0.2, "a wheel's traction reserve under this warns on "
                                  "/diagnostics [-]", lo=0.0, hi=1.0)
    change_distance: float = bounded(0.3, "a soil change is judged on the last this many "
                                     "metres driven [m]", lo=0.0, hi=100.0, lo_open=True)
    change_misfit: float = bounded(0.15, "an identified soil misfitting the torques of the "
                                   "last change_distance by more than this (relative RMS) "
                                   "is a soil change: the older instants are forgotten [-]",
                                   lo=0.0, hi=10.0, lo_open=True)
    fit: FitSettings = field(
        default_factory=lambda: FitSettings(max_torque_rms=LIVE_MAX_TORQUE_RMS))

    def __post_init__(self) -> None:
        check_bounds(self, "soil_estimator")


@dataclass(frozen=True)
class LiveEstimate:
    """One live estimate.

    Attributes
    ----------
    identified : whether any parameter is identified ("not identifiable yet" if not)
    soil : the fitted soil, or the prior when nothing is identified
    fit : the fit, or None when too few instants were held
    message : one line on the outcome
    instants : instants held [-]; ignored : instants refused (non-finite) since the start
    """

    identified: bool
    soil: SoilParams
    fit: SoilFit | None
    message: str
    instants: int
    ignored: int

    @property
    def status(self) -> str:
        """'identified' or 'not identifiable yet'."""
        return "identified" if self.identified else "not identifiable yet"


@dataclass(frozen=True)
class ChainMotion:
    """The joint chain's inputs of n instants (w wheels, J joints of the joint table).

    Attributes
    ----------
    seq : (n,) the instants' numbers (the worker's cache key); t : (n,) their times [s]
    R : (n, 3, 3) attitude base_link -> odom [-]; v_body, w_body : (n, 3) body twist
        [m/s], [rad/s]; q, q_dot : (n, J) joint values [rad or m] and rates [rad/s or
        m/s]; surface_speed : (n, w) the encoders' wheel surface speeds [m/s]
    """

    seq: NDArray[np.int64]
    t: FloatArray
    R: FloatArray
    v_body: FloatArray
    w_body: FloatArray
    q: FloatArray
    q_dot: FloatArray
    surface_speed: FloatArray


@dataclass(frozen=True)
class LiveWindow(DriveSamples):
    """:meth:`LiveSoilEstimator.window_samples`: the drive and, where the joint
    states were held, its chain's inputs (None: not held at every instant)."""

    motion: ChainMotion | None = None


class LiveSoilEstimator:
    """The soil of the last ``settings.window`` seconds (module docstring).

    Parameters
    ----------
    wheel, prior : the rover's wheel and soil; loads : its planar load model;
    joints : the wheel joints, in the order of every sample.
    rover : the rover (its joint chain and masses): with it and the instants' joint
        states, a window on rough ground (``bag soil``'s rule,
        :data:`~slipctl.core.soil.chain_loads.ROUGH_SPREAD`) is fitted with the chain's
        slips and the 3D loads, as ``bag soil`` does (None: never).
    """

    def __init__(self, wheel: WheelParams, prior: SoilParams, loads: AxleLoads,
                 joints: tuple[str, ...], settings: LiveSettings | None = None,
                 rover: RoverModel | None = None) -> None:
        self.wheel, self.prior, self.loads, self.joints = wheel, prior, loads, joints
        self.settings = settings or LiveSettings()
        self._held: deque[tuple[Any, ...]] = deque()
        self.ignored = 0
        self.rover = rover
        self._seq = 0
        # the worker's: per instant number, (chain slips, travel directions, geometry)
        self._cache: dict[int, tuple[FloatArray, FloatArray, ContactGeometry | None]] = {}
        if rover is not None:
            table = rover.joint_table()
            self._kin = ChainKinematics(table)
            self._spin = np.sign(table.axis[list(table.wheels), 1])
            self.rough = 0.0          # the last window's contact-angle spread [rad]

    def add(self, t: float, slope: float, slip: ArrayLike, torque: ArrayLike,
            kept: ArrayLike | None = None, distance: float | None = None,
            chain: tuple[ArrayLike, ...] | None = None) -> bool:
        """Hold one instant: time [s], body slope [rad], per wheel slip [-] and torque
        [N*m], the distance driven [m] (None: time only), ``chain``: (R, v_body,
        w_body, q, q_dot, surface_speed) as :class:`ChainMotion`'s rows (None: none);
        False (counted) when it is not usable (non-finite time or slope, wrong length).
        Wheels with a non-finite slip or torque are left out of the fit."""
        s = np.asarray(slip, float).ravel()
        tq = np.asarray(torque, float).ravel()
        k = len(self.joints)
        d = math.nan if distance is None else float(distance)
        if not (math.isfinite(t) and math.isfinite(slope)) or s.size != k or tq.size != k:
            self.ignored += 1
            return False
        ok = np.isfinite(s) & np.isfinite(tq)
        if kept is not None:
            ok &= np.asarray(kept, bool).ravel()
        self._seq += 1
        self._held.append((t, slope, s, tq, ok, d, chain, self._seq))
        cfg = self.settings
        while self._held and (self._held[0][0] < t - cfg.window
                              or self._held[0][5] < d - cfg.window_distance):
            self._held.popleft()
        return True

    @property
    def instants(self) -> int:
        """Instants held [-]."""
        return len(self._held)

    def reset(self) -> None:
        """Forget every instant (a soil change)."""
        self._held.clear()

    def recent(self, distance: float) -> DriveSamples | None:
        """The instants within ``distance`` [m] of the newest, with their distances
        driven (None: none, or no distances held)."""
        if not self._held or not math.isfinite(self._held[-1][5]):
            return None
        cut = self._held[-1][5] - distance
        held = [h for h in self._held if h[5] >= cut]
        kept = np.stack([h[4] for h in held])
        return DriveSamples(self.joints, np.array([h[1] for h in held]),
                            np.where(kept, np.stack([h[2] for h in held]), np.nan),
                            np.stack([h[3] for h in held]), kept,
                            np.array([h[5] for h in held]))

    def keep_recent(self, distance: float) -> None:
        """Forget the instants more than ``distance`` [m] behind the newest."""
        if self._held and math.isfinite(self._held[-1][5]):
            cut = self._held[-1][5] - distance
            while self._held and self._held[0][5] < cut:
                self._held.popleft()

    def misfit(self, drive: DriveSamples, soil: SoilParams) -> float:
        """RMS of the torques ``soil`` predicts minus those of ``drive``'s kept samples,
        over their RMS [-] (NaN: none kept)."""
        W = self.loads.with_soil(soil).wheel_loads(drive.joints, drive.slope, drive.slip)
        r, c = np.nonzero(drive.kept & np.isfinite(W))
        if r.size == 0:
            return math.nan
        pred = np.asarray(WheelSoilModel(self.wheel, soil).solve_load(
            W[r, c], drive.slip[r, c]).M_R, float)
        t = drive.torque[r, c]
        return float(np.sqrt(np.mean((pred - t) ** 2)) / max(np.sqrt(np.mean(t ** 2)), 1e-12))

    def window_samples(self) -> DriveSamples | None:
        """A copy of the instants held (None under ``min_instants``): what
        :meth:`estimate_of` fits, taken where instants are added (a fit may then run
        elsewhere, e.g. in a worker thread, while more arrive)."""
        if len(self._held) < self.settings.min_instants:
            return None
        held = list(self._held)
        kept = np.stack([h[4] for h in held])
        dist = np.array([h[5] for h in held])
        motion = None
        if self.rover is not None and all(h[6] is not None for h in held):
            cols = [np.array([np.asarray(h[6][i], float) for h in held]) for i in range(6)]
            motion = ChainMotion(np.array([h[7] for h in held], np.int64),
                                 np.array([h[0] for h in held]), *cols)
        return LiveWindow(self.joints, np.array([h[1] for h in held]),
                          np.where(kept, np.stack([h[2] for h in held]), np.nan),
                          np.stack([h[3] for h in held]), kept,
                          dist if np.all(np.isfinite(dist)) else None, motion=motion)

    def rough_drive(self, drive: DriveSamples) -> DriveSamples | None:
        """``drive`` with the chain's slips and the 3D balance's geometry when its
        wheels' contact angles spread by more than ROUGH_SPREAD (``bag soil``'s rule and
        functions; None: not rough, or no chain inputs).  Computed per instant once
        (cached: call it from one thread, the fit's)."""
        m = drive.motion if isinstance(drive, LiveWindow) else None
        if m is None or self.rover is None:
            return None
        cache, rover = self._cache, self.rover
        # bag soil's smoothing: the centred local line of SMOOTHING s over the twist, the
        # encoders and the joint angles (their slope the rates); an instant within half
        # of it of the newest is computed again at the next fit (its line not complete)
        line = SlipSettings().window
        final = m.t <= m.t[-1] - 0.5 * line
        new = np.array([i for i, n in enumerate(m.seq) if int(n) not in cache], np.int64)
        if new.size:
            smooth = [local_linear(m.t, y, line)[0] for y in (m.v_body, m.w_body,
                                                              m.surface_speed)]
            q_dot = local_linear(m.t, m.q, line)[1]
            travel = chain_travel(self._kin, m.R[new], smooth[0][new], smooth[1][new],
                                  m.q[new], q_dot[new])
            slip = chain_slips(travel, smooth[2][new], self._spin, rover.wheel.r_s)
            for j, i in enumerate(new):
                cache[int(m.seq[i])] = (slip[j], travel.travel_dir[j], None)
        for n in [n for n in cache if n < int(m.seq[0])]:
            del cache[n]
        rows = [cache[int(n)] for n in m.seq]
        directions = np.stack([r[1] for r in rows])
        self.rough = rough_spread(directions, np.any(drive.kept, axis=1))
        if not self.rough > ROUGH_SPREAD:
            return None
        todo = np.array([i for i, r in enumerate(rows) if r[2] is None], np.int64)
        if todo.size:
            geo = contact_geometry(rover, m.R[todo], m.q[todo], directions[todo],
                                   self._spin)
            for j, i in enumerate(todo):
                key = int(m.seq[i])
                cache[key] = (cache[key][0], cache[key][1], geo.rows([j]))
                rows[i] = cache[key]
        parts = [r[2] for r in rows if r[2] is not None]
        geometry = ContactGeometry(*(np.concatenate([getattr(p, f) for p in parts])
                                     for f in ("A", "b", "A_T", "A_M")))
        slip = np.where(np.isfinite(drive.slip), np.stack([r[0] for r in rows]), np.nan)
        for n in m.seq[~final]:           # their local line not complete yet
            del cache[int(n)]
        return DriveSamples(drive.joints, drive.slope, slip, drive.torque,
                            drive.kept & np.isfinite(slip), drive.distance,
                            geometry=geometry)

    def estimate_of(self, drive: DriveSamples | None) -> LiveEstimate:
        """The soil of ``drive`` (:meth:`window_samples`; None: too few instants)."""
        if drive is None:
            n = self.instants
            return LiveEstimate(False, self.prior, None,
                                f"{n} instants held, {self.settings.min_instants} needed",
                                n, self.ignored)
        rough = self.rough_drive(drive)
        loads: AxleLoads | ChainLoads = self.loads
        if rough is not None:
            drive, loads = rough, ChainLoads(self.wheel, self.prior)
        res = identify_drive(self.wheel, self.prior, self.loads, loads,
                             replace(drive, motion=None) if isinstance(drive, LiveWindow)
                             else drive, self.settings.fit)
        fit = res.fit
        ok = bool(fit.converged and fit.identified())
        return LiveEstimate(ok, fit.soil if ok else self.prior, fit, fit.message,
                            len(drive.slope), self.ignored)

    def estimate(self) -> LiveEstimate:
        """The soil of the instants held."""
        return self.estimate_of(self.window_samples())

    def wheel_loads(self, slope: float, slip: ArrayLike, soil: SoilParams) -> FloatArray:
        """Each wheel's load [N] at one instant on ``soil``."""
        s = np.asarray(slip, float).reshape(1, -1)
        return np.asarray(self.loads.with_soil(soil).wheel_loads(
            self.joints, np.array([slope]), s)[0], float)


def traction_reserve(wheel: WheelParams, soil: SoilParams, slip: ArrayLike,
                     load: ArrayLike) -> FloatArray:
    """Per wheel ``1 - F_DP(s, W)/max F_DP(., W)`` [-] in [0, 1] (module docstring);
    NaN where the slip or the load [N] is not finite or the load is not positive."""
    s = np.asarray(slip, float).ravel()
    w = np.asarray(load, float).ravel()
    out = np.full(s.shape, np.nan)
    ok = np.isfinite(s) & np.isfinite(w) & (w > 0.0)
    if not np.any(ok):
        return out
    model = WheelSoilModel(wheel, soil)
    ws, ss = w[ok], np.clip(s[ok], -1.0, 1.0)
    grid = np.broadcast_to(SLIP_GRID, (ws.size, SLIP_GRID.size))
    curve = np.asarray(model.solve_load(np.repeat(ws[:, None], SLIP_GRID.size, axis=1),
                                        grid).F_DP, float)
    peak = np.max(curve, axis=1)
    dp = np.asarray(model.solve_load(ws, ss).F_DP, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(peak > 0.0, 1.0 - dp / np.where(peak > 0.0, peak, 1.0), 0.0)
    past_peak = ss >= SLIP_GRID[np.argmax(curve, axis=1)]
    out[ok] = np.where(past_peak, 0.0, np.clip(r, 0.0, 1.0))
    return out
