"""One odometry intake for every node that reads the body motion (docs/safety.md).

The inverse kinematics, the velocity compensator, the path follower and the slip
estimator each take ``/odom`` through an :class:`OdometryIntake`: the message is
converted (a converter the node passes in, e.g. :func:`slipctl.ros.convert.odometry`),
then checked the one way: every value finite and within the plausibility bounds
(:class:`slipctl.core.inputs.plausibility.InputLimits`), the stamp not ahead of the
node's clock by more than ``max_stamp_lead``, optionally a position that does not jump
further than the rover can move (:class:`~slipctl.core.inputs.plausibility.PositionGate`),
and the stamp's order against the last accepted sample (a stamp that goes back means
the source restarted; the sample is taken and flagged).  A refused sample comes back
with the reason as a :class:`~slipctl.core.errors.Problem` for the node's throttled
log; nothing here logs or reads a clock.  :class:`PoseIntake` answers the same way for
a pose stream (motion capture: the slip estimator's ``motion_type`` pose), differentiated
by :class:`slipctl.core.inputs.pose_rate.PoseDifferentiator`.  :class:`OdometryHistory`
pairs a stamped command with its own odometry sample (the inverse kinematics).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from slipctl.core.errors import DomainError, Problem
from slipctl.core.inputs.plausibility import (
    InputLimits,
    PositionGate,
    check_components,
    check_stamp,
)
from slipctl.core.inputs.pose_rate import BodyMotion, PoseDifferentiator, PoseRateParams

#: What :meth:`PoseDifferentiator.update` says of a pose it drops that is worth a line
#: (a merged, late or filling sample is normal).
POSE_EVENTS = ("outlier", "jump", "dropped late", "gap")
#: A pose stream held over this fraction of its time is said (as ``bag slip`` refuses).
MAX_HELD = 0.5
#: ... once it has run this long [s].
HELD_SAY_AFTER = 2.0
#: The time constant of the recent held share of a pose stream [s].
HELD_TAU = 2.0


@dataclass(frozen=True)
class OdomSample:
    """What the nodes use of one body-motion sample (nav_msgs/Odometry and the like).

    Attributes
    ----------
    position : body position in the odom frame [m]
    quaternion : orientation (x, y, z, w) [-], unit length
    R : the same orientation as a rotation matrix base_link -> odom (3, 3) [-], read-only
    v_body : linear velocity in base_link (the child frame) [m/s]
    w_body : angular velocity in base_link [rad/s]
    stamp : header stamp [s]
    stamp_ns : header stamp [ns]
    """

    position: tuple[float, float, float]
    quaternion: tuple[float, float, float, float]
    R: NDArray[np.float64]
    v_body: tuple[float, float, float]
    w_body: tuple[float, float, float]
    stamp: float
    stamp_ns: int


def check_motion(sample: OdomSample, limits: InputLimits, what: str = "odometry") -> None:
    """Raise :class:`~slipctl.core.inputs.plausibility.ImplausibleInputError` unless the
    position [m] and the body twist [m/s, rad/s] of ``sample`` are finite and within
    ``limits``; ``what`` names the source in the message."""
    check_components(f"{what} position", sample.position, limits.max_position, "m")
    check_components(f"{what} linear velocity", sample.v_body, limits.max_body_speed, "m/s")
    check_components(f"{what} angular velocity", sample.w_body, limits.max_body_rate,
                     "rad/s")


@dataclass(frozen=True)
class Intake:
    """One :meth:`OdometryIntake.take`: the accepted ``sample`` (None: refused, and
    ``problem`` says why), and ``went_back``: its stamp is behind the last accepted
    one (the source restarted); ``held``: the pose stream has been held over
    :data:`MAX_HELD` of its recent time (:attr:`PoseIntake.held_recently`), the sample
    is not to be trusted."""

    sample: OdomSample | None
    problem: Problem | None = None
    went_back: bool = False
    held: bool = False


class OdometryIntake:
    """The checks of one node's odometry input (see the module docstring).

    Parameters
    ----------
    convert : callable
        ``convert(msg)`` -> :class:`OdomSample`; raises a DomainError for a message it
        cannot convert (truncated, non-finite, not a unit quaternion).
    limits : InputLimits
        The plausibility bounds (settable: the node's parameters may change).
    what : str
        The input's name in the reasons ("odometry", "twist").
    key : str
        The throttling key of a refused sample.
    gate : bool
        Also refuse positions that jump further than the rover can move, until the jump
        persists (:class:`~slipctl.core.inputs.plausibility.PositionGate`).
    """

    def __init__(self, convert: Callable[[Any], OdomSample], limits: InputLimits, *,
                 what: str = "odometry", key: str = "odom", gate: bool = False) -> None:
        self._convert = convert
        self.what, self.key = what, key
        self._gate = PositionGate(limits) if gate else None
        self._limits = limits
        self._last_ns: int | None = None

    @property
    def limits(self) -> InputLimits:
        """The plausibility bounds in force."""
        return self._limits

    @limits.setter
    def limits(self, limits: InputLimits) -> None:
        self._limits = limits
        if self._gate is not None:
            self._gate.limits = limits

    def take(self, msg: Any, now: float) -> Intake:
        """Convert and check ``msg`` at the node's clock ``now`` [s]."""
        try:
            sample = self._convert(msg)
            check_motion(sample, self._limits, self.what)
            check_stamp(self.what, sample.stamp, now, self._limits)
            believable = self._gate is None or self._gate.accept(sample.stamp,
                                                                 sample.position)
        except DomainError as exc:
            return Intake(None, Problem(self.key, f"{self.what} dropped: {exc}"))
        if not believable:
            return Intake(None, Problem("jump", f"{self.what} position {sample.position} m "
                                        "jumps further than the rover can move: dropped "
                                        "until it persists"))
        last, self._last_ns = self._last_ns, sample.stamp_ns
        return Intake(sample, None, last is not None and sample.stamp_ns < last)


#: ``(stamp [ns], position [m] (3,), unit quaternion x, y, z, w)`` of one pose message.
PoseValues = tuple[int, tuple[float, float, float], tuple[float, float, float, float]]


class PoseIntake:
    """The checks of a pose stream (motion capture), answering as
    :class:`OdometryIntake` does: the differentiated pose, stamped at its window's mean
    time, once the window holds enough samples.

    Parameters
    ----------
    convert : callable
        ``convert(msg, limits)`` -> :data:`PoseValues`; raises a DomainError for a message
        it cannot convert (non-finite, not a unit quaternion, beyond ``max_position``).
    to_sample : callable
        ``to_sample(motion, limits)`` -> :class:`OdomSample` of a differentiated pose;
        raises a DomainError for a twist beyond ``limits`` (a glitch that got through).
    limits : InputLimits
        The plausibility bounds (settable).
    params : PoseRateParams
        The differentiation's settings.
    """

    def __init__(self, convert: Callable[[Any, InputLimits], PoseValues],
                 to_sample: Callable[[BodyMotion, InputLimits], OdomSample],
                 limits: InputLimits, params: PoseRateParams) -> None:
        self._convert, self._to_sample = convert, to_sample
        self.limits = limits
        self.poses = PoseDifferentiator(params)
        self._recent, self._last_t = 0.0, math.nan

    @property
    def held_recently(self) -> float:
        """The share of the recent time (exponentially over :data:`HELD_TAU`) the
        stream was held [-]."""
        return self._recent

    def _note(self, t: float, held: bool) -> None:
        """Fold the interval up to the sample at ``t`` [s] (held or not) in."""
        dt = t - self._last_t
        if math.isfinite(dt) and dt > 0.0:
            a = 1.0 - math.exp(-dt / HELD_TAU)
            self._recent += a * ((1.0 if held else 0.0) - self._recent)
        if not self._last_t >= t:
            self._last_t = t

    def counts_text(self) -> str:
        """The differentiator's non-zero counts, as ``"samples 12, merged 1"``."""
        return ", ".join(f"{kind} {count}" for kind, count in self.poses.counts.items()
                         if count)

    def _held_problem(self) -> Problem | None:
        """The one (throttled) line of a stream held most of its time, else None."""
        h = self.poses.holds
        if h.duration < HELD_SAY_AFTER or h.fraction <= MAX_HELD:
            return None
        return Problem("pose-held", f"the pose is held (the same pose repeated with fresh "
                       f"stamps) for {100 * h.fraction:.0f} % of the time, over "
                       f"{100 * MAX_HELD:.0f} %: the tracker lost the body; few or no "
                       "slip estimates (check the markers and the tracker's rate)")

    def take(self, msg: Any, now: float) -> Intake:
        """Convert, check and differentiate ``msg`` at the node's clock ``now`` [s]: the
        sample, or None (with the reason when it is one of :data:`POSE_EVENTS` or a
        refused message; none while the window fills)."""
        try:
            ns, position, quaternion = self._convert(msg, self.limits)
            stamp = ns * 1e-9
            check_stamp("pose", stamp, now, self.limits)
            motion, what = self.poses.update(stamp, np.asarray(position),
                                             np.asarray(quaternion))
            self._note(stamp, what == "held")
            if motion is None and what == "held":
                return Intake(None, self._held_problem())
            if motion is None:
                return Intake(None, Problem(
                    f"pose-{what}", f"pose at {stamp:.6f} s: {what} (so far: "
                    f"{self.counts_text()})") if what in POSE_EVENTS else None)
            return Intake(self._to_sample(motion, self.limits),
                          held=self._recent > MAX_HELD)
        except DomainError as exc:
            return Intake(None, Problem("pose", f"pose dropped: {exc}"))


class OdometryHistory:
    """The last ``maxlen`` odometry samples, to pair a stamped command with its own.

    A command stamped with the odometry sample it was computed on (the compensator's
    ``/cmd_vel_compensated``) is paired with the newest sample at or before its stamp
    (:meth:`at`); a command that arrives before its sample waits, one at a time
    (:meth:`request`), and is handed back by the :meth:`add` that brings the sample.
    """

    def __init__(self, maxlen: int = 16) -> None:
        self._samples: deque[OdomSample] = deque(maxlen=maxlen)
        self._pending: tuple[int, Any] | None = None

    def add(self, sample: OdomSample, went_back: bool = False) -> Any | None:
        """Keep ``sample`` (``went_back``: the source restarted, the older ones are
        void); the waiting command it completes (None: none)."""
        if went_back:
            self._samples.clear()
        self._samples.append(sample)
        pending = self._pending
        if pending is not None and pending[0] <= sample.stamp_ns:
            self._pending = None
            return pending[1]
        return None

    def request(self, stamp_ns: int, command: Any) -> bool:
        """Whether the sample of a command stamped ``stamp_ns`` [ns] is in; if not, the
        command waits (replacing a waiting one) until :meth:`add` brings it."""
        if not self._samples or stamp_ns > self._samples[-1].stamp_ns:
            self._pending = (stamp_ns, command)
            return False
        return True

    def at(self, stamp_ns: int) -> OdomSample | None:
        """The newest sample at or before ``stamp_ns`` [ns] (None: none kept)."""
        for s in reversed(self._samples):
            if s.stamp_ns <= stamp_ns:
                return s
        return None
