"""Feedforward + feedback body-speed compensator of Fig. 8 (method M3).

``v_c = sat(r + k_p e + k_i * int(e) - k_d * d(v_f)/dt)``, ``e = r_f - v_f``, with the
paper's gains ``k_p = 10, k_d = 2, k_i = 0`` as defaults.  ``r`` is the reference: v_d,
moved towards by at most ``ramp_rate * dt`` a step (0: at once); ``v_f`` the measured
speed ``v_m`` through the measurement filter and ``r_f`` the reference through the
same filter (two degrees of freedom: the feedback compares like with like).

* Bumpless start: after a reset (a stop, a restart) the reference and both filters
  start at the first measured speed, so the first ``v_c`` is ``v_m`` (with a ramp) or
  ``v_d`` (without), never ``v_d + k_p (v_d - v_m)``.
* Why the reference goes through the filter (issue 28): with ``e = v_d - v_f`` a step
  of v_d reached ``v_c`` as ``(1 + k_p) dv_d`` at once while ``v_f`` answered only after
  the filter's lag (two stages of 0.5 s): from standstill ``v_c`` sat on its limit for
  1 s and the rover ran at its wheel speed limit, 42 % above v_d on El-Dorado II.
  ``r_f - v_f`` is the filtered error ``F (r - v_m)``: the feedback acts on the
  measurement exactly as before (same loop, same margins, same noise figure), and at a
  constant v_d ``r_f = v_d``, the law of before.
* Derivative on measurement: a setpoint step gives no derivative kick; the
  derivative can be low-pass filtered with time constant ``tau_d``.
* Output saturation to ``[v_min, v_max]``; anti-windup by conditional integration
  (the integrator is frozen while the output is saturated and the error would
  drive it further into saturation).
* Passthrough (method M2): ``v_c = sat(v_d)``, state reset.

With ``k_p = 10`` the loop gain is high: a body-speed error of 0.02 m/s already moves
``v_c`` by 0.2 m/s, so ``v_c`` sits on its limits during large transients and the
achievable speed is set by ``v_max`` and the wheel limits.  With ``k_i = 0`` a steady
slip s leaves a residual error: for ``v_m = (1 - s) v_c``,
``v_m / v_d = (1 - s)(1 + k_p) / (1 + k_p (1 - s))`` (s = 0.2: 0.978 instead of 0.8
without compensation).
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
    ramp_rate : float
        The reference moves towards v_d by at most ``ramp_rate * dt`` a step [m/s^2],
        from the measured speed at a start; 0 = none (the reference is v_d at once).
        Keep it below the rover's acceleration limit (the mux's ``alpha_max * r_s``:
        0.92, 0.75 and 1.65 m/s^2 for the shipped El-Dorado II, rocker_bogie6 and
        skid4); default 0.5 m/s^2 (0.2 m/s in 0.4 s).
    filter_reference : bool
        True (default): the P and I terms compare the reference through the
        measurement filter with the filtered measurement, ``e = F r - F v_m``; False:
        ``e = r - F v_m``, the law before issue 28 (a v_d step reaches v_c as
        ``(1 + k_p) dv_d`` at once, while the filtered measurement lags).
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
    ramp_rate: float = bounded(0.5, "v_d rate limit of the reference [m/s^2] (0: none); a "
                               "start ramps from the measured speed", lo=0.0, hi=100.0)
    filter_reference: bool = True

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
        """Clear the integrator, the filters, the reference and the last measurement:
        the next :meth:`update` starts bumpless from its measured speed."""
        self._integral = 0.0
        self._d_filt = 0.0
        self._v_prev: float | None = None
        self._m1 = self._m2 = 0.0
        self._ref: float | None = None
        self._r1 = self._r2 = 0.0
        self._last = PidOutput(0.0, 0.0, 0.0, 0.0, False, True)

    @property
    def integral(self) -> float:
        """Integral of the error [m]."""
        return self._integral

    @property
    def reference(self) -> float | None:
        """The reference r [m/s] the law follows (v_d through the ramp); None before the
        first step after a reset."""
        return self._ref

    @property
    def filtered(self) -> tuple[float, float] | None:
        """``(r_f, v_f)`` [m/s]: the reference and the measured speed through the
        measurement filter at the last step; None before the first step."""
        if self._v_prev is None or self._ref is None:
            return None
        return self._reference_filtered(), self._v_prev

    def _sat(self, v: float) -> float:
        return min(max(v, self.params.v_min), self.params.v_max)

    def feedforward(self, v_d: float, v_measured: float = math.nan) -> float:
        """The command without a feedback step [m/s] (0 at or below ``stop_speed``),
        used when there is no new measurement to step on; the state is kept.

        With a ramp, running: the saturated reference; before the first step: the
        measured speed ``v_measured`` [m/s] when finite (the start is bumpless), else
        ``sat(v_d)``.  Without a ramp (``ramp_rate`` 0): ``sat(v_d)``, the law before
        issue 28.
        """
        if not math.isfinite(v_d) or abs(v_d) <= self.params.stop_speed:
            return 0.0
        if self.params.ramp_rate <= 0.0:
            return self._sat(v_d)
        if self._ref is not None:
            return self._sat(self._ref)
        if math.isfinite(v_measured):
            return self._sat(v_measured)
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

    def _advance_reference(self, v_d: float, v_m: float, dt: float) -> float:
        """The reference after one step of ``dt`` [s] towards ``v_d`` [m/s]; a start
        sets it and both filters to the measured speed ``v_m`` [m/s] first."""
        p = self.params
        if self._ref is None:
            self._ref = self._sat(v_m) if p.ramp_rate > 0.0 else v_d
            self._r1 = self._r2 = v_m
        if p.ramp_rate > 0.0:
            step = p.ramp_rate * dt
            self._ref += min(max(v_d - self._ref, -step), step)
        else:
            self._ref = v_d
        if p.tau_m > 0.0 and p.filter_reference:
            a = dt / (p.tau_m + dt)
            self._r1 += a * (self._ref - self._r1)
            self._r2 += a * (self._r1 - self._r2)
        return self._ref

    def _reference_filtered(self) -> float:
        """``r_f`` [m/s]: the reference through the measurement filter (the reference
        itself with ``filter_reference`` off or no filter)."""
        assert self._ref is not None
        p = self.params
        return self._r2 if p.tau_m > 0.0 and p.filter_reference else self._ref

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
        ref = self._advance_reference(v_d, v_measured, dt)
        v_f = self._filtered(v_measured, dt)
        e = self._reference_filtered() - v_f
        if self._v_prev is not None:
            d_raw = min(max(-(v_f - self._v_prev) / dt, -p.max_accel), p.max_accel)
            a = dt / (p.tau_d + dt)
            self._d_filt += a * (d_raw - self._d_filt)
        self._v_prev = v_f
        d_term = p.kd * self._d_filt
        p_term = p.kp * e
        trial_i = self._integral + e * dt
        unsat = ref + p_term + p.ki * trial_i + d_term
        v_c = self._sat(unsat)
        saturated = v_c != unsat
        # conditional integration: keep the new integral unless it pushes further out
        unwinding = (unsat > p.v_max and e < 0.0) or (unsat < p.v_min and e > 0.0)
        if not p.anti_windup or not saturated or unwinding:
            self._integral = trial_i
        i_term = p.ki * self._integral
        v_c = self._sat(ref + p_term + i_term + d_term)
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
