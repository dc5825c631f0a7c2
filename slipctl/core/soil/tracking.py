"""The ``soil_estimator`` node's logic between its subscriptions and publishers (no ROS).

:class:`SoilTracker` takes, at each slip estimate (the ``slip_estimator``'s own
:class:`~slipctl.core.control.slip_tracking.SlipTracker` run over the same odometry and
joint states), the odometry sample it was made at and the wheel efforts nearest its
stamp, and holds an instant in a :class:`~slipctl.core.soil.live.LiveSoilEstimator` as
``bag soil`` would use it:

* the torque is the effort [N*m] signed by the wheel's surface speed (positive drives
  the wheel in its direction of travel; the live slip's wheel speeds are already in the
  wheel-heading sense);
* the slope is the body's uphill pitch (:func:`slipctl.core.soil.loads.slope_of`);
  instants pitching faster than ``max_pitch_rate`` are held but not fitted (not
  quasi-static; ``bag soil``'s rule, applied when a window is taken: the central
  difference of the held slopes, so an instant is judged with its successor; counted
  in ``unsteady``), nor wheels at standstill (the slip rule's ``valid``);
* the distance driven is the integral of the body's planar speed (the distance
  window);
* at most one instant per ``sample_period`` [s] (default 0: every estimate; the fit's
  cost grows with the instants held, 2.8-3.7 s for the 5400 of a 60 s climb at 100 Hz
  with the loads of axle slips within 0.002 shared; thinning to 10 Hz moved phi from
  +4 % to +9 % on that climb with 3 % effort noise).

:meth:`SoilTracker.reserve` is each wheel's traction reserve at the latest instant on
a soil, :func:`traction_status` and :func:`soil_status` the /diagnostics rules.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipctl.core.health import Level
from slipctl.core.rover.params import SoilParams
from slipctl.core.soil.live import LiveEstimate, LiveSoilEstimator, traction_reserve
from slipctl.core.soil.loads import slope_of
from slipctl.core.validation import bounded, check_bounds

FloatArray = NDArray[np.float64]

#: Largest body pitch rate of an instant the fit uses [rad/s] (``bag soil``'s rule too):
#: the loads are quasi-static, and the slip lags where the pitch changes (a slope's foot).
MAX_PITCH_RATE = math.radians(1.0)
#: Largest rate of a suspension joint (El-Dorado II's rockers) of an instant the fit uses
#: [rad/s] (``bag soil``'s rule; the live node does not apply it yet).  A rocker turning
#: turns its wheels with it: the encoders see the wheel's spin relative to the rocker and
#: the slip rules the body's motion, so both miss the wheels' own motion over the bumps.
#: On ``random_rough`` the slips' error against the simulator's true slips is 0.032 RMS
#: over every kept sample, 0.009 with the rockers slower than this, and the true soil's
#: torque misfit (no noise, the planar loads) 11.7 % against 5.4 % (5664 of 10580 wheel
#: samples kept).
MAX_SUSPENSION_RATE = 0.01


@dataclass(frozen=True)
class TrackingSettings:
    """How instants are taken (module docstring; each field's description: ``bounded``)."""

    sample_period: float = bounded(0.0, "the soil fit holds at most one instant per this "
                                   "[s]", lo=0.0, hi=60.0)
    max_pitch_rate: float = bounded(MAX_PITCH_RATE, "instants pitching faster than this "
                                    "[rad/s] are not held (not quasi-static)", lo=0.0,
                                    hi=10.0, lo_open=True)

    def __post_init__(self) -> None:
        check_bounds(self, "soil_estimator")


class SoilTracker:
    """Instants for ``estimator`` from the live slip estimates (module docstring)."""

    def __init__(self, estimator: LiveSoilEstimator,
                 settings: TrackingSettings | None = None) -> None:
        self.estimator = estimator
        self.settings = settings or TrackingSettings()
        estimator.max_pitch_rate = self.settings.max_pitch_rate
        self.distance = 0.0                       # [m]
        self.changes = 0                          # soil changes seen
        self._last: tuple[float, float] | None = None       # (stamp, slope)
        self._held_at = -math.inf
        self.latest: tuple[float, FloatArray, NDArray[np.bool_]] | None = None

    def add(self, stamp: float, R: ArrayLike, v_body: Sequence[float], slip: ArrayLike,
            surface_speed: ArrayLike, valid: ArrayLike, effort: ArrayLike,
            w_body: ArrayLike | None = None) -> bool:
        """One slip estimate at odometry ``stamp`` [s] with attitude ``R`` (3, 3)
        base_link -> odom, body velocity [m/s], per wheel slip [-], surface speed [m/s],
        validity and effort [N*m]; ``w_body``: the body's angular velocity [rad/s] (with
        ``R`` and the velocity the rough-ground rule's odometry, the joint samples
        :meth:`LiveSoilEstimator.add_joints`'; None: not held); whether an instant was
        held."""
        slope = float(slope_of(np.asarray(R, float).reshape(1, 3, 3))[0])
        s = np.asarray(slip, float).ravel()
        ok = np.asarray(valid, bool).ravel()
        if self._last is not None and stamp > self._last[0]:
            dt = stamp - self._last[0]
            if dt < 1.0 and math.isfinite(v_body[0]) and math.isfinite(v_body[1]):
                self.distance += math.hypot(v_body[0], v_body[1]) * dt
        self._last = (stamp, slope)
        self.latest = (slope, s, ok)
        if stamp - self._held_at < self.settings.sample_period:
            return False
        torque = np.asarray(effort, float).ravel() * np.sign(np.asarray(surface_speed,
                                                                        float).ravel())
        motion = None if w_body is None else (R, v_body, w_body)
        held = self.estimator.add(stamp, slope, s, torque, ok, self.distance, motion)
        if held:
            self._held_at = stamp
        return held

    @property
    def unsteady(self) -> int:
        """Instants of the last window taken not fitted for pitching faster than
        ``max_pitch_rate`` [-]."""
        return self.estimator.unsteady

    def soil_changed(self, est: LiveEstimate) -> float | None:
        """Whether the soil of ``est`` (identified) misfits the last ``change_distance``
        by more than ``change_misfit``: then the instants before them are forgotten and
        the misfit [-] is returned (None: no change seen, or nothing to judge)."""
        cfg = self.estimator.settings
        if not est.identified:
            return None
        recent = self.estimator.recent(cfg.change_distance)
        if recent is None or np.count_nonzero(recent.kept) < cfg.min_instants:
            return None
        misfit = self.estimator.misfit(recent, est.soil)
        if not misfit > cfg.change_misfit:
            return None
        self.estimator.keep_recent(self.since_change(est.soil))
        self.changes += 1
        return misfit

    def since_change(self, soil: SoilParams) -> float:
        """How far back [m] from the newest instant ``soil`` (the soil identified before
        a change) misfits the torques: the window's stretches of ``change_distance / 3``
        walked back from the newest while each misfits by more than ``change_misfit``
        (stretches with no kept wheel pass); at least ``change_distance``.  The instants
        on the new soil that came before the last ``change_distance`` (a slope's run-up,
        other loads and slips) are kept: they are what separates cohesion from friction
        on a climb at one slip pair."""
        cfg = self.estimator.settings
        drive = self.estimator.recent(math.inf)
        if drive is None or drive.distance is None:
            return cfg.change_distance
        d = drive.distance
        step = cfg.change_distance / 3.0
        back = 0.0
        while back < float(d[-1] - d[0]):
            rows = (d <= d[-1] - back) & (d > d[-1] - back - step)
            if np.any(drive.kept[rows]):
                part = drive.rows(rows)
                if not self.estimator.misfit(part, soil) > cfg.change_misfit:
                    break
            back += step
        return max(back, cfg.change_distance)

    def after_change(self, est: LiveEstimate) -> LiveEstimate:
        """``est``, or "not identifiable yet" with the prior when :meth:`soil_changed`
        finds the soil changed (a fit of the older window finishing later is judged
        again at the next call)."""
        misfit = self.soil_changed(est)
        if misfit is None:
            return est
        e = self.estimator
        return LiveEstimate(False, e.prior, None, f"soil change at {self.distance:.2f} m: "
                            f"the soil identified misfits the last "
                            f"{e.settings.change_distance:g} m by {100 * misfit:.0f} %; "
                            "the instants before them forgotten", e.instants, e.ignored)

    def reserve(self, soil: SoilParams) -> FloatArray:
        """Each wheel's traction reserve [-] at the latest instant on ``soil`` (NaN at
        standstill or before any instant)."""
        n = len(self.estimator.joints)
        if self.latest is None:
            return np.full(n, np.nan)
        slope, s, ok = self.latest
        slip = np.where(ok, s, np.nan)
        if not np.any(np.isfinite(slip)):
            return np.full(n, np.nan)
        fill = np.where(np.isfinite(slip), slip, np.nanmean(slip))
        W = self.estimator.wheel_loads(slope, fill, soil)
        return traction_reserve(self.estimator.wheel, soil, slip, W)


def traction_status(joints: Sequence[str], reserve: ArrayLike, warn_below: float,
                    soil_known: bool) -> tuple[Level, str]:
    """/diagnostics level and message of the traction reserves [-] (WARN: a wheel under
    ``warn_below``); ``soil_known``: on the identified soil, else the rover file's."""
    r = np.asarray(reserve, float).ravel()
    on = "identified soil" if soil_known else "rover file's soil (not identified yet)"
    if not np.any(np.isfinite(r)):
        return Level.OK, f"no traction reserve: no wheel slip (standstill) ({on})"
    i = int(np.nanargmin(r))
    low = float(r[i])
    if low < warn_below:
        return Level.WARN, (f"{joints[i]}: traction reserve {low:.2f} under {warn_below:g} on "
                            f"the {on}: near immobilisation (slipping more pulls no more); "
                            "slow down, turn away from the slope or back out")
    return Level.OK, f"lowest traction reserve {low:.2f} ({joints[i]}) on the {on}"


def soil_status(est: LiveEstimate) -> tuple[Level, str]:
    """/diagnostics level and message of a live estimate (OK either way: not
    identifiable yet is the honest answer of a drive that does not excite the soil)."""
    if not est.identified or est.fit is None:
        return Level.OK, f"not identifiable yet: {est.message}"
    ident = est.fit.identified()
    shown = ", ".join(f"{n} {est.fit.parameters[n].value:.4g}" for n in ident)
    return Level.OK, f"identified {shown} (torque RMS {100 * est.fit.torque_rms_relative:.1f} %)"


def estimate_record(est: LiveEstimate, distance: float) -> dict[str, Any]:
    """The estimate as the JSON of ``~/soil`` (``bag soil --json``'s ``parameters``
    shape); a parameter's value is null unless identified ("not identifiable yet")."""
    def num(v: float) -> float | None:
        return float(v) if math.isfinite(v) else None

    params: dict[str, Any] = {}
    if est.fit is not None:
        for n, p in est.fit.parameters.items():
            ok = est.identified and p.identified
            params[n] = {"value": num(p.value) if ok else None,
                         "std": num(p.std) if ok else None, "identified": ok,
                         "unit": p.unit, "reason": p.reason}
    return {"status": est.status, "message": est.message, "parameters": params,
            "torque_rms_relative": None if est.fit is None
            else num(est.fit.torque_rms_relative),
            "instants": est.instants, "ignored": est.ignored, "distance_m": distance}
