"""A GNSS fix track (sensor_msgs/NavSatFix) as a motion: local plane, noise-aware (no ROS).

* **Local tangent plane**: WGS84 latitude, longitude [deg] and altitude [m] to
  east-north-up [m] about the first usable fix (through ECEF; exact, not a flat
  approximation).
* **Fixes used**: a status below ``STATUS_FIX`` (0: no fix) is rejected; with a
  covariance (``position_covariance_type`` > 0) a fix whose horizontal standard
  deviation exceeds ``max(max_sigma, 5 x the median)`` is rejected, and the rest
  are weighted by it in the noise estimate.  Counts are reported.
* **Noise-aware smoothing**: a raw polyline through noisy fixes is longer than the
  path (each fix's error adds a zig-zag).  The horizontal velocity is the slope of
  the centred local line (:func:`slipctl.core.offline.trajectory.local_linear`)
  over a window chosen from the noise: the position noise ``sigma`` (the fixes'
  covariance, or the scatter about a short local line when there is none) gives a
  slope noise ``sigma_v = sigma sqrt(12 / (rate W^3))``; ``W`` is the smallest
  width (2 .. 30 s) with ``sigma_v`` under a tenth of the typical speed.  The
  remaining slope noise is then measured (even against odd fixes) and taken out of
  the speed: ``|v| = sqrt(max(|v_hat|^2 - 2 sigma_v^2, 0))`` (``GnssTrack.speed_length``).
* **Path length without cut corners**: the length of a smoothed velocity is short
  wherever the heading turns within the window (-3 to -5 % on tracks with corners:
  the window averages velocities of different directions).  Instead each step
  between two fixes is projected on the direction of travel there: the direction of
  the slope of a local line over ``DIRECTION_WINDOW`` x the window (biweight
  weights, so that it turns smoothly), fitted *without the two fixes of the step*,
  so that a fix's noise and the direction it is projected on are independent and
  the noise's projections average to zero (a scalar along the path is not shortened
  by turns).  The step's projection is divided by ``exp(-var / (2 |v|^2))``, the
  mean of ``cos`` of the direction's own noise, and scaled down where the speed is
  under twice its noise (at rest the direction is noise).  The first and last fix
  enter through the local line's value there, not their own noise.  The speed of
  the motion is the projected rate smoothed over the window (its integral kept):
  ``path_length`` of the motion is the projected length.

Units: [s], [m], [m/s]; angles of latitude and longitude [deg].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from slipctl.core.offline.stamps import in_time_order
from slipctl.core.offline.trajectory import Motion, TrajectoryError, local_linear

FloatArray = NDArray[np.float64]

WGS84_A = 6378137.0
WGS84_F = 1.0 / 298.257223563
STATUS_FIX = 0
DIRECTION_WINDOW = 1.33   # the direction's window over the speed's [-]


def enu(lat: FloatArray, lon: FloatArray, alt: FloatArray, origin: tuple[float, float, float]
        ) -> FloatArray:
    """(n, 3) east, north, up [m] of WGS84 points about ``origin`` (lat, lon [deg], alt [m])."""
    e2 = WGS84_F * (2.0 - WGS84_F)

    def ecef(la: FloatArray, lo: FloatArray, h: FloatArray) -> FloatArray:
        la, lo = np.radians(la), np.radians(lo)
        n = WGS84_A / np.sqrt(1.0 - e2 * np.sin(la) ** 2)
        return np.stack([(n + h) * np.cos(la) * np.cos(lo), (n + h) * np.cos(la) * np.sin(lo),
                         (n * (1.0 - e2) + h) * np.sin(la)], axis=-1)

    la0, lo0, h0 = origin
    d = ecef(np.asarray(lat, float), np.asarray(lon, float), np.asarray(alt, float)) - ecef(
        np.array(la0), np.array(lo0), np.array(h0))
    sl, cl = math.sin(math.radians(la0)), math.cos(math.radians(la0))
    so, co = math.sin(math.radians(lo0)), math.cos(math.radians(lo0))
    rot = np.array([[-so, co, 0.0], [-sl * co, -sl * so, cl], [cl * co, cl * so, sl]])
    return np.asarray(d @ rot.T, dtype=float)


@dataclass(frozen=True)
class GnssTrack:
    """What :func:`motion_from_fixes` made of the fixes.

    ``used``/``no_fix``/``too_uncertain``: counts of fixes; ``sigma`` the position
    noise [m] and where it came from; ``window`` the smoothing width [s];
    ``sigma_v`` the measured velocity noise per axis [m/s]; ``raw_length`` the
    polyline through the used fixes [m], and ``speed_length`` the integral of the
    smoothed velocity's noise-corrected length [m] (it cuts corners), for comparison.
    """

    used: int
    no_fix: int
    too_uncertain: int
    sigma: float
    sigma_source: str
    window: float
    sigma_v: float
    raw_length: float
    speed_length: float = math.nan

    def describe(self) -> str:
        """One line."""
        return (f"{self.used} fixes used ({self.no_fix} without a fix, {self.too_uncertain} "
                f"too uncertain rejected); noise {self.sigma:.2f} m ({self.sigma_source}), "
                f"smoothed over {self.window:.1f} s (velocity noise {self.sigma_v:.3f} m/s "
                f"removed); raw polyline {self.raw_length:.1f} m, smoothed speed "
                f"{self.speed_length:.1f} m")


def motion_from_fixes(t: FloatArray, lat: FloatArray, lon: FloatArray, alt: FloatArray,
                      status: FloatArray, cov: FloatArray | None = None,
                      cov_type: FloatArray | None = None, max_sigma: float = 10.0,
                      source: str = "") -> tuple[Motion, GnssTrack]:
    """The motion of a fix track (see the module docstring); TrajectoryError when fewer
    than 10 fixes are usable (said why).  ``cov`` (n, 9) row-major [m^2]."""
    what = source or "fixes"
    t = np.asarray(t, float)
    ok = (np.asarray(status) >= STATUS_FIX) & np.isfinite(lat) & np.isfinite(lon)
    no_fix = int((~ok).sum())
    sig = np.full(len(t), np.nan)
    if cov is not None and cov_type is not None:
        c = np.asarray(cov, float).reshape(len(t), 9)
        known = np.asarray(cov_type) > 0
        sig[known] = np.sqrt(np.maximum(0.5 * (c[known, 0] + c[known, 4]), 0.0))
    has = ok & np.isfinite(sig) & (sig > 0)
    limit = max(max_sigma, 5.0 * float(np.median(sig[has]))) if has.any() else math.inf
    bad_cov = ok & has & (sig > limit)
    ok &= ~bad_cov
    if ok.sum() < 10:
        raise TrajectoryError(f"{what}: {int(ok.sum())} usable fixes of {len(t)} ({no_fix} "
                              f"without a fix, {int(bad_cov.sum())} too uncertain): no track")
    alt0 = np.nan_to_num(np.asarray(alt, float))
    i0 = int(np.flatnonzero(ok)[0])
    p = enu(np.asarray(lat, float)[ok], np.asarray(lon, float)[ok], alt0[ok],
            (float(lat[i0]), float(lon[i0]), float(alt0[i0])))
    tt, (p, s_used) = in_time_order(t[ok], p, sig[ok])
    xy = p[:, :2]
    dt = float(np.median(np.diff(tt)))
    rate = 1.0 / max(dt, 1e-6)
    if np.isfinite(s_used).any():
        sigma, src = float(np.nanmedian(s_used)), "fix covariance"
    else:
        val, _ = local_linear(tt, xy, max(5.0 * dt, 1.0))
        sigma, src = float(np.sqrt(np.mean((xy - val) ** 2))), "scatter about local lines"
    _, v_long = local_linear(tt, xy, 30.0)
    typ = float(np.nanmedian(np.linalg.norm(v_long, axis=1)))
    v_goal = max(0.1 * typ, 0.02)
    window = float(np.clip((12.0 * sigma**2 / (rate * v_goal**2)) ** (1.0 / 3.0), 2.0, 30.0))
    pos, vel = local_linear(tt, xy, window)
    _, ve = local_linear(tt[0::2], xy[0::2], window)
    _, vo = local_linear(tt[1::2], xy[1::2], window)
    k = min(len(ve), len(vo))
    d = (ve[:k] - vo[:k])
    d = d[np.all(np.isfinite(d), axis=1)]
    sigma_v = math.sqrt(float(np.mean(d**2)) / 4.0) if len(d) else 0.0
    speed_abs = np.sqrt(np.maximum(np.nansum(vel**2, axis=1) - 2.0 * sigma_v**2, 0.0))
    speed_length = float(np.sum(0.5 * (speed_abs[1:] + speed_abs[:-1]) * np.diff(tt)))
    speed = projected_speed(tt, xy, window, sigma)
    raw = float(np.sum(np.linalg.norm(np.diff(xy, axis=0), axis=1)))
    heading = np.arctan2(vel[:, 1], vel[:, 0])
    v_body = np.stack([speed, np.zeros_like(speed), np.zeros_like(speed)], axis=1)
    R = np.zeros((len(tt), 3, 3))
    R[:, 0, 0], R[:, 0, 1] = np.cos(heading), -np.sin(heading)
    R[:, 1, 0], R[:, 1, 1] = np.sin(heading), np.cos(heading)
    R[:, 2, 2] = 1.0
    position = np.concatenate([pos, p[:, 2:3]], axis=1)
    m = Motion(tt, v_body, np.zeros_like(v_body), position, R, np.zeros(len(tt), np.int64),
               None, what, None, speed)
    return m, GnssTrack(len(tt), no_fix, int(bad_cov.sum()), sigma, src, window,
                        sigma_v, raw, speed_length)


def _biweight_line(t: FloatArray, y: FloatArray, at: FloatArray, base: NDArray[np.int64],
                   half: float, skip: tuple[int, ...] = ()
                   ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(value (k, m), slope (k, m), slope variance per unit noise variance (k,)) of the
    biweight-weighted local line at times ``at`` [s] through the samples
    ``base + j`` within ``half`` [s], leaving out the offsets ``j`` in ``skip``."""
    n = len(t)
    reach = int(np.max(np.searchsorted(t, t + half) - np.arange(n))) + 2
    k = len(at)
    s0, s1, s2 = np.zeros(k), np.zeros(k), np.zeros(k)
    q0, q1, q2 = np.zeros(k), np.zeros(k), np.zeros(k)
    sy, sty = np.zeros((k, y.shape[1])), np.zeros((k, y.shape[1]))
    for j in range(-reach, reach + 2):
        if j in skip:
            continue
        idx = base + j
        inside = (idx >= 0) & (idx < n)
        idx = np.clip(idx, 0, n - 1)
        tau = t[idx] - at
        w = np.where(inside & (np.abs(tau) < half), (1.0 - (tau / half) ** 2) ** 2, 0.0)
        s0 += w
        s1 += w * tau
        s2 += w * tau**2
        q0 += w * w
        q1 += w * w * tau
        q2 += w * w * tau**2
        sy += w[:, None] * y[idx]
        sty += (w * tau)[:, None] * y[idx]
    den = np.where(s0 * s2 - s1**2 > 0.0, s0 * s2 - s1**2, np.nan)
    slope = (s0[:, None] * sty - s1[:, None] * sy) / den[:, None]
    value = (s2[:, None] * sy - s1[:, None] * sty) / den[:, None]
    var = (s0**2 * q2 - 2.0 * s0 * s1 * q1 + s1**2 * q0) / den**2
    return value, slope, var


