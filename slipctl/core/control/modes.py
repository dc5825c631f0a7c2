"""Wheel command laws (M1, M2, M3, Eq. 12 slip feed-forward) and their safety limits.

* M1: every wheel ``omega = v_d / r_s`` (a rover without steering joints: equal speeds
  per side, ``(v_d - yaw_rate * y_i) / r_s``, the one difference it steers by).
* M2: "equal slip ratio", ``omega_i = v_i / r_s`` with ``v_i`` from the IK fed with v_d.
* M3: the same, the IK fed with the compensated ``v_c`` (Fig. 8).
* SLIP_FF: Eq. 12, ``omega_i = v_i / [r_s (1 - s_i)]`` with the estimated slips
  clipped to a safe range (for skid, s < 0, the consistent inverse of Eq. 3,
  ``omega_i = v_i (1 + s_i) / r_s``, is used; see
  :func:`slipctl.core.terramechanics.travel.travel_ratio`).

:func:`command` is the one place that turns a mode, the inverse kinematics' targets
and the estimated slips into wheel speeds *and* steering angles.  Then
:class:`RateLimiter` (speed and acceleration limits), :func:`command_vector` (the
one validation and clip of a command vector, used by the mux and the simulated
driver) and :class:`NonFiniteGuard`.  When the law must not run at all is decided by
:func:`slipctl.core.control.stop.stop_reasons`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipctl.core.errors import DomainError
from slipctl.core.terramechanics.travel import wheel_speed_for
from slipctl.core.validation import Bound, ParameterError, all_finite, bounded, check_bounds

FloatArray = NDArray[np.float64]


class Mode(Enum):
    """The wheel command law in force."""

    M1 = "M1"
    M2 = "M2"
    M3 = "M3"
    SLIP_FF = "SLIP_FF"

    @classmethod
    def parse(cls, text: str) -> Mode:
        """Mode from ``"M1"``, ``"M2"``, ``"M3"`` or ``"SLIP_FF"`` (case-insensitive).

        Raises ValueError naming the value and the allowed set.
        """
        key = str(text).strip().upper()
        try:
            return cls(key)
        except ValueError:
            raise ParameterError(f"unknown wheel command mode {text!r}; allowed: "
                                 f"{', '.join(m.value for m in cls)}") from None


#: The command laws, written once: the mux's ``method`` choices and the experiments'
#: controller methods are these names.
METHODS: tuple[str, ...] = tuple(m.value for m in Mode)
#: What each law does (the mux's ``method`` parameter description).
METHOD_HELP = ("command law: M1 equal speeds, M2 equal slip (IK of v_d), M3 equal slip + "
               "PID (IK of v_c), SLIP_FF Eq. 12 with estimated slips")


@dataclass(frozen=True)
class SlipLimits:
    """Range the estimated slip s [-] is clipped to before Eq. 12.

    ``-1 < s_min <= 0 <= s_max < 1``; ``s_max = 0.6`` caps the feed-forward gain
    ``1/(1 - s)`` at 2.5.
    """

    s_min: float = bounded(-0.5, "Eq. 12 law: estimated slips clipped below [-]", lo=-1.0,
                           lo_open=True, hi=0.0)
    s_max: float = bounded(0.6, "Eq. 12 law: estimated slips clipped above [-]", lo=0.0,
                           hi=1.0, hi_open=True)

    def __post_init__(self) -> None:
        check_bounds(self, "slip_limits")


def m1_wheel_speeds(v_d: float, r_s: float, n: int = 4, yaw_rate: float = 0.0,
                    lateral: ArrayLike | None = None, spin: ArrayLike | None = None
                    ) -> FloatArray:
    """M1: the same angular velocity ``v_d / r_s`` [rad/s] for all ``n`` wheels.

    ``v_d`` desired body speed [m/s], ``r_s`` shearing radius [m].  A rover that steers
    by its wheel speeds alone (a skid-steer: ``lateral``, each wheel's y in the body
    frame [m], given) gets the one difference it cannot steer without, the flat-ground
    rigid-body law ``(v_d - yaw_rate * y_i) / r_s`` (``yaw_rate`` [rad/s]): equal speeds
    per side, as a steered rover's M1 steers with equal speeds.  ``spin`` (n,) [-]: each
    wheel's spin sign, -1 for a wheel whose joint axis points along the body's -y (a
    positive joint speed rolls it backwards; default +1 for all).
    """
    if lateral is None:
        omega = np.full(n, float(v_d) / float(r_s))
    else:
        y = np.asarray(lateral, dtype=float).reshape(n)
        omega = (float(v_d) - float(yaw_rate) * y) / float(r_s)
    if spin is not None:
        omega = omega * np.asarray(spin, dtype=float).reshape(n)
    return omega


def ik_wheel_speeds(v_i: ArrayLike, r_s: float) -> FloatArray:
    """M2 / M3: ``omega_i = v_i / r_s`` [rad/s] from IK wheel velocities v_i [m/s]."""
    return np.asarray(np.asarray(v_i, dtype=float) / float(r_s), dtype=float)


def slip_ff_wheel_speeds(v_i: ArrayLike, slips: ArrayLike, r_s: float,
                         limits: SlipLimits | None = None) -> FloatArray:
    """Eq. 12: ``omega_i = v_i / [r_s (1 - s_i)]`` [rad/s], slips s_i [-] clipped.

    Non-finite slips count as 0 (no feed-forward for that wheel).
    """
    lim = limits or SlipLimits()
    s = np.asarray(slips, dtype=float)
    s = np.clip(np.where(np.isfinite(s), s, 0.0), lim.s_min, lim.s_max)
    return np.asarray(wheel_speed_for(np.asarray(v_i, dtype=float), s, float(r_s)), dtype=float)


@dataclass(frozen=True)
class M1Turn:
    """What M1 needs beyond v_d (:func:`m1_wheel_speeds`).

    Attributes
    ----------
    yaw_rate : the commanded yaw rate [rad/s] of a rover that steers by its wheel speeds
        alone (a skid-steer).
    lateral : array_like (n,), optional
        That rover's wheels' y in the body frame [m] (None: a steered rover, every wheel
        at ``v_d / r_s``).
    spin : array_like (n,), optional
        Each wheel's spin sign [-] (None: +1 for all).
    """

    yaw_rate: float = 0.0
    lateral: ArrayLike | None = None
    spin: ArrayLike | None = None


def wheel_speeds(mode: Mode, *, r_s: float, v_d: float, v_i_d: ArrayLike,
                 v_i_c: ArrayLike | None = None, slips: ArrayLike | None = None,
                 limits: SlipLimits | None = None, turn: M1Turn = M1Turn()) -> FloatArray:
    """Wheel angular velocities [rad/s] (n,) of the law ``mode``.

    Parameters
    ----------
    mode : Mode
        The law.
    r_s : float
        Shearing radius [m].
    v_d : float
        Desired body speed [m/s] (M1).
    v_i_d : array_like (n,)
        IK wheel velocities [m/s] for v_d (M2, SLIP_FF).
    v_i_c : array_like (n,), optional
        IK wheel velocities [m/s] for the compensated v_c (M3; required there).
    slips : array_like (n,), optional
        Estimated slip ratios [-] (SLIP_FF; required there).
    limits : SlipLimits, optional
        Slip clipping for SLIP_FF.
    turn : M1Turn
        M1: the yaw rate and wheels' y of a rover that steers by its wheel speeds alone,
        and the wheels' spin signs (:func:`m1_wheel_speeds`); the other laws take the
        sign from the inverse kinematics' wheel velocities.
    """
    if mode is Mode.M1:
        return m1_wheel_speeds(v_d, r_s, len(np.atleast_1d(v_i_d)), turn.yaw_rate,
                               turn.lateral, turn.spin)
    if mode is Mode.M2:
        return ik_wheel_speeds(v_i_d, r_s)
    if mode is Mode.M3:
        if v_i_c is None:
            raise ValueError("mode M3 needs the IK wheel velocities for v_c (v_i_c)")
        return ik_wheel_speeds(v_i_c, r_s)
    if slips is None:
        raise ValueError("mode SLIP_FF needs the estimated slip ratios (slips)")
    return slip_ff_wheel_speeds(v_i_d, slips, r_s, limits)


class _Rows(Protocol):
    """An inverse kinematics output (:class:`slipctl.core.kinematics.general.ChainTargets`)."""

    @property
    def v(self) -> FloatArray: ...
    @property
    def delta(self) -> FloatArray: ...


@dataclass(frozen=True)
class TargetSet:
    """The inverse kinematics' output for one period (Eq. 18), in the rover's joint order.

    Attributes
    ----------
    v_nominal, v_compensated : ndarray (n,)
        Wheel linear velocities [m/s] for v_d (M2, SLIP_FF) and for v_c (M3).
    delta_nominal, delta_compensated : ndarray (m,)
        Steering angles [rad] for v_d and for v_c, one per steering joint (m = 0 for
        a rover without steering).
    v_d : float
        The desired body speed [m/s] the nominal row was computed for (M1).
    """

    v_nominal: FloatArray
    v_compensated: FloatArray
    delta_nominal: FloatArray
    delta_compensated: FloatArray
    v_d: float

    @classmethod
    def of(cls, nominal: _Rows, compensated: _Rows, v_d: float) -> TargetSet:
        """The targets of the inverse kinematics' two outputs (each with ``v`` [m/s] and
        ``delta`` [rad] rows) for v_d and for v_c; ``v_d`` [m/s]."""
        return cls(v_nominal=nominal.v, v_compensated=compensated.v,
                   delta_nominal=nominal.delta, delta_compensated=compensated.delta,
                   v_d=float(v_d))


def command(mode: Mode, targets: TargetSet, *, r_s: float, slips: ArrayLike | None = None,
            limits: SlipLimits | None = None, turn: M1Turn = M1Turn()
            ) -> tuple[FloatArray, FloatArray]:
    """Wheel angular velocities [rad/s] (n,) and steering angles [rad] (s,) of law
    ``mode`` for a rover of n wheels, s of them steered.

    M3 takes the compensated row of ``targets`` (wheel speeds and steering), every
    other law the nominal one; ``r_s`` is the shearing radius [m], ``slips`` the
    estimated slip ratios [-] (SLIP_FF); ``turn`` what M1 needs beyond v_d (:class:`M1Turn`).
    """
    compensated = mode is Mode.M3
    omega = wheel_speeds(mode, r_s=r_s, v_d=targets.v_d, v_i_d=targets.v_nominal,
                         v_i_c=targets.v_compensated, slips=slips, limits=limits,
                         turn=turn)
    delta = targets.delta_compensated if compensated else targets.delta_nominal
    return omega, np.asarray(delta, dtype=float)


class CommandError(DomainError):
    """A command vector has the wrong length or a non-finite entry."""


def command_vector(values: ArrayLike, n: int, what: str,
                   limit: float | None = None) -> FloatArray:
    """``values`` as ``n`` finite floats, clipped to ``+-limit`` when given.

    The one validation of a command vector (wheel speeds [rad/s], steering angles
    [rad]): raises :class:`CommandError` naming ``what`` and the content for a wrong
    length or a non-finite entry.
    """
    try:
        a = np.asarray(values, dtype=float).ravel()
    except (TypeError, ValueError):
        raise CommandError(f"{what}: not numbers: {values!r}") from None
    if a.shape != (n,):
        raise CommandError(f"{what}: expected {n} values, got {a.size}: "
                           f"{[float(v) for v in a[:8]]!r}")
    # ndarray methods and ufuncs: np.all / np.clip cost microseconds of wrapping each
    if not all_finite(a):
        raise CommandError(f"{what}: non-finite values {[float(v) for v in a]!r}")
    if limit is not None:
        a = np.minimum(np.maximum(a, -limit), limit)
    return a


# --------------------------------------------------------------------------- limits and guards


def _limit(doc: str, hi: float) -> float:
    # a bounded field without a default: the rover (its URDF, the mux's parameters) is
    # the one source of the value
    return field(metadata={"bound": Bound(0.0, hi, True, False, doc)})


@dataclass(frozen=True)
class RateLimits:
    """Wheel command limits: ``|omega| <= omega_max`` [rad/s], ``|d omega/dt| <= alpha_max``
    [rad/s^2].  No defaults: the values are the rover's (its wheel joints' velocity
    limit, :func:`slipctl.core.rover.top_speed.wheel_speed_limit`) and the mux's
    (``alpha_max``, :data:`slipctl.core.rover.limits.DEFAULT_WHEEL_ACCELERATION`)."""

    omega_max: float = _limit("wheel speed limit [rad/s]", 100.0)
    alpha_max: float = _limit("wheel acceleration limit [rad/s^2]", 1.0e4)

    def __post_init__(self) -> None:
        check_bounds(self, "rate_limits")


class RateLimiter:
    """Speed and acceleration limiter for a vector of wheel commands.

    :meth:`update` moves the output towards the (speed-clipped) target by at most
    ``alpha_max * dt`` per wheel.  Starts from zeros (soft start); an e-stop that must
    not ramp calls :meth:`reset` with zeros.

    With ``keep_ratio`` (the mux's ``keep_curvature``) both limits scale the whole
    vector instead of clipping each wheel: a target beyond ``omega_max`` is scaled by
    ``omega_max / max|target|`` and a change beyond ``alpha_max * dt`` by ``alpha_max *
    dt / max|change|``, so every wheel keeps its ratio to the others (from standstill,
    all along the ramp too).  A rover that turns by its wheel speeds (a skid-steer: ``v_i
    = v - yaw_rate * y_i``) then keeps the commanded curvature ``yaw_rate / v`` at the
    limit, only slower; clipped per wheel, the saturated outer wheels lose speed the
    inner ones do not, and the turn widens.
    """

    def __init__(self, limits: RateLimits, n: int = 4, keep_ratio: bool = False) -> None:
        self.limits = limits
        self.n_wheels = n
        self.keep_ratio = keep_ratio
        self.reset()

    def reset(self, value: ArrayLike | None = None) -> None:
        """Set the output to ``value`` [rad/s] (default zeros), clipped to omega_max."""
        n = self.n_wheels
        v = np.zeros(n) if value is None else np.asarray(value, dtype=float).reshape(n)
        self._out = np.clip(v, -self.limits.omega_max, self.limits.omega_max)

    @property
    def output(self) -> FloatArray:
        """The last output [rad/s] (copy)."""
        return self._out.copy()

    def update(self, target: ArrayLike, dt: float) -> FloatArray:
        """Limited command [rad/s] after ``dt`` [s] towards ``target`` [rad/s].

        Non-finite or non-positive ``dt`` holds the output; non-finite target entries
        are treated as "hold that wheel" (guard upstream with :class:`NonFiniteGuard`).
        """
        if not (math.isfinite(dt) and dt > 0.0):
            return self.output
        lim = self.limits
        t = np.asarray(target, dtype=float).reshape(self.n_wheels)
        if not all_finite(t):
            t = np.where(np.isfinite(t), t, self._out)
        step = lim.alpha_max * dt
        if self.keep_ratio:
            peak = float(np.max(np.abs(t), initial=0.0))
            if peak > lim.omega_max:
                t = t * (lim.omega_max / peak)
            change = t - self._out
            largest = float(np.max(np.abs(change), initial=0.0))
            self._out = self._out + (change * (step / largest) if largest > step else change)
            return self.output
        t = np.minimum(np.maximum(t, -lim.omega_max), lim.omega_max)
        self._out = self._out + np.minimum(np.maximum(t - self._out, -step), step)
        return self.output


@dataclass(frozen=True)
class GuardResult:
    """Output of :class:`NonFiniteGuard`: the command to use and whether the input was good."""

    command: FloatArray
    ok: bool


class NonFiniteGuard:
    """Replace a command containing NaN/inf (or of the wrong length) by a safe one.

    ``fallback="hold"`` returns the last good command, ``"zero"`` returns zeros.
    """

    def __init__(self, n: int = 4, fallback: str = "hold") -> None:
        if fallback not in ("hold", "zero"):
            raise ParameterError(f"guard fallback {fallback!r} not in ('hold', 'zero')")
        self.n_wheels = n
        self.fallback = fallback
        self.reset()

    def reset(self) -> None:
        """Forget the last good command (the next fallback is zeros)."""
        self._last = np.zeros(self.n_wheels)

    def update(self, command: ArrayLike) -> GuardResult:
        """Check ``command`` (n,); returns it if all finite, else the fallback (ok=False)."""
        try:
            c = np.asarray(command, dtype=float).reshape(self.n_wheels)
        except (TypeError, ValueError):
            c = None
        if c is not None and all_finite(c):
            self._last = c.copy()
            return GuardResult(c.copy(), True)
        safe = self._last.copy() if self.fallback == "hold" else np.zeros(self.n_wheels)
        return GuardResult(safe, False)
