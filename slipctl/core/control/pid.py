"""Feedforward + feedback body-speed compensator of Fig. 8 (method M3).

``v_c = sat(v_d + k_p e + k_i * int(e) - k_d * d(v_m)/dt)``, ``e = v_d - v_m``, with the
paper's gains ``k_p = 10, k_d = 2, k_i = 0`` as defaults.

* Derivative on measurement: a setpoint step gives no derivative kick; the
  derivative is low-pass filtered with time constant ``tau_d`` (odometry is noisy:
  unfiltered, ``k_d/dt`` times the noise of ``v_m`` reaches the output).
* Output saturation to ``[v_min, v_max]``; anti-windup by conditional integration
  (the integrator is frozen while the output is saturated and the error would
  drive it further into saturation).
* Passthrough (method M2): ``v_c = sat(v_d)``, state reset.

With ``k_p = 10`` the loop gain is high: a body-speed error of 0.02 m/s already moves
``v_c`` by 0.2 m/s, so ``v_c`` sits on its limits during transients (start, bumps)
and the achievable speed is set by ``v_max`` and the wheel limits; the noise of
``v_m`` is amplified tenfold.  With ``k_i = 0`` a steady slip s leaves a residual
error: for ``v_m = (1 - s) v_c``, ``v_m / v_d = (1 - s)(1 + k_p) / (1 + k_p (1 - s))``
(s = 0.2: 0.978 instead of 0.8 without compensation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from slipctl.core.validation import ParameterError, bounded, check_bounds


@dataclass(frozen=True)
class PidParams:
    """Velocity compensator parameters.

    Attributes
    ----------
    kp : float
        Proportional gain [-] (paper: 10).
    ki : float
        Integral gain [1/s] (paper: 0).
    kd : float
        Derivative gain [s] (paper: 2), applied to the measured speed.
    tau_d : float
        Time constant [s] of an extra first-order filter on the derivative (0 = none,
        the default: the derivative is taken of the filtered measurement).
    tau_m : float
        Time constant [s] of the measurement filter: two first-order stages in
        series (critically damped, ``1/(1 + tau_m s)^2``) on ``v_m`` before the P and D
        terms; 0 = none.  It keeps the loop's gain below 1 where the one-period delay
        of a sampled loop turns the phase (docs/controller-core.md, "Loop analysis").
    v_min, v_max : float
        Output limits on v_c [m/s], ``v_min < v_max``.
    stop_speed : float
        ``|v_d|`` [m/s] at or below which the command is a stop: v_c = 0 and the state
        is reset (the compensator must not push a stopped rover), ``< 0`` disables.
    anti_windup : bool
        Conditional integration on (default); False integrates always (for comparison).
    max_accel : float
        The raw derivative of the measured speed is clipped to ``+-max_accel``
        [m/s^2], so one implausible step cannot charge the derivative filter with
        more than ``k_d * max_accel``; it then decays with ``tau_d``.
    """

    kp: float = bounded(10.0, "proportional gain [-] (paper: 10)", lo=0.0, hi=1000.0)
    ki: float = bounded(0.0, "integral gain [1/s] (paper: 0)", lo=0.0, hi=1000.0)
    kd: float = bounded(2.0, "derivative gain [s] (paper: 2), on the measurement", lo=0.0,
                        hi=1000.0)
    tau_d: float = bounded(0.0, "extra derivative low-pass time constant [s] (the "
                           "measurement filter already smooths it)", lo=0.0, hi=10.0)
    tau_m: float = bounded(0.5, "time constant [s] of each of the two measurement "
                           "low-pass stages (0 = none)", lo=0.0, hi=10.0)
    v_min: float = bounded(-0.5, "lower saturation of v_c [m/s]", lo=-10.0, hi=0.0)
    v_max: float = bounded(0.5, "upper saturation of v_c [m/s]", lo=0.0, hi=10.0)
    stop_speed: float = bounded(1e-4, "|v_d| at or below which v_c = 0 [m/s] (< 0: off)",
                                lo=-1.0, hi=1.0)
    anti_windup: bool = True
    max_accel: float = bounded(20.0, "largest believable body acceleration [m/s^2]: the "
                               "raw derivative is clipped to it", lo=0.0, lo_open=True,
                               hi=1.0e4)

    def __post_init__(self) -> None:
        check_bounds(self, "pid")
        if not self.v_min < self.v_max:
            raise ParameterError(f"pid.v_min = {self.v_min!r} must be below "
                                 f"pid.v_max = {self.v_max!r}")


@dataclass(frozen=True)
class PidOutput:
    """One compensator step: v_c [m/s] and its terms [m/s].

    ``valid`` is False when the inputs were non-finite or ``dt <= 0``: the previous
    output is returned and the state is untouched.
    """

    v_c: float
    p: float
    i: float
    d: float
    saturated: bool
    valid: bool


class VelocityCompensator:
    """Stateful Fig. 8 compensator; call :meth:`update` once per control period."""

    def __init__(self, params: PidParams | None = None) -> None:
        self.params = params or PidParams()
        self.reset()

    def reset(self) -> None:
        """Clear the integrator, the filters and the last measurement."""
        self._integral = 0.0
        self._d_filt = 0.0
        self._v_prev: float | None = None
        self._m1 = self._m2 = 0.0
        self._last = PidOutput(0.0, 0.0, 0.0, 0.0, False, True)

    @property
    def integral(self) -> float:
        """Integral of the error [m]."""
        return self._integral

    def _sat(self, v: float) -> float:
        return min(max(v, self.params.v_min), self.params.v_max)

    def feedforward(self, v_d: float) -> float:
        """The command without feedback, ``sat(v_d)`` [m/s] (0 at or below ``stop_speed``);
        used when there is no new measurement to step on.  The state is kept."""
        if not math.isfinite(v_d) or abs(v_d) <= self.params.stop_speed:
            return 0.0
        return self._sat(v_d)

    def _filtered(self, v_m: float, dt: float) -> float:
        """``v_m`` [m/s] through the two measurement stages (started at the first value)."""
        tau = self.params.tau_m
        if tau <= 0.0:
            return v_m
        if self._v_prev is None:
            self._m1 = self._m2 = v_m
            return v_m
        a = dt / (tau + dt)
        self._m1 += a * (v_m - self._m1)
        self._m2 += a * (self._m1 - self._m2)
        return self._m2

    def update(self, v_d: float, v_measured: float, dt: float,
               enabled: bool = True) -> PidOutput:
        """One step.

        Parameters
        ----------
        v_d : float
            Desired body speed [m/s] (feedforward).
        v_measured : float
            Measured body speed along its x axis [m/s] (``Odometry.twist.linear.x``).
        dt : float
            Time since the previous update [s] (> 0).
        enabled : bool
            False = passthrough (M2): ``v_c = sat(v_d)`` and the state is reset.
        """
        p = self.params
        if not (math.isfinite(v_d) and math.isfinite(dt) and dt > 0.0):
            return PidOutput(self._last.v_c, 0.0, 0.0, 0.0, self._last.saturated, False)
        if not enabled or abs(v_d) <= p.stop_speed:
            self.reset()
            v_c = 0.0 if enabled else self._sat(v_d)
            self._last = PidOutput(v_c, 0.0, 0.0, 0.0, v_c != v_d, True)
            return self._last
        if not math.isfinite(v_measured):
            return PidOutput(self._last.v_c, 0.0, 0.0, 0.0, self._last.saturated, False)
        v_f = self._filtered(v_measured, dt)
        e = v_d - v_f
        if self._v_prev is not None:
            d_raw = min(max(-(v_f - self._v_prev) / dt, -p.max_accel), p.max_accel)
            a = dt / (p.tau_d + dt)
            self._d_filt += a * (d_raw - self._d_filt)
        self._v_prev = v_f
        d_term = p.kd * self._d_filt
        p_term = p.kp * e
        trial_i = self._integral + e * dt
        unsat = v_d + p_term + p.ki * trial_i + d_term
        v_c = self._sat(unsat)
        saturated = v_c != unsat
        # conditional integration: keep the new integral unless it pushes further out
        unwinding = (unsat > p.v_max and e < 0.0) or (unsat < p.v_min and e > 0.0)
        if not p.anti_windup or not saturated or unwinding:
            self._integral = trial_i
        i_term = p.ki * self._integral
        v_c = self._sat(v_d + p_term + i_term + d_term)
        self._last = PidOutput(v_c, p_term, i_term, d_term, saturated, True)
        return self._last


def curvature_yaw_rate(yaw_d: float, v_d: float, v_c: float,
                       standstill: float = 1e-3) -> float:
    """The yaw rate [rad/s] that keeps the commanded path curvature ``yaw_d / v_d`` at
    the compensated speed ``v_c`` [m/s]: ``yaw_d * v_c / v_d``.

    On a turn, slip slows the yaw as much as the speed: compensating v alone turns on a
    wider radius than commanded.  Below ``standstill`` [m/s] of ``|v_d|`` (turning in
    place, standing) ``yaw_d`` is kept.  ``yaw_d`` [rad/s], ``v_d`` [m/s].
    """
    if abs(v_d) < standstill:
        return float(yaw_d)
    return float(yaw_d) * float(v_c) / float(v_d)