def projected_speed(t: FloatArray, xy: FloatArray, window: float, sigma: float) -> FloatArray:
    """Speed along the path [m/s] at each fix of a track ``xy`` (n, 2) [m] at times
    ``t`` [s] with white noise ``sigma`` [m] per axis: each step projected on the
    direction of travel fitted without its own fixes (the module docstring); smoothed
    over ``window`` [s], its integral over the track the projected length [m]."""
    n = len(t)
    if n < 3:
        return np.zeros(n)
    half = 0.5 * DIRECTION_WINDOW * window
    steps = np.arange(n - 1)
    mid = 0.5 * (t[1:] + t[:-1])
    _, slope, var = _biweight_line(t, xy, mid, steps, half, skip=(0, 1))
    norm = np.linalg.norm(slope, axis=1)
    ok = np.isfinite(norm) & (norm > 0.0)
    u = np.where(ok[:, None], slope / np.where(ok, norm, 1.0)[:, None], 0.0)
    var_v = np.where(ok, var * sigma**2, np.inf)
    v2 = np.maximum(norm**2 - 2.0 * var_v, 0.0)
    lost = np.exp(-0.5 * var_v / np.maximum(v2, 1e-12))      # E[cos] of the direction noise
    gate = np.clip(v2 / (4.0 * var_v), 0.0, 1.0)              # at rest: the direction is noise
    step = np.sum(np.diff(xy, axis=0) * u, axis=1) / np.maximum(lost, 0.5) * gate
    ends, _, _ = _biweight_line(t, xy, t[[0, -1]], np.array([0, n - 1]), 0.5 * window)
    if ok[0] and np.all(np.isfinite(ends[0])):
        step[0] += float((xy[0] - ends[0]) @ u[0])
    if ok[-1] and np.all(np.isfinite(ends[1])):
        step[-1] -= float((xy[-1] - ends[1]) @ u[-1])
    smooth, _, _ = _biweight_line(mid, (step / np.diff(t))[:, None], t,
                                  np.searchsorted(mid, t), 0.5 * window)
    out = smooth[:, 0]
    # the smoothed rate's integral, scaled to the projected length exactly
    total = float(np.sum(step))
    got = float(np.sum(0.5 * (out[1:] + out[:-1]) * np.diff(t)))
    return out * (total / got) if got > 0.0 and np.all(np.isfinite(out)) else out
