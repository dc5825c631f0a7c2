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
    """The odometry of n instants, the joint chain's inputs with :class:`JointSeries`.

    Attributes
    ----------
    seq : (n,) the instants' numbers (the worker's cache key); t : (n,) their times [s]
    R : (n, 3, 3) attitude base_link -> odom [-]; v_body, w_body : (n, 3) body twist
        [m/s], [rad/s], as received (``bag soil`` takes the odometry's twist unsmoothed)
    """

    seq: NDArray[np.int64]
    t: FloatArray
    R: FloatArray
    v_body: FloatArray
    w_body: FloatArray


@dataclass(frozen=True)
class JointSeries:
    """Every joint sample of a window, as received (m samples, J joints of the joint
    table, w wheels).

    Attributes
    ----------
    t : (m,) stamps [s]; q : (m, J) joint values [rad or m] (a joint a message left out:
    its last value, 0 before any); speed : (m, w) the wheel joints' encoder speeds
    [rad/s] (NaN: none sent, the wheel's angle is differentiated)
    """

    t: FloatArray
    q: FloatArray
    speed: FloatArray

    @staticmethod
    def of(rows: tuple[tuple[float, FloatArray, FloatArray], ...]) -> JointSeries:
        """The series of :meth:`LiveSoilEstimator.add_joints`' rows."""
        return JointSeries(np.array([r[0] for r in rows], float),
                           np.stack([r[1] for r in rows]), np.stack([r[2] for r in rows]))


#: Joint samples the live window holds at most [-] (a memory bound: 120 s, the default
#: ``window``, of joint states at 250 Hz; about 3 MB for El-Dorado II's 14 joints).
MAX_JOINT_SAMPLES = 30_000


