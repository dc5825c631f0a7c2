"""Per-wheel slip ratio and slip angle from body twist, encoders and the chain joints.

Pipeline per update (all wheels at once, any rover):

1. Body twist from ``nav_msgs/Odometry`` (in base_link, the child frame) -> odom.
2. Wheel-centre velocities through the rover's joint table (Eq. 14-15) with the joint
   rates (suspension, steering).
3. Projection into each wheel's terrain frame at its measured steering (Eq. 16-17),
   contact normals estimated from the attitude and the joint angles (the triangle
   estimate of :mod:`slipctl.core.kinematics.general`).
4. First-order low-pass (time constant ``tau`` [s], exact discretisation
   ``a = 1 - exp(-dt/tau)``) on the longitudinal and lateral velocities and on the
   circumferential speeds ``r_s * omega``.
5. Slip ratio by Eq. 3 (:func:`slipctl.core.terramechanics.slip.slip_ratio`) and slip angle
   ``beta = arctan(v_lat / v_lon)`` from the filtered values.  Below the standstill
   speed (both ``|v|`` and ``|r_s omega|`` under ``v_min``) the wheel reports 0 (or
   holds its last value) and is flagged not valid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from slipctl.core.kinematics.general import ChainKinematics
from slipctl.core.kinematics.rotations import KinematicsError
from slipctl.core.terramechanics.slip import STANDSTILL_SPEED, slip_ratio_scalar
from slipctl.core.validation import all_finite, bounded, check_bounds, check_range

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SlipEstimatorParams:
    """Slip estimator settings.

    Attributes
    ----------
    r_s : float
        Shearing radius [m] (``WheelParams.r_s``).
    tau : float
        Low-pass time constant [s] on velocities (0 = no filter).
    v_min : float
        Standstill speed [m/s]: below it on both ``|v_lon|`` and ``|r_s omega|`` the
        slip is not computed.
    hold_at_standstill : bool
        True: keep the last valid slip / slip angle at standstill; False: report 0.
    """

    r_s: float
    tau: float = bounded(0.1, "first-order low-pass on the wheel-frame velocities [s] "
                         "(0 = off)", lo=0.0, hi=10.0)
    v_min: float = bounded(0.01, "below this wheel/body speed [m/s] the slip is reported "
                           "as 0 (standstill)", lo=0.0, lo_open=True, hi=1.0)
    hold_at_standstill: bool = False

    def __post_init__(self) -> None:
        check_range("slip_estimator.r_s", self.r_s, 0.0, None, lo_open=True)
        check_bounds(self, "slip_estimator")


@dataclass(frozen=True)
class SlipEstimate:
    """One estimator output, one entry per wheel in the rover's wheel order.

    Attributes
    ----------
    slip : ndarray (n,)
        Slip ratio [-] in [-1, 1] (Eq. 3).
    slip_angle : ndarray (n,)
        Slip angle beta [rad], velocity direction minus wheel heading in the
        terrain plane, positive when the wheel centre drifts to the wheel's left.
    v_lon, v_lat : ndarray (n,)
        Filtered wheel-centre velocity along / across the wheel heading [m/s].
    surface_speed : ndarray (n,)
        Filtered ``r_s * omega`` [m/s].
    valid : ndarray (n,) of bool
        False at standstill (slip not computed this update).
    updated : bool
        False when the inputs were rejected (non-finite, bad dt): previous output.
    kept : ndarray (n,) of bool or None
        The offline rules' verdict (:class:`slipctl.core.control.slip_rules.SlipRules`,
        set by :class:`~slipctl.core.control.slip_tracking.SlipTracker`): the wheel's
        slip is to be trusted; None: not judged.
    """

    slip: FloatArray
    slip_angle: FloatArray
    v_lon: FloatArray
    v_lat: FloatArray
    surface_speed: FloatArray
    valid: NDArray[np.bool_]
    updated: bool
    kept: NDArray[np.bool_] | None = None


class _SlipFilter:
    """The filter and slip of ``n`` wheels (steps 4-5), shared by the estimators."""

    def __init__(self, n: int, params: SlipEstimatorParams) -> None:
        self._n_wheels = n
        self.params = params
        self.reset()

    def reset(self) -> None:
        """Forget the filter state and the held values."""
        self._filtered: FloatArray | None = None          # (3, n): v_lon, v_lat, r_s*omega
        z = np.zeros(self._n_wheels)
        self._last = SlipEstimate(z, z.copy(), z.copy(), z.copy(), z.copy(),
                                  np.zeros(self._n_wheels, dtype=bool), False)

    @property
    def last(self) -> SlipEstimate:
        """The most recent output."""
        return self._last

    def _fold(self, wtv: np.ndarray, om: np.ndarray, dt: float) -> SlipEstimate:
        """Fold contact-frame velocities ``wtv`` (n, 3) [m/s] and encoder speeds ``om``
        (n,) [rad/s], ``dt`` [s] after the previous update, into the estimate."""
        p, n = self.params, self._n_wheels
        first = self._filtered is None or p.tau == 0.0
        if self._filtered is None:
            self._filtered = np.empty((3, n))
        a = 1.0 if first else 1.0 - math.exp(-dt / p.tau)
        s, beta = np.empty(n), np.empty(n)
        valid = np.empty(n, dtype=np.bool_)
        _filter_and_slip(self._filtered, wtv, om, a, p.r_s, p.v_min, p.hold_at_standstill,
                         self._last.slip, self._last.slip_angle, s, beta, valid)
        v_lon, v_lat, u = self._filtered
        self._last = SlipEstimate(s, beta, v_lon.copy(), v_lat.copy(), u.copy(), valid, True)
        return self._last

    def _stale(self) -> SlipEstimate:
        e = self._last
        return SlipEstimate(e.slip, e.slip_angle, e.v_lon, e.v_lat, e.surface_speed,
                            e.valid, False)


class ChainSlipEstimator(_SlipFilter):
    """Stateful filtered slip estimator of any rover; one :meth:`update` per measurement:
    the wheel-centre velocities in each wheel's contact frame from the rover's joint
    table (the general Eq. 14-17,
    :meth:`slipctl.core.kinematics.general.ChainKinematics.contact_velocities`), then the
    filter and slip (Eq. 3) of its ``w`` wheels (steps 4-5 of the module docstring)."""

    def __init__(self, kin: ChainKinematics, params: SlipEstimatorParams) -> None:
        self.kin = kin
        super().__init__(kin.table.n_wheels, params)

    def update(self, *, R: ArrayLike, v_body: ArrayLike, omega_body: ArrayLike,
               q: ArrayLike, omega_wheels: ArrayLike, dt: float,
               q_dot: ArrayLike | None = None) -> SlipEstimate:
        """Fold one measurement in and return the estimate.

        ``R`` (3, 3) attitude base_link -> odom; ``v_body`` [m/s], ``omega_body``
        [rad/s] the body twist in base_link; ``q`` (n,) joint values [rad or m] and
        ``q_dot`` (n,) their rates (None: 0) in the joint table's order (steering
        angles included, wheel spin ignored); ``omega_wheels`` (w,) encoder speeds
        [rad/s]; ``dt`` [s] since the previous update.  Non-finite input leaves the
        last estimate (``updated`` False); a degenerate pose raises KinematicsError.
        """
        w = self.kin.table.n_wheels
        try:
            om = np.asarray(omega_wheels, dtype=float).reshape(w)
        except (TypeError, ValueError):
            return self._stale()
        if not all_finite(om):
            return self._stale()
        if self._filtered is not None and not (math.isfinite(dt) and dt > 0.0):
            return self._stale()
        try:
            wtv = self.kin.contact_velocities(R, q, v_body, omega_body, q_dot)
        except KinematicsError:
            given = (R, q, v_body, omega_body, () if q_dot is None else q_dot)
            if not all(np.isfinite(np.asarray(x, dtype=float)).all() for x in given):
                return self._stale()              # non-finite input: the last estimate
            raise
        return self._fold(wtv, om, dt)


# a numba nopython kernel takes flat arrays and scalars (no dataclass): its argument list
# is the packed filter state, by design
@njit(cache=True, nogil=True)
def _filter_and_slip(x: np.ndarray, wtv: np.ndarray, omega: np.ndarray, a: float, r_s: float,  # noqa: PLR0913
                     v_min: float, hold: bool, last_s: np.ndarray, last_b: np.ndarray,
                     s_out: np.ndarray, b_out: np.ndarray, valid_out: np.ndarray) -> None:
    """Steps 4-5 of the module docstring for every wheel (the columns of ``x``), in
    place.

    ``x`` (3, w): filtered v_lon, v_lat [m/s] and r_s*omega [m/s], moved by the
    fraction ``a`` towards the new values (``a = 1``: initialise); then the slip ratio
    (Eq. 3), the slip angle and the standstill rule into ``s_out``, ``b_out``,
    ``valid_out``.
    """
    for i in range(x.shape[1]):
        raw = (wtv[i, 0], wtv[i, 1], r_s * omega[i])
        for k in range(3):
            if a < 1.0:
                x[k, i] += a * (raw[k] - x[k, i])
            else:
                x[k, i] = raw[k]
        v_lon, v_lat, u = x[0, i], x[1, i], x[2, i]
        valid = abs(v_lon) >= v_min or abs(u) >= v_min
        valid_out[i] = valid
        if not valid:
            s_out[i] = last_s[i] if hold else 0.0
            b_out[i] = last_b[i] if hold else 0.0
            continue
        s_out[i] = slip_ratio_scalar(v_lon, u / r_s, r_s, STANDSTILL_SPEED)
        sgn = -1.0 if v_lon < 0.0 else 1.0
        b_out[i] = (math.atan2(v_lat * sgn, abs(v_lon))
                    if math.hypot(v_lon, v_lat) >= v_min else 0.0)
