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
  the speed: ``|v| = sqrt(max(|v_hat|^2 - 2 sigma_v^2, 0))``.  The path length is
  the integral of that speed.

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
    polyline through the used fixes [m], for comparison.
    """

    used: int
    no_fix: int
    too_uncertain: int
    sigma: float
    sigma_source: str
    window: float
    sigma_v: float
    raw_length: float

    def describe(self) -> str:
        """One line."""
        return (f"{self.used} fixes used ({self.no_fix} without a fix, {self.too_uncertain} "
                f"too uncertain rejected); noise {self.sigma:.2f} m ({self.sigma_source}), "
                f"smoothed over {self.window:.1f} s (velocity noise {self.sigma_v:.3f} m/s "
                f"removed); raw polyline {self.raw_length:.1f} m")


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
    speed = np.sqrt(np.maximum(np.nansum(vel**2, axis=1) - 2.0 * sigma_v**2, 0.0))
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
                        sigma_v, raw)