def chain_inputs(joints: JointSeries, at: FloatArray, wheels: NDArray[np.int64],
                 r_s: float, spin: FloatArray, line: float, max_gap: float
                 ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(q, q_dot, surface speed) at the instants ``at`` (n,) [s] by ``bag soil``'s rule
    over every joint sample: the joint rates the slope of the centred local line of
    ``line`` [s] over the joint values, the encoder speeds that line's value over the
    encoder samples (its slope of the wheel's angle where no speed is sent; the line not
    across a gap over ``max_gap`` [s]), the surface speed ``r_s`` [m] times ``spin`` (w,)
    times it, each interpolated at ``at``; NaN at an instant outside the samples or in a
    gap (rows (n, J), (n, J), (n, w))."""
    t, q = joints.t, joints.q
    seg = np.concatenate([[0], np.cumsum(np.diff(t) > max_gap)]).astype(np.int64)
    _, q_dot = local_linear(t, q, line)
    speed, _ = local_linear(t, joints.speed, line, seg)
    _, turn = local_linear(t, q[:, wheels], line, seg)
    speed = np.where(np.isfinite(joints.speed), speed, turn)
    surface = r_s * spin[None, :] * speed
    k = np.clip(np.searchsorted(t, at, side="right"), 1, max(len(t) - 1, 1))
    bad = (at < t[0]) | (at > t[-1]) | ((t[k] - t[k - 1] > max_gap) & (t[k - 1] != at))

    def at_(y: FloatArray) -> FloatArray:
        out = np.stack([np.interp(at, t, y[:, c]) for c in range(y.shape[1])], axis=1)
        out[bad] = np.nan
        return out

    return at_(q), at_(q_dot), at_(surface)


@dataclass(frozen=True)
class LiveWindow(DriveSamples):
    """:meth:`LiveSoilEstimator.window_samples`: the drive and, where the odometry and
    the joint samples were held, its chain's inputs (None: not held at every instant)."""

    motion: ChainMotion | None = None
    joint_rows: tuple[tuple[float, FloatArray, FloatArray], ...] = ()


def wheel_lags(rover: RoverModel | None, joints: tuple[str, ...]) -> FloatArray:
    """Each wheel's distance [m] behind the leading wheel along the body's x at the zero
    pose (``joints`` order; zeros without a rover or for a wheel it does not name): how
    much later it reaches a change of the ground the leading wheel reached."""
    lag = np.zeros(len(joints))
    if rover is None:
        return lag
    table = rover.joint_table()
    wheels = np.asarray(table.wheels, np.int64)
    x = ChainKinematics(table).forward(np.zeros(3), np.eye(3),
                                       np.zeros(table.n_joints)).wheel_centres[:, 0]
    ahead = {table.names[int(j)]: float(np.max(x) - xi) for j, xi in zip(wheels, x,
                                                                         strict=True)}
    for i, n in enumerate(joints):
        lag[i] = ahead.get(n, 0.0)
    return lag


class LiveSoilEstimator:
    """The soil of the last ``settings.window`` seconds (module docstring).

    Parameters
    ----------
    wheel, prior : the rover's wheel and soil; loads : its planar load model;
    joints : the wheel joints, in the order of every sample.
    rover : the rover (its joint chain and masses): with it, the instants' odometry and
        every joint sample (:meth:`add_joints`), a window on rough ground (``bag
        soil``'s rule, :data:`~slipctl.core.soil.chain_loads.ROUGH_SPREAD`) is fitted
        with the chain's slips and the 3D loads, as ``bag soil`` does (None: never).
    speed_factor : the joint states' wheel speed unit in rad/s [-]
        (:attr:`~slipctl.core.inputs.wheel_speed.WheelSpeedScale.factor`).
    """

    def __init__(self, wheel: WheelParams, prior: SoilParams, loads: AxleLoads,
                 joints: tuple[str, ...], settings: LiveSettings | None = None,
                 rover: RoverModel | None = None, speed_factor: float = 1.0) -> None:
        self.wheel, self.prior, self.loads, self.joints = wheel, prior, loads, joints
        self.settings = settings or LiveSettings()
        self._held: deque[tuple[Any, ...]] = deque()
        self.ignored = 0
        self.rover = rover
        self._seq = 0
        # the worker's: per instant number, (chain slips, travel directions, joint
        # values, geometry)
        self._cache: dict[int, tuple[FloatArray, FloatArray, FloatArray,
                                     ContactGeometry | None]] = {}
        self._rows: deque[tuple[float, FloatArray, FloatArray]] = deque(
            maxlen=MAX_JOINT_SAMPLES)
        self._factor = float(speed_factor)
        #: instants pitching faster than this [rad/s] are not fitted (``bag soil``'s rule
        #: at fit time: the central difference of the held slopes; SoilTracker sets it)
        self.max_pitch_rate = math.inf
        self.unsteady = 0             # instants of the last window not fitted for it
        self._line = SlipSettings().window          # bag slip's local line [s]
        if rover is not None:
            table = rover.joint_table()
            self._kin = ChainKinematics(table)
            self._wheels = np.asarray(table.wheels, np.int64)
            self._spin = np.sign(table.axis[self._wheels, 1])
            self._names = table.names
            self._q = np.zeros(table.n_joints)
            self._speed = np.full(len(self._wheels), np.nan)
            self._maps: dict[tuple[str, ...], tuple[NDArray[np.int64], ...]] = {}
            self.rough = 0.0          # the last window's contact-angle spread [rad]
        #: after a soil change, wheel k's samples count only from ``change_at + lag[k]``
        #: [m] driven: the soil is the ground's, and a wheel behind the leading one
        #: reaches the change that much later (its distance behind it along the body)
        self.change_at = -math.inf
        self.lag = wheel_lags(rover, joints)

    def add(self, t: float, slope: float, slip: ArrayLike, torque: ArrayLike,
            kept: ArrayLike | None = None, distance: float | None = None,
            chain: tuple[ArrayLike, ...] | None = None) -> bool:
        """Hold one instant: time [s], body slope [rad], per wheel slip [-] and torque
        [N*m], the distance driven [m] (None: time only), ``chain``: the odometry's
        (R, v_body, w_body) as :class:`ChainMotion`'s rows (None: none); False
        (counted) when it is not usable (non-finite time or slope, wrong length).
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
        self._forget_joints()
        return True

    def add_joints(self, names: tuple[str, ...] | list[str], position: ArrayLike,
                   velocity: ArrayLike, stamp: float) -> bool:
        """Hold one joint sample (a JointState's names, positions [rad or m], velocities
        in the encoders' unit, stamp [s]) for the chain's rates on rough ground
        (``bag soil``'s local line over every sample); False when not held (no rover,
        a non-finite or non-increasing stamp, positions not one per name)."""
        if self.rover is None or not math.isfinite(stamp) or (
                self._rows and stamp <= self._rows[-1][0]):
            return False
        key = tuple(names)
        pos = np.asarray(position, float).ravel()
        if pos.size != len(key):
            return False
        if key not in self._maps:
            self._maps[key] = _name_map(self._names, [self._names[int(w)]
                                                      for w in self._wheels], key)
        src, dst, wsrc, wdst = self._maps[key]
        self._q[dst] = pos[src]
        vel = np.asarray(velocity, float).ravel()
        self._speed[wdst] = vel[wsrc] * self._factor if vel.size == len(key) else np.nan
        self._rows.append((float(stamp), self._q.copy(), self._speed.copy()))
        return True

    def _forget_joints(self) -> None:
        """Drop the joint samples older than the oldest instant's local line."""
        cut = self._held[0][0] - self._line if self._held else math.inf
        while self._rows and self._rows[0][0] < cut:
            self._rows.popleft()

    @property
    def instants(self) -> int:
        """Instants held [-]."""
        return len(self._held)

    @property
    def joint_samples(self) -> int:
        """Joint samples held [-]."""
        return len(self._rows)

    def reset(self) -> None:
        """Forget every instant (a soil change)."""
        self._held.clear()
        self.change_at = -math.inf

    def recent(self, distance: float) -> DriveSamples | None:
        """The instants within ``distance`` [m] of the newest, with their distances
        driven (None: none, or no distances held)."""
        if not self._held or not math.isfinite(self._held[-1][5]):
            return None
        cut = self._held[-1][5] - distance
        held = [h for h in self._held if h[5] >= cut]
        kept = self._steady(held)[0]
        return DriveSamples(self.joints, np.array([h[1] for h in held]),
                            np.where(kept, np.stack([h[2] for h in held]), np.nan),
                            np.stack([h[3] for h in held]), kept,
                            np.array([h[5] for h in held]))

    def keep_recent(self, distance: float) -> None:
        """Forget the instants more than ``distance`` [m] behind the newest (a soil
        change there: each wheel's samples count from where it reached it,
        :attr:`change_at` and :attr:`lag`)."""
        if self._held and math.isfinite(self._held[-1][5]):
            cut = self._held[-1][5] - distance
            self.change_at = cut
            while self._held and self._held[0][5] < cut:
                self._held.popleft()
            self._forget_joints()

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

    def _steady(self, held: list[tuple[Any, ...]]) -> tuple[NDArray[np.bool_], int]:
        """The kept wheels of ``held`` with the instants pitching faster than
        ``max_pitch_rate`` left out (``bag soil``'s rule: the central difference of
        the slopes over the instants, one-sided at the ends), and how many were."""
        kept = np.stack([h[4] for h in held])
        if math.isfinite(self.change_at):
            d = np.array([h[5] for h in held], float)
            behind = d[:, None] < self.change_at + self.lag[None, :]    # NaN: kept
            kept = kept & ~behind
        if len(held) < 2 or not math.isfinite(self.max_pitch_rate):
            return kept, 0
        with np.errstate(divide="ignore", invalid="ignore"):
            rate = np.gradient(np.array([h[1] for h in held]), np.array([h[0] for h in held]))
        fast = ~(np.abs(rate) <= self.max_pitch_rate)
        return kept & ~fast[:, None], int(np.count_nonzero(fast))

    def window_samples(self) -> DriveSamples | None:
        """A copy of the instants held (None under ``min_instants``): what
        :meth:`estimate_of` fits, taken where instants are added (a fit may then run
        elsewhere, e.g. in a worker thread, while more arrive; the joint samples are
        taken as a tuple, stacked by the fit)."""
        if len(self._held) < self.settings.min_instants:
            return None
        held = list(self._held)
        kept, self.unsteady = self._steady(held)
        dist = np.array([h[5] for h in held])
        motion = None
        if self.rover is not None and self._rows and all(h[6] is not None for h in held):
            cols = [np.array([np.asarray(h[6][i], float) for h in held]) for i in range(3)]
            motion = ChainMotion(np.array([h[7] for h in held], np.int64),
                                 np.array([h[0] for h in held]), *cols)
        return LiveWindow(self.joints, np.array([h[1] for h in held]),
                          np.where(kept, np.stack([h[2] for h in held]), np.nan),
                          np.stack([h[3] for h in held]), kept,
                          dist if np.all(np.isfinite(dist)) else None, motion=motion,
                          joint_rows=tuple(self._rows) if motion is not None else ())

    def rough_drive(self, drive: DriveSamples) -> DriveSamples | None:
        """``drive`` with the chain's slips and the 3D balance's geometry when its
        wheels' contact angles spread by more than ROUGH_SPREAD (``bag soil``'s rule and
        functions; None: not rough, or no chain inputs).  Computed per instant once
        (cached: call it from one thread, the fit's)."""
        if not isinstance(drive, LiveWindow) or drive.motion is None or self.rover is None \
                or not drive.joint_rows:
            return None
        m = drive.motion
        cache, rover, line = self._cache, self.rover, self._line
        joints = JointSeries.of(drive.joint_rows)
        # bag soil's smoothing (chain_inputs: every joint sample, the odometry's twist as
        # received); an instant within half the line of the newest joint sample is
        # computed again at the next fit (its line not complete yet)
        final = m.t <= joints.t[-1] - 0.5 * line
        new = np.array([i for i, n in enumerate(m.seq) if int(n) not in cache], np.int64)
        if new.size:
            near = ((joints.t >= m.t[new[0]] - line) & (joints.t <= m.t[new[-1]] + line))
            part = JointSeries(joints.t[near], joints.q[near], joints.speed[near])
            q, q_dot, surface = chain_inputs(part, m.t[new], self._wheels, rover.wheel.r_s,
                                             self._spin, line, SlipSettings().max_gap)
            travel = chain_travel(self._kin, m.R[new], m.v_body[new], m.w_body[new], q,
                                  np.nan_to_num(q_dot))
            slip = chain_slips(travel, surface, self._spin, rover.wheel.r_s)
            slip[~np.all(np.isfinite(q_dot), axis=1)] = np.nan
            for j, i in enumerate(new):
                cache[int(m.seq[i])] = (slip[j], travel.travel_dir[j], q[j], None)
        for n in [n for n in cache if n < int(m.seq[0])]:
            del cache[n]
        rows = [cache[int(n)] for n in m.seq]
        directions = np.stack([r[1] for r in rows])
        self.rough = rough_spread(directions, np.any(drive.kept, axis=1))
        if not self.rough > ROUGH_SPREAD:
            for n in m.seq[~final]:
                del cache[int(n)]
            return None
        todo = np.array([i for i, r in enumerate(rows) if r[3] is None], np.int64)
        if todo.size:
            geo = contact_geometry(rover, m.R[todo], np.stack([rows[i][2] for i in todo]),
                                   directions[todo], self._spin)
            for j, i in enumerate(todo):
                key = int(m.seq[i])
                cache[key] = (*cache[key][:3], geo.rows([j]))
                rows[i] = cache[key]
        parts = [r[3] for r in rows if r[3] is not None]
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
                             replace(drive, motion=None, joint_rows=())
                             if isinstance(drive, LiveWindow) else drive, self.settings.fit)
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


def _name_map(table: tuple[str, ...], wheels: list[str], names: tuple[str, ...]
              ) -> tuple[NDArray[np.int64], ...]:
    """(message index, table index) of the table's joints in ``names``, and (message
    index, wheel index) of the wheels."""
    at = {n: i for i, n in enumerate(names)}
    pairs = [(at[n], j) for j, n in enumerate(table) if n in at]
    wpairs = [(at[n], k) for k, n in enumerate(wheels) if n in at]
    return tuple(np.array(c, np.int64) for c in ([p[0] for p in pairs], [p[1] for p in pairs],
                                                 [p[0] for p in wpairs],
                                                 [p[1] for p in wpairs]))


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
