"""The wheel command mux's path after the law: guard -> steering limit -> rate limiter.

:class:`CommandPath` takes the law's wheel speeds and steering angles
(:func:`slipctl.core.control.modes.command`) and makes the command the driver gets:

1. :class:`~slipctl.core.control.modes.NonFiniteGuard`: a wheel command with a NaN or
   inf is replaced by zeros (an error);
2. the steering rule, :func:`saturate_steering` (below): a steering vector that is not
   ``s`` finite values is refused and the last one held (an error); one beyond the
   limit is saturated to it (a warning: the inverse kinematics already saturates by
   the same limit, so only a foreign or misconfigured source gets here);
3. :class:`~slipctl.core.control.modes.RateLimiter`, advanced by the targets' stamps
   (:class:`~slipctl.core.inputs.timing.SampleClock`): a first stamp, a stamp that
   goes back or a pause longer than ``restart_gap`` restarts the ramps from standstill.
   With ``keep_curvature`` its speed and acceleration limits scale the whole wheel
   vector, keeping every wheel's ratio (a skid-steer's turn keeps its curvature at the
   limit); without, each wheel is clipped on its own.

:meth:`CommandPath.stop` is the stop of the stop rule (zeros at once, no ramp; the
next command ramps from standstill); :meth:`CommandPath.wind_down` is a commanded
standstill's instead (:class:`~slipctl.core.control.stop.Deceleration`: down to zeros
at ``stop_deceleration``, then the same stop).  The reasons for the node's throttled log come
back as :class:`~slipctl.core.errors.Problem` records; nothing here logs.

The steering limit, one rule for the controller and the driver: a steering angle
beyond the limit is *saturated* to it, never refused, as ros2_control's joint limiters
saturate a position command (refusing would hold an older angle, further from what
was asked than the limit is).  The limit of each steered wheel is the smaller of the
``steering_limit`` parameter and its URDF joint's (:func:`steering_limits`); the
inverse kinematics' kernel saturates its targets by it, the mux saturates what it
sends by it, and the simulated driver saturates what it receives by its joints' own
(:func:`slipctl.core.control.modes.command_vector` with ``limit``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipctl.core.control.modes import (
    NonFiniteGuard,
    RateLimiter,
    RateLimits,
    command_vector,
)
from slipctl.core.control.stop import Deceleration
from slipctl.core.errors import DomainError, Problem
from slipctl.core.health import Level, saturation
from slipctl.core.inputs.timing import SampleClock, StepKind
from slipctl.core.rover.driven import DrivenRover
from slipctl.core.rover.limits import DEFAULT_STOP_DECELERATION
from slipctl.core.validation import check_range

FloatArray = NDArray[np.float64]


def steering_limits(limit: float, joint_limits: Sequence[float] | None = None
                    ) -> float | FloatArray:
    """The steering limit [rad] of each steered wheel: the ``steering_limit`` parameter
    ``limit`` capped by the joints' own ``joint_limits`` [rad] (None: the parameter
    alone, a scalar)."""
    if joint_limits is None:
        return float(limit)
    return np.minimum(float(limit), np.asarray(joint_limits, dtype=float))


def saturate_steering(delta: ArrayLike, limit: float | ArrayLike) -> tuple[FloatArray, bool]:
    """``delta`` [rad] saturated to ``+-limit`` [rad] (scalar or per wheel), and whether
    any angle was beyond it: the one steering rule (module docstring)."""
    d = np.asarray(delta, dtype=float)
    lim = np.asarray(limit, dtype=float)
    if lim.shape == d.shape == (d.size,):      # per wheel: scalar maths on a few angles
        over = any(abs(x) > m for x, m in zip(d.tolist(), lim.tolist(), strict=True))
    else:
        over = bool((np.abs(d) > lim).any())
    return (np.minimum(np.maximum(d, -lim), lim) if over else d), over


@dataclass(frozen=True)
class PathOutput:
    """One :meth:`CommandPath.run`: the wheel command ``omega`` [rad/s] (n,), the
    steering command ``steer`` [rad] (s,) and the reasons to log."""

    omega: FloatArray
    steer: FloatArray
    problems: tuple[Problem, ...] = ()


class CommandPath:
    """Guard, steering rule and rate limiter for ``n`` wheels, ``s`` of them steered.

    Parameters
    ----------
    n, s : int
        Wheel and steered-wheel counts.
    limits : RateLimits
        Wheel speed and acceleration limits.
    steering_limit : float or array_like (s,)
        Steering limit [rad] (:func:`steering_limits`).
    restart_gap : float
        A pause between the targets' stamps longer than this [s] restarts the ramps.
    joint_omega_max : float
        The wheel joints' own velocity limit [rad/s]: caps ``omega_max`` in
        :meth:`set_limits` (inf: none).
    joint_steering : sequence of float, optional
        The steering joints' own limits [rad]: cap ``steering_limit`` in
        :meth:`set_limits` (:func:`steering_limits`).
    keep_curvature : bool
        Scale the wheel vector at the limits instead of clipping each wheel
        (:class:`~slipctl.core.control.modes.RateLimiter`'s ``keep_ratio``).

    A commanded standstill's deceleration [rad/s^2] (:meth:`wind_down`) is
    ``stop_deceleration`` (:data:`~slipctl.core.rover.limits.DEFAULT_STOP_DECELERATION`,
    or :meth:`set_limits`).
    """

    def __init__(self, n: int, s: int, limits: RateLimits,
                 steering_limit: float | ArrayLike, restart_gap: float,
                 joint_omega_max: float = math.inf,
                 joint_steering: Sequence[float] | None = None,
                 keep_curvature: bool = False) -> None:
        self.n_wheels, self.n_steering = n, s
        self.zeros = np.zeros(n)
        self.steering_limit = steering_limit
        self.joint_omega_max, self.joint_steering = float(joint_omega_max), joint_steering
        self._guard = NonFiniteGuard(n, fallback="zero")
        self._limiter = RateLimiter(limits, n, keep_curvature)
        self._stamps = SampleClock(restart_gap)
        self._steer = np.zeros(s)
        self._ramp: Deceleration | None = None       # a commanded standstill's wind-down
        self.stop_deceleration = DEFAULT_STOP_DECELERATION
        #: runs, and runs whose command sat at the speed / steering limit, since the
        #: last :meth:`health_statuses` (the saturation on /diagnostics)
        self.runs = self.speed_limited = self.steering_limited = 0

    @classmethod
    def for_rover(cls, rover: DrivenRover, params: Mapping[str, Any]) -> CommandPath:
        """The path of ``rover`` (its wheel counts and joint limits) with the mux's
        parameters ``params`` by name: ``omega_max`` [rad/s], ``alpha_max`` [rad/s^2],
        ``steering_limit`` [rad], ``restart_gap`` [s], ``keep_curvature``,
        ``stop_deceleration`` [rad/s^2] (optional)."""
        path = cls(rover.n_wheels, rover.n_steering,
                   RateLimits(params["omega_max"], params["alpha_max"]), 0.0,
                   float(params["restart_gap"]), rover.omega_max, rover.steering_limits)
        path.set_limits(params["omega_max"], params["alpha_max"], params["steering_limit"],
                        bool(params["keep_curvature"]), params.get("stop_deceleration"))
        return path

    def set_limits(self, omega_max: float, alpha_max: float, steering_limit: float,
                   keep_curvature: bool | None = None,
                   stop_deceleration: float | None = None) -> None:
        """The parameters' limits [rad/s, rad/s^2, rad], capped by the joints' own,
        ``keep_curvature`` and ``stop_deceleration`` [rad/s^2] (None: as it is); the ramp
        goes on from the last output.  Raises a ParameterError (nothing changes) for a
        limit out of range."""
        limits = RateLimits(omega_max=min(float(omega_max), self.joint_omega_max),
                            alpha_max=float(alpha_max))
        if stop_deceleration is not None:
            check_range("stop_deceleration", stop_deceleration, 0.0, None, lo_open=True)
            self.stop_deceleration = float(stop_deceleration)
        if keep_curvature is not None:
            self._limiter.keep_ratio = bool(keep_curvature)
        self.limits = limits
        self.steering_limit = steering_limits(steering_limit, self.joint_steering)

    def health_statuses(self) -> list[tuple[str, Level, str, dict[str, object]]]:
        """The speed and steering saturation since the last call (the share of runs
        whose law asked more than the limit; :func:`slipctl.core.health.saturation`),
        as ``(concern, level, message, values)``; the counts restart."""
        out: list[tuple[str, Level, str, dict[str, object]]] = []
        for what, n, name, limit in (
                ("speed", self.speed_limited, "omega_max", self.limits.omega_max),
                ("steering", self.steering_limited, "steering_limit",
                 float(np.min(self.steering_limit)) if self.n_steering else math.inf)):
            share = n / self.runs if self.runs else 0.0
            level, text = saturation(f"wheel {what}", share, name)
            out.append((f"saturation {what}", level, text,
                        {"share": share, "limit": limit, "runs": self.runs}))
        self.runs = self.speed_limited = self.steering_limited = 0
        return out

    @property
    def limits(self) -> RateLimits:
        """The wheel limits in force."""
        return self._limiter.limits

    @limits.setter
    def limits(self, limits: RateLimits) -> None:
        """New wheel limits; the ramp goes on from the last output."""
        limiter = RateLimiter(limits, self.n_wheels, self._limiter.keep_ratio)
        limiter.reset(self._limiter.output)
        self._limiter = limiter

    @property
    def restart_gap(self) -> float:
        """The pause [s] that restarts the ramps."""
        return self._stamps.max_gap

    @restart_gap.setter
    def restart_gap(self, gap: float) -> None:
        self._stamps.max_gap = float(gap)

    def stop(self) -> FloatArray:
        """Stop: the wheel command is zeros now, and the next ramps start from standstill;
        returns the zeros [rad/s]."""
        self._limiter.reset(self.zeros)
        self._stamps.reset()
        self._ramp = None
        return self.zeros

    def wind_down(self, steady: float, clock: float | None,
                  stamp: float | None = None) -> FloatArray | None:
        """A commanded standstill: the wheel command [rad/s] on the way down to zeros
        (:class:`~slipctl.core.control.stop.Deceleration` at ``stop_deceleration``, from
        the last output), or None once it is there (then :meth:`stop` was done).

        Called with the targets' ``stamp`` [s] (the answer of a period: time counts by
        the stamps) or without (a watchdog tick at ``steady`` [s] of the steady clock
        and ``clock`` [s] of the simulated one, None on a real rover).  The first call
        begins the wind-down; a stamp that goes back or a pause beyond ``restart_gap``
        ends it (zeros).  A :meth:`run` in between takes over from where it is."""
        if self._ramp is None:
            self._ramp = Deceleration(self._limiter.output, self.stop_deceleration)
            self._ramp.tick(steady, clock)
        ramp = self._ramp
        if stamp is None:
            ramp.tick(steady, clock)
        else:
            step = self._stamps.advance(stamp)
            ramp.step(step.dt)
        if ramp.done or (stamp is not None and step.kind in (StepKind.BACK, StepKind.GAP)):
            self.stop()
            return None
        omega = ramp.command()
        self._limiter.reset(omega)
        return omega

    def run(self, omega: ArrayLike, delta: ArrayLike, stamp: float) -> PathOutput:
        """The driver's command for the law's wheel speeds ``omega`` [rad/s] and steering
        ``delta`` [rad] of the targets stamped ``stamp`` [s]."""
        problems = []
        guarded = self._guard.update(omega)
        if not guarded.ok:
            problems.append(Problem("non-finite", "non-finite wheel command "
                                    f"{np.asarray(omega).tolist()!r} refused: zeros sent",
                                    "error"))
        try:
            steer = command_vector(delta, self.n_steering, "steering targets")
        except DomainError as exc:
            problems.append(Problem("steering", f"{exc}: steering held", "error"))
        else:
            steer, over = saturate_steering(steer, self.steering_limit)
            self.steering_limited += bool(over)
            if over:
                problems.append(Problem(
                    "steering-limit", f"steering targets {np.asarray(delta).tolist()!r} "
                    f"rad clipped to +-{np.max(self.steering_limit):g} rad"))
            self._steer = steer
        self._ramp = None                              # the law runs: no wind-down
        step = self._stamps.advance(stamp)
        if step.restart:
            self._limiter.reset(self.zeros)            # (re)start ramps from standstill
        self.runs += 1
        top = self.limits.omega_max                     # scalar maths on a few wheels
        self.speed_limited += any(abs(w) > top for w in guarded.command.tolist())
        return PathOutput(self._limiter.update(guarded.command, step.dt), self._steer,
                          tuple(problems))
