"""Body motion from recorded poses or twists, offline (non-causal, batch; no ROS).

For the bag tools: a whole recording is at hand, so the filters are centred
(zero phase) instead of the live estimator's causal low-pass.

* :func:`local_linear`: at each sample, the least-squares straight line through
  the samples within ``+- window/2`` [s] (same segment only); its value smooths,
  its slope differentiates.  Exact for linear signals, unbiased for quadratic
  ones at the window centre; a centred moving average for uniform sampling.
* :func:`find_glitches` (motion capture): a sample is rejected when it lies
  farther than ``max(n_sigma * scale, min_jump)`` from the running median of
  ``+- median_window`` [s] of samples (a Hampel filter; ``scale`` = 1.4826 x the
  median residual of the whole track); the same for the attitude (angle to the
  running component-wise median quaternion, ``min_angle``).  Between the kept
  samples, a jump that persists (the tracker re-initialised) splits the track,
  and each segment is differentiated on its own.  A jump must be real on three
  counts: the step is faster than ``max_speed`` [m/s] (``max_rate`` [rad/s]),
  longer than the track's noise floor ``max(n_sigma * scale, min_jump)``
  (``min_angle``), and it persists over a window: the local lines through the
  ``jump_window`` [s] of samples before and after it, both evaluated at the step,
  are farther apart than that floor.  So a 0.1 mm step over 6 us (two samples
  delivered together) is not a jump, nor is one noisy sample.
* held poses (motion capture repeating its last pose with fresh stamps,
  :mod:`slipctl.core.inputs.holds`) are dropped before the glitch filter.
* :func:`motion_from_poses`: velocity = slope of the local line through the kept
  positions, attitude = the local line's value of the rotation matrix entries
  made orthonormal again, body angular velocity = vee(R^T dR/dt).
* :func:`path_length`: the length of the (smoothed) track between two times,
  or the integral of the speed where only twists were recorded.

Units: time [s], positions [m], velocities [m/s], angular velocities [rad/s].
Rotations: :mod:`slipctl.core.kinematics.rotations` (R = base -> world).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import NDArray

from slipctl.core.errors import DomainError
from slipctl.core.inputs.holds import HoldRule, Holds, find_holds
from slipctl.core.offline.series import integrate
from slipctl.core.offline.stamps import StampStats, in_time_order, stamp_stats

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


class TrajectoryError(DomainError):
    """Motion samples that cannot give a trajectory (too few, not increasing in time)."""


def check_times(t: FloatArray, what: str) -> None:
    """Raise TrajectoryError unless ``t`` is finite and strictly increasing."""
    if t.size < 2:
        raise TrajectoryError(f"{what}: {t.size} samples, need at least 2")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0.0):
        k = int(np.argmax(np.diff(t) <= 0.0)) if np.all(np.isfinite(t)) else -1
        raise TrajectoryError(f"{what}: sample times are not strictly increasing"
                              + (f" (t[{k}] = {t[k]:.6f} s, t[{k + 1}] = {t[k + 1]:.6f} s)"
                                 if k >= 0 else " (non-finite times)"))


def local_linear(t: FloatArray, y: FloatArray, window: float,
                 segments: NDArray[np.int64] | None = None) -> tuple[FloatArray, FloatArray]:
    """(value, slope) of the centred local least-squares line at every sample.

    Parameters
    ----------
    t : (n,) strictly increasing times [s].
    y : (n,) or (n, m) samples.
    window : full window width [s]; 0 gives the samples themselves and the slope of
        the central difference.
    segments : (n,) segment id per sample (non-decreasing); windows do not cross
        segments.  None: one segment.

    Returns NaN slopes where a window holds fewer than two samples.
    """
    tt = np.asarray(t, float)
    yy = np.asarray(y, float)
    flat = yy.reshape(len(tt), -1)
    seg = np.zeros(len(tt), np.int64) if segments is None else np.asarray(segments)
    val = np.full_like(flat, np.nan)
    slope = np.full_like(flat, np.nan)
    bounds = np.flatnonzero(np.diff(seg)) + 1
    for a, b in zip(np.r_[0, bounds], np.r_[bounds, len(tt)], strict=True):
        v, s = _fit(tt[a:b], flat[a:b], window)
        val[a:b], slope[a:b] = v, s
    return val.reshape(yy.shape), slope.reshape(yy.shape)


def _fit(t: FloatArray, y: FloatArray, window: float) -> tuple[FloatArray, FloatArray]:
    n = len(t)
    if n == 1:
        return y.copy(), np.full_like(y, np.nan)
    if window <= 0.0:
        return y.copy(), np.gradient(y, t, axis=0)
    tc = t - t.mean()
    lo = np.searchsorted(tc, tc - window / 2, side="left")
    hi = np.searchsorted(tc, tc + window / 2, side="right")

    def csum(a: FloatArray) -> FloatArray:
        return np.concatenate([np.zeros((1, *a.shape[1:])), np.cumsum(a, axis=0)])

    s1 = (hi - lo).astype(float)
    st = csum(tc)
    stt = csum(tc * tc)
    sy = csum(y)
    sty = csum(tc[:, None] * y)
    St, Stt = st[hi] - st[lo], stt[hi] - stt[lo]
    Sy, Sty = sy[hi] - sy[lo], sty[hi] - sty[lo]
    mt = St / s1
    var = Stt / s1 - mt * mt
    my = Sy / s1[:, None]
    cov = Sty / s1[:, None] - mt[:, None] * my
    ok = var > 1e-12 * max(window * window, 1e-12)
    with np.errstate(invalid="ignore", divide="ignore"):
        b = np.where(ok[:, None], cov / np.where(ok, var, 1.0)[:, None], np.nan)
    value = np.where(ok[:, None], my + b * (tc - mt)[:, None], y)
    # the line's slope is the derivative at the window's mean time, not at the sample
    # where the window is lopsided by a sample or two (rounding, jitter): move it there
    # with the slope's own rate of change (second order: exact for parabolas), measured
    # between the windows a quarter window before and after.  Not where a window is
    # lopsided by more than window / 20 (a hole in the track: held poses dropped, lost
    # frames; the track's ends): there two nearby windows differ by a few samples and
    # the ratio of their slopes' and mean times' differences is noise (0.3 m/s seen
    # beside a 0.13 s hold); the slope stays that at the mean time, off by at most
    # acceleration x window / 2
    if n >= 3:
        a2 = np.searchsorted(tc, tc - window / 4, side="left")
        b2 = np.minimum(np.searchsorted(tc, tc + window / 4, side="right") - 1, n - 1)
        dm = mt[b2] - mt[a2]
        good = dm > 1e-3 * window
        db = np.where(good[:, None], (b[b2] - b[a2]) / np.where(good, dm, 1.0)[:, None], 0.0)
        lop = tc - mt
        b = b + np.nan_to_num(db) * np.where(np.abs(lop) < window / 20, lop, 0.0)[:, None]
    return value, b


@dataclass(frozen=True)
class GlitchFilter:
    """Outlier rejection settings for motion capture (see the module docstring)."""

    median_window: float = 0.05   # half width of the running median [s]
    n_sigma: float = 6.0          # rejection threshold in robust standard deviations [-]
    min_jump: float = 0.02        # never reject closer than this to the median [m]
    min_angle: float = 0.1        # the same for the attitude [rad]
    max_speed: float = 3.0        # a faster step between kept samples is a jump [m/s]
    max_rate: float = 10.0        # a faster attitude step is a jump [rad/s]
    jump_window: float = 0.1      # a jump must persist over this much track each side [s]


@dataclass(frozen=True)
class Glitches:
    """What :func:`find_glitches` found: rejected samples and persistent jumps."""

    rejected: BoolArray                      # (n,) True: sample dropped
    rejected_times: tuple[float, ...] = ()   # [s]
    jump_times: tuple[float, ...] = ()       # [s], time of the first sample after a jump

    @property
    def count(self) -> int:
        """Rejected samples plus jumps."""
        return len(self.rejected_times) + len(self.jump_times)

    def describe(self) -> str:
        """One line: how many, and when (the first few)."""
        if not self.count:
            return "no glitches"
        parts = []
        if self.rejected_times:
            parts.append(f"{len(self.rejected_times)} outlier samples rejected (t = "
                         + ", ".join(f"{x:.3f}" for x in self.rejected_times[:5])
                         + (" ..." if len(self.rejected_times) > 5 else "") + " s)")
        if self.jump_times:
            parts.append(f"{len(self.jump_times)} persistent jumps (track split at t = "
                         + ", ".join(f"{x:.3f}" for x in self.jump_times[:5])
                         + (" ..." if len(self.jump_times) > 5 else "") + " s)")
        return "; ".join(parts)


def _hampel(t: FloatArray, y: FloatArray, half: float) -> FloatArray:
    """Running median (n, m) over +- ``half`` [s] of samples (by the median sample period)."""
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    k = int(max(2, round(half / max(dt, 1e-9))))
    if len(t) < 2 * k + 1:
        return np.median(y, axis=0, keepdims=True).repeat(len(t), axis=0)
    pad = np.pad(y, ((k, k), (0, 0)), mode="edge")
    return np.median(sliding_window_view(pad, 2 * k + 1, axis=0), axis=-1)


def continuous_quaternions(q: FloatArray) -> FloatArray:
    """(n, 4) unit quaternions (x, y, z, w) with signs flipped so neighbours agree."""
    qq = np.asarray(q, float) / np.linalg.norm(q, axis=1, keepdims=True)
    sign = np.ones(len(qq))
    for i in range(1, len(qq)):
        sign[i] = sign[i - 1] * (1.0 if float(qq[i] @ qq[i - 1]) >= 0.0 else -1.0)
    return np.asarray(qq * sign[:, None], dtype=float)


def _side(t: FloatArray, y: FloatArray, at: float) -> FloatArray:
    """The least-squares line through the samples ``(t, y)`` evaluated at ``at``
    (their mean for one sample or no time spread)."""
    if len(t) < 2 or float(np.ptp(t)) < 1e-9:
        return np.asarray(y.mean(axis=0), dtype=float)
    tc = t - t.mean()
    b = (tc @ (y - y.mean(axis=0))) / float(tc @ tc)
    return np.asarray(y.mean(axis=0) + b * (at - t.mean()), dtype=float)


def _persistent(t: FloatArray, y: FloatArray, cand: BoolArray, floor: float,
                window: float, angle: bool = False) -> BoolArray:
    """Which candidate steps ``cand`` (n - 1,) between samples persist: the lines
    through ``window`` [s] of samples before and after the step, at the step's mid
    time, differ by more than ``floor`` (distance [m], or the angle [rad] between
    quaternions when ``angle``)."""
    out = np.zeros(len(cand), bool)
    for i in np.flatnonzero(cand):
        mid = 0.5 * (t[i] + t[i + 1])
        a = int(np.searchsorted(t, t[i] - window, side="left"))
        b = int(np.searchsorted(t, t[i + 1] + window, side="right"))
        before = _side(t[a:i + 1], y[a:i + 1], mid)
        after = _side(t[i + 1:b], y[i + 1:b], mid)
        if angle:
            c = abs(float(before @ after)) / float(np.linalg.norm(before)
                                                   * np.linalg.norm(after))
            d = 2.0 * math.acos(min(1.0, c))
        else:
            d = float(np.linalg.norm(after - before))
        out[i] = d > floor
    return out


def find_glitches(t: FloatArray, p: FloatArray, q: FloatArray | None,
                  f: GlitchFilter = GlitchFilter()) -> tuple[Glitches, NDArray[np.int64]]:
    """Outliers and jumps of a pose track; returns (glitches, segment id per kept sample)."""
    res = np.linalg.norm(p - _hampel(t, p, f.median_window), axis=1)
    scale = 1.4826 * float(np.median(res))
    bad = res > max(f.n_sigma * scale, f.min_jump)
    if q is not None:
        qc = continuous_quaternions(q)
        med = _hampel(t, qc, f.median_window)
        med /= np.linalg.norm(med, axis=1, keepdims=True)
        ang = 2.0 * np.arccos(np.clip(np.abs(np.sum(qc * med, axis=1)), 0.0, 1.0))
        a_scale = 1.4826 * float(np.median(ang))
        bad |= ang > max(f.n_sigma * a_scale, f.min_angle)
    keep = ~bad
    tk, pk = t[keep], p[keep]
    dt = np.diff(tk)
    floor = max(f.n_sigma * scale, f.min_jump)
    step = np.linalg.norm(np.diff(pk, axis=0), axis=1)
    jump = _persistent(tk, pk, (step > f.max_speed * dt) & (step > floor), floor,
                       f.jump_window)
    if q is not None and len(tk) > 1:
        qk = continuous_quaternions(q[keep])
        da = 2.0 * np.arccos(np.clip(np.abs(np.sum(qk[1:] * qk[:-1], axis=1)), 0.0, 1.0))
        a_floor = max(f.n_sigma * a_scale, f.min_angle)
        jump |= _persistent(tk, qk, (da > f.max_rate * dt) & (da > a_floor), a_floor,
                            f.jump_window, angle=True)
    seg = np.concatenate([[0], np.cumsum(jump)]).astype(np.int64)
    return Glitches(bad, tuple(float(x) for x in t[bad]),
                    tuple(float(x) for x in tk[1:][jump])), seg


@dataclass(frozen=True)
class Motion:
    """A body trajectory sampled at ``t`` (only kept samples).

    ``position`` (n, 3) [m] and ``R`` (n, 3, 3) are None when only twists were
    recorded; ``v_body``/``w_body`` (n, 3) are the body-frame twist [m/s], [rad/s];
    ``segment`` splits the track at jumps; ``glitches`` refers to the raw samples.
    """

    t: FloatArray
    v_body: FloatArray
    w_body: FloatArray
    position: FloatArray | None = None
    R: FloatArray | None = None
    segment: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    glitches: Glitches | None = None
    source: str = ""
    timing: StampStats | None = None
    speed: FloatArray | None = None       # (n,) noise-corrected path speed [m/s] (GNSS)
    holds: Holds | None = None            # held poses dropped (of the time-ordered samples)

    def segments(self) -> NDArray[np.int64]:
        """Segment id per sample (zeros if the track was never split)."""
        return self.segment if len(self.segment) == len(self.t) else np.zeros(
            len(self.t), np.int64)


def rotations(q: FloatArray) -> FloatArray:
    """(n, 3, 3) rotation matrices of (n, 4) quaternions (x, y, z, w), normalised."""
    # imported here: the compiled quaternion kernel costs a second to load, which
    # twist-only analyses (our own bags' summary) need not pay
    from slipctl.core.kinematics.rotations import rotation_from_quaternion

    return np.stack([rotation_from_quaternion(*row) for row in np.asarray(q, float)])


def _orthonormal(M: FloatArray) -> FloatArray:
    u, _, vt = np.linalg.svd(M)
    d = np.sign(np.linalg.det(u @ vt))
    u[:, :, 2] *= d[:, None]
    return np.asarray(u @ vt, dtype=float)


def _check_velocity(t: FloatArray, p: FloatArray, vel: FloatArray, window: float,
                    what: str, seg: NDArray[np.int64]) -> None:
    """TrajectoryError when the track is too sparse or too noisy for a velocity over
    local lines ``window`` [s] wide.  The velocity noise is measured, not modelled:
    the slopes through the even and through the odd samples differ by noise alone,
    each half carrying twice the variance of the whole (per axis: var(diff) / 4)."""
    speed = np.linalg.norm(vel, axis=1)
    if np.mean(~np.isfinite(speed)) > 0.5:
        raise TrajectoryError(
            f"{what}: too sparse for a velocity: median interval "
            f"{float(np.median(np.diff(t))):.3f} s, most {window:g} s windows hold under 2 "
            "samples (widen --window)")
    if len(t) < 20 or window <= 0.0:
        return
    _, ve = local_linear(t[0::2], p[0::2], window, seg[0::2])
    _, vo = local_linear(t[1::2], p[1::2], window, seg[1::2])
    k = min(len(ve), len(vo))
    d = ve[:k] - vo[:k]
    ok = np.all(np.isfinite(d), axis=1)
    if ok.sum() < 10:
        return
    sigma_v = math.sqrt(float(np.mean(d[ok] ** 2)) / 4.0)      # per axis [m/s]
    signal = math.sqrt(max(float(np.nanmean(speed**2)) - 3.0 * sigma_v**2, 0.0))
    if sigma_v > max(0.5 * signal, 0.02):
        raise TrajectoryError(
            f"{what}: too noisy for a velocity: the velocity noise is {sigma_v:.3g} m/s "
            f"over {window:g} s windows, against an RMS speed of {signal:.3g} m/s "
            "(widen --window)")


def motion_from_poses(t: FloatArray, p: FloatArray, q: FloatArray, window: float = 0.2,
                      glitch: GlitchFilter | None = GlitchFilter(), source: str = "",
                      holds: HoldRule | None = HoldRule()) -> Motion:
    """Differentiate a pose track (motion capture, PoseStamped, TransformStamped).

    ``t`` (n,) [s] as recorded: out of order and repeated stamps are allowed (sorted,
    repeats merged; counted in ``Motion.timing``).  Held poses (the same pose repeated
    with fresh stamps, :mod:`slipctl.core.inputs.holds`) are dropped before the
    glitch filter, so the catch-up after a hold is continuous motion; ``holds`` None
    keeps them.  ``window`` [s] is the local-line width; ``glitch`` None keeps every
    sample.  Raises TrajectoryError for fewer than 3 distinct stamps, HoldError
    (a DomainError) when holds cover more than ``holds.max_fraction`` of the track.
    """
    timing = stamp_stats(np.asarray(t, float))
    order = np.argsort(np.asarray(t, float), kind="stable")
    qs = continuous_quaternions(np.asarray(q, float)[order])
    t, (p, q) = in_time_order(np.asarray(t, float)[order], np.asarray(p, float)[order], qs)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    check_times(t, source or "poses")
    held = None
    if holds is not None:
        held = find_holds(t, p, q, holds)
        holds.check(held, source or "poses")
        fresh = ~held.held
        t, p, q = t[fresh], p[fresh], q[fresh]
    if glitch is not None:
        g, seg = find_glitches(t, p, q, glitch)
        keep = ~g.rejected
    else:
        g, seg, keep = None, np.zeros(len(t), np.int64), np.ones(len(t), bool)
    t, p, q = t[keep], p[keep], q[keep]
    if len(t) < 3:
        raise TrajectoryError(f"{source or 'poses'}: {len(t)} usable samples")
    pos, vel = local_linear(t, p, window, seg)
    _check_velocity(t, p, vel, window, source or "poses", seg)
    Rs = rotations(q)
    Rf, Rdot = local_linear(t, Rs.reshape(len(t), 9), window, seg)
    R = _orthonormal(Rf.reshape(-1, 3, 3))
    W = np.einsum("nji,njk->nik", R, Rdot.reshape(-1, 3, 3))   # R^T dR/dt
    w_body = 0.5 * np.stack([W[:, 2, 1] - W[:, 1, 2], W[:, 0, 2] - W[:, 2, 0],
                             W[:, 1, 0] - W[:, 0, 1]], axis=1)
    v_body = np.einsum("nji,nj->ni", R, vel)
    return Motion(t, v_body, w_body, pos, R, seg, g, source, timing, holds=held)


def motion_from_twists(t: FloatArray, v_body: FloatArray, w_body: FloatArray,
                       position: FloatArray | None = None, q: FloatArray | None = None,
                       source: str = "") -> Motion:
    """A trajectory from recorded body twists (Odometry, TwistStamped), with the
    recorded positions and attitudes where the message has them (Odometry)."""
    t = np.asarray(t, float)
    check_times(t, source or "twists")
    return Motion(t, np.asarray(v_body, float), np.asarray(w_body, float),
                  None if position is None else np.asarray(position, float),
                  None if q is None else rotations(q), np.zeros(len(t), np.int64), None,
                  source)


def path_length(m: Motion, t0: float, t1: float) -> float:
    """Length of the track over [t0, t1] [m]: the integral of the noise-corrected
    speed where the motion has one (GNSS), the polyline of the positions (jumps
    excluded), else the integral of the body speed |v| when only twists exist."""
    if t1 <= t0:
        return 0.0
    if m.speed is not None:
        return integrate(m.t, m.speed, t0, t1)
    if m.position is None:
        return integrate(m.t, np.linalg.norm(m.v_body, axis=1), t0, t1)
    seg = m.segments()
    total = 0.0
    for s in np.unique(seg):
        idx = np.flatnonzero(seg == s)
        ts, ps = m.t[idx], m.position[idx]
        a, b = max(t0, float(ts[0])), min(t1, float(ts[-1]))
        if b <= a:
            continue
        inside = (ts > a) & (ts < b)
        ends = np.stack([np.array([np.interp(x, ts, ps[:, k]) for k in range(3)])
                         for x in (a, b)])
        pts = np.concatenate([ends[:1], ps[inside], ends[1:]])
        total += float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
    return total
