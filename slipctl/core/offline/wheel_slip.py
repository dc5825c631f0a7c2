"""Per-wheel slip of a whole recording: encoders + body motion, batch and non-causal.

The maths is the live estimator's (:mod:`slipctl.core.control.slip_estimation`) without
its causal filter: the travel velocity of each wheel centre is that of a point
of the rigid body, ``v_i = v + omega x p_i`` (body twist in the base frame,
wheel centre ``p_i`` from the :class:`~slipctl.core.offline.description.RoverDescription`),
projected on the wheel's heading ``(cos delta_i, sin delta_i, 0)`` (``delta_i``
its steering angle, 0 if not steered), plus ``cot(gamma_i)`` times its component
across the heading for a mecanum wheel (rollers at ``gamma_i`` to the axle; the
yaw rate on an effective track for skid steer: :class:`RoverDescription`); the
circumferential speed is
``r_s * omega_i``; the slip is Eq. 3, :func:`slipctl.core.terramechanics.slip.slip_ratio`.

Steps (:func:`estimate_slip`):

1. wheel speeds to rad/s (:class:`~slipctl.core.inputs.wheel_speed.WheelSpeedScale`),
   smoothed by the same centred local line
   (:func:`slipctl.core.offline.trajectory.local_linear`, width ``window``) as the
   motion, so both have the same (zero) phase;
2. the clock offset between the motion and the encoder stamps, unless given:
   the lag that maximises the pooled correlation of ``|r_s * omega_i|`` with
   ``|v_lon,i|`` over the whole run (:mod:`slipctl.core.offline.clock_offset`;
   slip scales the circumferential speed, it does not shift it); not found
   (correlation under 0.8, clocks that do not overlap): no slip, said why;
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
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from slipctl.core.errors import DomainError
from slipctl.core.offline.clock_offset import (
    OffsetFit,
    find_offset,
    overlap_problem,
    pooled_correlation,
)
from slipctl.core.offline.description import RoverDescription
from slipctl.core.offline.trajectory import Motion, local_linear
from slipctl.core.offline.trust import Trust, assess
from slipctl.core.terramechanics.slip import slip_ratio

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

class OfflineSlipError(DomainError):
    """The inputs cannot give a slip estimate (no overlap, bad settings)."""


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
    offset_source: str            # "given" | "estimated" | "assumed 0 (does not matter)"
    offset_correlation: float     # fit of the speeds at that offset [-]
    notes: tuple[str, ...] = field(default_factory=tuple)
    trust: Trust | None = None


def _interp_motion(m: Motion, at: FloatArray) -> tuple[FloatArray, FloatArray]:
    v = np.stack([np.interp(at, m.t, m.v_body[:, k]) for k in range(3)], axis=1)
    w = np.stack([np.interp(at, m.t, m.w_body[:, k]) for k in range(3)], axis=1)
    return v, w


def wheel_travel(v_body: FloatArray, w_body: FloatArray, positions: FloatArray,
                 steering: FloatArray | None = None, cot: FloatArray | None = None
                 ) -> FloatArray:
    """Driven travel velocity (n, k) [m/s] of each wheel centre.

    ``v_i = v + omega x p_i`` (body frame, (n, 3) twist, (k, 3) positions [m]) on the
    heading ``h = (cos delta, sin delta, 0)``, ``steering`` (n, k) [rad] (None: 0),
    plus ``cot_i`` (k,) times its component across the heading (mecanum rollers:
    :meth:`RoverDescription.drive_cotangents`; None: 0, standard wheels).
    """
    vi = v_body[:, None, :] + np.cross(w_body[:, None, :], positions[None, :, :])
    if steering is None:
        v_h, v_l = vi[:, :, 0], vi[:, :, 1]
    else:
        c, s = np.cos(steering), np.sin(steering)
        v_h = vi[:, :, 0] * c + vi[:, :, 1] * s
        v_l = -vi[:, :, 0] * s + vi[:, :, 1] * c
    if cot is None or not np.any(cot):
        return np.asarray(v_h, dtype=float)
    return np.asarray(v_h + np.asarray(cot, float)[None, :] * v_l, dtype=float)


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


def estimate_clock_offset(t_enc: FloatArray, surface: FloatArray, m: Motion,
                          positions: FloatArray, steering: FloatArray | None,
                          max_offset: float, cot: FloatArray | None = None,
                          max_gap: float | None = None) -> OffsetFit:
    """The clock offset (motion clock minus encoder clock) and its fit, by
    :func:`slipctl.core.offline.clock_offset.find_offset` on the pooled correlation
    of ``|v_drive,i|`` with ``|r_s omega_i|`` (``surface`` (n, k) [m/s]).  With
    ``max_gap`` [s], the encoder samples that fall in a motion gap (held poses
    dropped, frames lost) are left out of the score: the motion there is
    interpolated, not measured."""
    mag = np.abs(surface)

    def score(lag: float) -> float:
        at = t_enc + lag
        inside = (at >= m.t[0]) & (at <= m.t[-1])
        if max_gap is not None:
            inside &= ~_motion_gap(m, at, max_gap)
        v, w = _interp_motion(m, at)
        v_lon = np.abs(wheel_travel(v, w, positions, steering, cot))
        v_lon[~inside] = np.nan
        return pooled_correlation(mag, v_lon)

    return find_offset(score, max_offset)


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


#: The slip medians may differ by this much over the offset range for the offset not to
#: matter when it cannot be found [-].
OFFSET_INSENSITIVE = 0.01


def _offset_unobservable(desc: RoverDescription, t_enc: FloatArray, omega: FloatArray,
                         motion: Motion, steering: FloatArray | None,
                         settings: SlipSettings, fit: OffsetFit) -> OfflineSlip:
    """The offset was not found: if the slip medians at the ends and the middle of the
    search range agree within OFFSET_INSENSITIVE (speeds too steady for the offset to
    show, or to matter), the estimate at 0 with that said; else OfflineSlipError."""

    runs = {lag: estimate_slip(desc, t_enc, omega, motion, steering,
                               replace(settings, clock_offset=lag))
            for lag in (-settings.max_offset, 0.0, settings.max_offset)}
    med = np.array([[st.median for st in r.stats] for r in runs.values()])
    spread = float(np.nanmax(np.ptp(med, axis=0))) if np.isfinite(med).any() else math.inf
    if not spread <= OFFSET_INSENSITIVE:
        raise OfflineSlipError(f"no slip: the clock offset between the motion and the "
                               f"encoders is not found: {fit.why}, and it matters (the "
                               f"medians move by {spread:.3f} over that range); give "
                               "--clock-offset SEC if it is known")
    r0 = runs[0.0]
    note = (f"the clock offset is not observable ({fit.why}) and does not matter: the "
            f"medians move by {spread:.4f} at most over +-{settings.max_offset:g} s; "
            "taken as 0")
    return replace(r0, offset_source="assumed 0 (does not matter)",
                   notes=(*r0.notes, note))


def _skid_travel(desc: RoverDescription, v_lon: FloatArray, v: FloatArray, w: FloatArray,
                 pos: FloatArray, steering: FloatArray | None) -> FloatArray:
    """``v_lon`` (n, k) [m/s] with a skid-steer's effective track by curvature: each
    sample's lateral offsets scaled by its own gain (``travel_positions`` scales them
    by one), Eq. 14's ``-yaw_rate * y_i`` term of the forward travel."""
    gain = desc.travel_gain(v[:, 0], w[:, 2])
    if gain is None or steering is not None:
        return v_lon
    return v_lon - w[:, 2:3] * pos[None, :, 1] * (gain[:, None] - 1.0)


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
    # joint speeds of mirrored wheels (axle -y) turned into forward rolling speeds
    omega = omega * desc.spin_signs[None, :]
    rs = desc.shearing_radius
    pos = desc.travel_positions
    cot = desc.drive_cotangents()
    notes: list[str] = []
    gaps_enc = np.zeros(len(t_enc), bool)
    if len(t_enc) > 1:
        big = np.flatnonzero(np.diff(t_enc) > settings.max_gap)
        gaps_enc[big] = True
        gaps_enc[big + 1] = True
    seg = np.concatenate([[0], np.cumsum(np.diff(t_enc) > settings.max_gap)]).astype(np.int64)
    omega_f, _ = local_linear(t_enc, omega, settings.window, seg)
    surface = rs * omega_f
    if not np.any(np.abs(surface[np.isfinite(surface)]) >= settings.v_min):
        raise OfflineSlipError("no slip: the wheels never turn (every |r_s * omega| under "
                               f"{settings.v_min:g} m/s over the run)")
    if settings.clock_offset is not None:
        offset, src = settings.clock_offset, "given"
        fit = estimate_clock_offset(t_enc + offset, surface, motion, pos, steering, 0.0, cot)
        fit = OffsetFit(offset, fit.correlation, float("nan"), True)
    else:
        why = overlap_problem(t_enc, motion, settings.max_offset)
        if why:
            raise OfflineSlipError(f"no slip: {why}; give --clock-offset SEC")
        fit = estimate_clock_offset(t_enc, surface, motion, pos, steering,
                                    settings.max_offset, cot, settings.max_gap)
        if not fit.found:
            return _offset_unobservable(desc, t_enc, omega, motion, steering, settings, fit)
        offset, src = fit.offset, "estimated"
    corr = fit.correlation
    at = t_enc + offset
    outside = (at < motion.t[0]) | (at > motion.t[-1])
    gap_m = _motion_gap(motion, at, settings.max_gap) & ~outside
    v, w = _interp_motion(motion, at)
    v_lon = _skid_travel(desc, wheel_travel(v, w, pos, steering, cot), v, w, pos, steering)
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
    by_reason: dict[str, BoolArray] = {}
    for reason, mk in masks:
        excluded += _windows(t_enc, mk & ~row_bad, reason)
        by_reason[reason] = mk & ~row_bad
        row_bad |= mk
    kept = (~row_bad)[:, None] & ~wheel_slow & np.isfinite(s)
    s = np.where(np.isfinite(omega_f), s, np.nan)
    stats = tuple(_stats(j, s[kept[:, i], i]) for i, j in enumerate(desc.wheel_joints))
    for st in stats:
        if st.samples == 0:
            notes.append(f"{st.joint}: no sample kept (see the excluded windows)")
    excluded.sort(key=lambda e: e.t_from)
    g = motion.glitches
    trust = assess(corr, by_reason, kept, v_lon, surface,
                   np.array([st.median for st in stats]), len(g.jump_times) if g else 0,
                   float(motion.t[-1] - motion.t[0]) / 60.0).named(motion.source)
    return OfflineSlip(t_enc, s, kept, v_lon, surface, tuple(excluded), stats, offset, src,
                       corr, tuple(notes), trust)
