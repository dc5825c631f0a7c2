"""Per-wheel slip of a whole recording: encoders + body motion, batch and non-causal.

The maths is the live estimator's (:mod:`slipctl.core.control.slip_estimation`) without
its causal filter: the travel velocity of each wheel centre is that of a point
of the rigid body, ``v_i = v + omega x p_i`` (body twist in the base frame,
wheel centre ``p_i`` from the :class:`~slipctl.core.offline.description.RoverDescription`),
projected on the wheel's heading ``(cos delta_i, sin delta_i, 0)`` (``delta_i``
its steering angle, 0 if not steered); the circumferential speed is
``r_s * omega_i``; the slip is Eq. 3, :func:`slipctl.core.terramechanics.slip.slip_ratio`.

Steps (:func:`estimate_slip`):

1. wheel speeds to rad/s (:class:`WheelSpeedScale`), smoothed by the same
   centred local line (:func:`slipctl.core.offline.trajectory.local_linear`, width
   ``window``) as the motion, so both have the same (zero) phase;
2. the clock offset between the motion and the encoder stamps, unless given:
   the lag that maximises the summed per-wheel correlation of ``r_s * omega_i``
   with ``v_lon,i`` (:func:`estimate_clock_offset`; slip scales the
   circumferential speed, it does not shift it);
3. the motion interpolated at each encoder sample, the slip per sample;
4. samples excluded, with the reason: ``standstill`` (body speed, the wheel speed
   its rotation gives at the half track, and every ``r_s * omega`` below ``v_min``;
   a wheel spinning under a body at rest is kept: that is slip 1), ``turning in
   place`` (turn radius ``|v|/|omega_z|`` below ``min_turn_radius``, default the
   half track: longitudinal slip says little about wheels scrubbing sideways),
   ``motion gap`` (no motion sample within ``max_gap``: glitches rejected, a split
   track, dropped messages),
   ``encoder gap``, ``outside motion`` (before / after the motion recording);
5. per-wheel statistics of the kept samples: median, quartiles, 5 / 95 %.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from slipctl.core.errors import DomainError
from slipctl.core.offline.description import RoverDescription
from slipctl.core.offline.trajectory import Motion, local_linear
from slipctl.core.terramechanics.slip import slip_ratio

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

UNITS = ("rad/s", "rpm", "ticks")


class OfflineSlipError(DomainError):
    """The inputs cannot give a slip estimate (no overlap, bad settings)."""


@dataclass(frozen=True)
class WheelSpeedScale:
    """How recorded wheel speeds map to wheel angular velocity [rad/s].

    ``unit``: ``rad/s`` (value / gear_ratio), ``rpm`` (motor revolutions per
    minute: value * 2 pi / 60 / gear_ratio) or ``ticks`` (encoder ticks per
    second: value * 2 pi / (ticks_per_rev * gear_ratio)).  ``gear_ratio``: motor
    revolutions per wheel revolution (1: the value is the wheel's own);
    ``ticks_per_rev``: encoder ticks per motor revolution.
    """

    unit: str = "rad/s"
    gear_ratio: float = 1.0
    ticks_per_rev: float | None = None

    def __post_init__(self) -> None:
        if self.unit not in UNITS:
            raise OfflineSlipError(f"wheel speed unit {self.unit!r} is not one of "
                                   + ", ".join(UNITS))
        if not (math.isfinite(self.gear_ratio) and self.gear_ratio != 0.0):
            raise OfflineSlipError(f"gear ratio {self.gear_ratio!r} must be finite and "
                                   "non-zero")
        if self.unit == "ticks" and not (self.ticks_per_rev is not None
                                         and math.isfinite(self.ticks_per_rev)
                                         and self.ticks_per_rev > 0.0):
            raise OfflineSlipError(f"unit ticks needs ticks_per_rev > 0, got "
                                   f"{self.ticks_per_rev!r}")

    @property
    def factor(self) -> float:
        """Wheel rad/s per recorded unit."""
        if self.unit == "rpm":
            return 2.0 * math.pi / 60.0 / self.gear_ratio
        if self.unit == "ticks":
            return 2.0 * math.pi / (float(self.ticks_per_rev or 1.0) * self.gear_ratio)
        return 1.0 / self.gear_ratio


@dataclass(frozen=True)
class SlipSettings:
    """Settings of :func:`estimate_slip` (SI units; see the module docstring)."""

    window: float = 0.2                   # local-line width [s]
    v_min: float = 0.02                   # standstill speed [m/s]
    min_turn_radius: float | None = None  # [m]; None: the description's half track
    max_gap: float = 0.1                  # [s]
    max_offset: float = 1.0               # clock offset search range +- [s]
    clock_offset: float | None = None     # given offset [s] (motion - encoder clock)

    def __post_init__(self) -> None:
        for name in ("window", "v_min", "max_gap", "max_offset"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise OfflineSlipError(f"{name} = {v!r} must be finite and >= 0")
        if self.min_turn_radius is not None and not (
                math.isfinite(self.min_turn_radius) and self.min_turn_radius >= 0.0):
            raise OfflineSlipError(f"min_turn_radius = {self.min_turn_radius!r} must be >= 0")
        if self.clock_offset is not None and not math.isfinite(self.clock_offset):
            raise OfflineSlipError(f"clock_offset = {self.clock_offset!r} must be finite")


@dataclass(frozen=True)
class Excluded:
    """A time window [s] left out of the statistics, and why."""

    t_from: float
    t_to: float
    reason: str


@dataclass(frozen=True)
class WheelStats:
    """Slip statistics of one wheel over its kept samples [-]."""

    joint: str
    samples: int
    median: float
    q25: float
    q75: float
    p05: float
    p95: float
    mean: float

    @property
    def iqr(self) -> float:
        """Inter-quartile range q75 - q25 [-]."""
        return self.q75 - self.q25


@dataclass(frozen=True)
class OfflineSlip:
    """The result of :func:`estimate_slip` (per-sample arrays at the encoder times)."""

    t: FloatArray                 # (n,) encoder times [s]
    slip: FloatArray              # (n, k) [-], NaN where not computed
    kept: BoolArray               # (n, k) used in the statistics
    v_lon: FloatArray             # (n, k) wheel travel velocity [m/s]
    surface_speed: FloatArray     # (n, k) r_s * omega [m/s]
    excluded: tuple[Excluded, ...]
    stats: tuple[WheelStats, ...]
    clock_offset: float           # motion clock - encoder clock [s]
    offset_source: str            # "given" | "estimated" | "assumed 0"
    offset_correlation: float | None
    notes: tuple[str, ...] = field(default_factory=tuple)


def _interp_motion(m: Motion, at: FloatArray) -> tuple[FloatArray, FloatArray]:
    v = np.stack([np.interp(at, m.t, m.v_body[:, k]) for k in range(3)], axis=1)
    w = np.stack([np.interp(at, m.t, m.w_body[:, k]) for k in range(3)], axis=1)
    return v, w


def wheel_travel(v_body: FloatArray, w_body: FloatArray, positions: FloatArray,
                 steering: FloatArray | None = None) -> FloatArray:
    """Longitudinal travel velocity (n, k) [m/s] of each wheel centre.

    ``v_i = v + omega x p_i`` (body frame, (n, 3) twist, (k, 3) positions [m]) on the
    heading ``(cos delta, sin delta, 0)``, ``steering`` (n, k) [rad] (None: 0).
    """
    vi = v_body[:, None, :] + np.cross(w_body[:, None, :], positions[None, :, :])
    if steering is None:
        return np.asarray(vi[:, :, 0], dtype=float)
    return np.asarray(vi[:, :, 0] * np.cos(steering) + vi[:, :, 1] * np.sin(steering),
                      dtype=float)


def _motion_gap(m: Motion, at: FloatArray, max_gap: float) -> BoolArray:
    """True where ``at`` falls between motion samples more than ``max_gap`` apart (or
    across a split of the track), unless it coincides with a sample."""
    k = np.searchsorted(m.t, at, side="right")
    k0 = np.clip(k - 1, 0, len(m.t) - 1)
    k1 = np.clip(k, 0, len(m.t) - 1)
    seg = m.segments()
    exact = m.t[k0] == at
    wide = (m.t[k1] - m.t[k0] > max_gap) | (seg[k0] != seg[k1])
    return np.asarray(~exact & wide, dtype=bool)


def _correlation(u: FloatArray, v: FloatArray) -> float:
    """Summed per-wheel Pearson correlation of (n, k) arrays (NaN rows skipped)."""
    total = 0.0
    for j in range(u.shape[1]):
        ok = np.isfinite(u[:, j]) & np.isfinite(v[:, j])
        if ok.sum() < 10:
            continue
        a, b = u[ok, j] - u[ok, j].mean(), v[ok, j] - v[ok, j].mean()
        den = float(np.sqrt((a @ a) * (b @ b)))
        if den > 0.0:
            total += float(a @ b) / den
    return total


def estimate_clock_offset(t_enc: FloatArray, surface: FloatArray, m: Motion,
                          positions: FloatArray, steering: FloatArray | None,
                          max_offset: float) -> tuple[float, float]:
    """(offset [s], mean per-wheel correlation [-]): motion clock minus encoder clock.

    Searches lags in ``+- max_offset`` on a 10 ms grid, then refines by golden
    section to about 0.1 ms.
    """
    def score(lag: float) -> float:
        at = t_enc + lag
        inside = (at >= m.t[0]) & (at <= m.t[-1])
        v, w = _interp_motion(m, at)
        v_lon = wheel_travel(v, w, positions, steering)
        v_lon[~inside] = np.nan
        return _correlation(surface, v_lon)

    lags = np.arange(-max_offset, max_offset + 1e-9, 0.01) if max_offset > 0 else np.zeros(1)
    scores = np.array([score(float(x)) for x in lags])
    best = int(np.argmax(scores))
    a = float(lags[max(best - 1, 0)])
    b = float(lags[min(best + 1, len(lags) - 1)])
    g = (math.sqrt(5.0) - 1.0) / 2.0
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = score(c), score(d)
    while b - a > 1e-4:
        if fc > fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = score(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = score(d)
    lag = 0.5 * (a + b)
    return lag, score(lag) / max(1, surface.shape[1])


def _windows(t: FloatArray, mask: BoolArray, reason: str) -> list[Excluded]:
    out: list[Excluded] = []
    idx = np.flatnonzero(mask)
    if idx.size == 0:
        return out
    breaks = np.flatnonzero(np.diff(idx) > 1)
    for a, b in zip(np.r_[idx[0], idx[breaks + 1]], np.r_[idx[breaks], idx[-1]], strict=True):
        out.append(Excluded(float(t[a]), float(t[b]), reason))
    return out


def _stats(joint: str, s: FloatArray) -> WheelStats:
    if s.size == 0:
        nan = float("nan")
        return WheelStats(joint, 0, nan, nan, nan, nan, nan, nan)
    p05, q25, med, q75, p95 = (float(x) for x in np.percentile(s, [5, 25, 50, 75, 95]))
    return WheelStats(joint, int(s.size), med, q25, q75, p05, p95, float(np.mean(s)))


def estimate_slip(desc: RoverDescription, t_enc: FloatArray, omega: FloatArray,
                  motion: Motion, steering: FloatArray | None = None,
                  settings: SlipSettings = SlipSettings()) -> OfflineSlip:
    """Per-wheel slip over a recording (see the module docstring).

    Parameters
    ----------
    desc : the rover's wheels (positions [m], shearing radius [m]).
    t_enc : (n,) encoder sample times [s], strictly increasing.
    omega : (n, k) wheel angular velocities [rad/s] (NaN: not measured).
    motion : the body trajectory (its own clock).
    steering : (n, k) steering angles [rad] at the encoder times, or None (0).
    """
    t_enc = np.asarray(t_enc, float)
    k = len(desc.wheels)
    if omega.shape != (len(t_enc), k):
        raise OfflineSlipError(f"wheel speeds have shape {omega.shape}, expected "
                               f"({len(t_enc)}, {k})")
    rs = desc.shearing_radius
    pos = desc.positions
    notes: list[str] = []
    gaps_enc = np.zeros(len(t_enc), bool)
    if len(t_enc) > 1:
        big = np.flatnonzero(np.diff(t_enc) > settings.max_gap)
        gaps_enc[big] = True
        gaps_enc[big + 1] = True
    seg = np.concatenate([[0], np.cumsum(np.diff(t_enc) > settings.max_gap)]).astype(np.int64)
    omega_f, _ = local_linear(t_enc, omega, settings.window, seg)
    surface = rs * omega_f
    if settings.clock_offset is not None:
        offset, corr, src = settings.clock_offset, None, "given"
    else:
        offset, corr = estimate_clock_offset(t_enc, surface, motion, pos, steering,
                                             settings.max_offset)
        src = "estimated"
        if not corr > 0.5:
            notes.append(f"the clock offset could not be estimated (best correlation "
                         f"{corr:.2f} at {offset:+.3f} s): assumed 0; give it explicitly")
            offset, src = 0.0, "assumed 0"
        elif abs(abs(offset) - settings.max_offset) < 0.011:
            notes.append(f"the estimated clock offset {offset:+.3f} s is at the end of the "
                         f"search range +-{settings.max_offset:g} s: widen it")
    at = t_enc + offset
    outside = (at < motion.t[0]) | (at > motion.t[-1])
    gap_m = _motion_gap(motion, at, settings.max_gap) & ~outside
    v, w = _interp_motion(motion, at)
    v_lon = wheel_travel(v, w, pos, steering)
    with np.errstate(invalid="ignore"):
        s = slip_ratio(v_lon, omega_f, rs)
    speed = np.hypot(v[:, 0], v[:, 1])
    r_min = desc.half_track if settings.min_turn_radius is None else settings.min_turn_radius
    wheel_slow = np.maximum(np.abs(v_lon), np.abs(surface)) < settings.v_min
    turn = np.abs(w[:, 2]) * r_min          # wheel speed the rotation alone gives [m/s]
    still = ((speed < settings.v_min) & (turn < settings.v_min)
             & np.all((np.abs(surface) < settings.v_min) | ~np.isfinite(surface), axis=1))
    spin = (speed < turn) & ~still
    masks = [("outside motion", outside), ("encoder gap", gaps_enc & ~outside),
             ("motion gap", gap_m & ~gaps_enc), ("standstill", still & ~outside & ~gap_m),
             ("turning in place", spin & ~outside & ~gap_m)]
    row_bad = np.zeros(len(t_enc), bool)
    excluded: list[Excluded] = []
    for reason, mk in masks:
        excluded += _windows(t_enc, mk & ~row_bad, reason)
        row_bad |= mk
    kept = (~row_bad)[:, None] & ~wheel_slow & np.isfinite(s)
    s = np.where(np.isfinite(omega_f), s, np.nan)
    stats = tuple(_stats(j, s[kept[:, i], i]) for i, j in enumerate(desc.wheel_joints))
    for st in stats:
        if st.samples == 0:
            notes.append(f"{st.joint}: no sample kept (see the excluded windows)")
    excluded.sort(key=lambda e: e.t_from)
    return OfflineSlip(t_enc, s, kept, v_lon, surface, tuple(excluded), stats, offset, src,
                       corr, tuple(notes))
