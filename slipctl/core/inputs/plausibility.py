"""Plausibility bounds on the controller's inputs (docs/safety.md).

A finite value can still be garbage: a quaternion component of 1e300, a body speed
of 50 m/s for a rover that crawls at 0.2 m/s, an odometry stamp a day ahead of the
clock.  Every input of the controller passes one of the checks below before it can
reach a filter or a command law; a sample that fails is refused whole (the node logs
it, throttled, and keeps its last good state, which ages out by the input timeout).
Because only bounded values are ever accepted, every filter state stays bounded and
returns to normal within a few time constants of good data.

The bounds are properties of the rover and its sensors, so they are parameters
(:class:`InputLimits`, declared by the nodes that use them); the defaults fit a slow
planetary rover (El-Dorado II: 0.2 m/s, wheels up to 3 rad/s) with a wide margin.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

from slipctl.core.errors import DomainError
from slipctl.core.validation import bounded, check_bounds


class ImplausibleInputError(DomainError):
    """A finite input outside its plausibility bound; the message names it and its value."""


@dataclass(frozen=True)
class InputLimits:
    """Largest believable values of the measured and commanded quantities.

    Attributes
    ----------
    max_body_speed : float
        Largest believable |component| of a body linear velocity [m/s] (odometry
        twist, commanded v_d / v_c).
    max_body_rate : float
        Largest believable |component| of a body angular velocity [rad/s] (odometry
        twist, commanded yaw rate).
    max_position : float
        Largest believable |x|, |y|, |z| of the odometry pose [m].
    max_position_jump : float
        Largest believable position change between two odometry samples beyond
        ``max_body_speed * dt`` [m] (a relocalisation larger than this is refused
        until it persists, see :class:`PositionGate`).
    max_wheel_speed : float
        Largest believable |encoder wheel speed| [rad/s].
    max_joint_angle : float
        Largest believable |rocker or steering angle| [rad].
    max_joint_rate : float
        Largest believable |rocker or steering rate| [rad/s].
    max_stamp_lead : float
        A header stamp more than this ahead of the node's clock is refused [s].
    """

    max_body_speed: float = bounded(2.0, "largest believable body speed component [m/s] "
                                    "(odometry twist, commands)", lo=0.0, lo_open=True,
                                    hi=100.0)
    max_body_rate: float = bounded(3.0, "largest believable body angular rate component "
                                   "[rad/s] (odometry twist, commands)", lo=0.0,
                                   lo_open=True, hi=100.0)
    max_position: float = bounded(1.0e4, "largest believable |x|, |y|, |z| of the "
                                  "odometry pose [m]", lo=0.0, lo_open=True, hi=1.0e7)
    max_position_jump: float = bounded(0.5, "largest believable odometry position jump "
                                       "beyond max_body_speed * dt [m]", lo=0.0, hi=1.0e4)
    max_wheel_speed: float = bounded(30.0, "largest believable encoder wheel speed "
                                     "[rad/s]", lo=0.0, lo_open=True, hi=1.0e4)
    max_joint_angle: float = bounded(math.pi, "largest believable |rocker or steering "
                                     "angle| [rad]", lo=0.0, lo_open=True, hi=100.0)
    max_joint_rate: float = bounded(10.0, "largest believable |rocker or steering rate| "
                                    "[rad/s]", lo=0.0, lo_open=True, hi=1.0e4)
    max_stamp_lead: float = bounded(1.0, "header stamps more than this ahead of the "
                                    "node's clock are refused [s]", lo=0.0, lo_open=True,
                                    hi=1.0e6)

    def __post_init__(self) -> None:
        check_bounds(self, "limits")


def _fmt(values: Iterable[float]) -> str:
    return "(" + ", ".join(f"{float(v):.6g}" for v in values) + ")"


def check_components(what: str, values: Iterable[float], limit: float, unit: str) -> None:
    """Raise :class:`ImplausibleInputError` unless every value is finite and ``|v| <= limit``.

    ``what`` names the quantity in the message, ``unit`` its unit (e.g. ``m/s``).
    """
    vals = tuple(values)
    for v in vals:
        if not math.isfinite(v) or abs(v) > limit:
            raise ImplausibleInputError(f"{what} {_fmt(vals)} {unit} is outside +-{limit:g} {unit}")


def check_stamp(what: str, stamp: float, now: float, limits: InputLimits) -> None:
    """Refuse a stamp [s] more than ``limits.max_stamp_lead`` ahead of ``now`` [s].

    A stamp behind the clock is not refused here (it is judged stale by the input
    timeouts); ``now <= 0`` (a simulated clock not started yet) accepts any stamp.
    """
    if not math.isfinite(stamp):
        raise ImplausibleInputError(f"{what} stamp {stamp!r} s is not finite")
    if now > 0.0 and stamp - now > limits.max_stamp_lead:
        raise ImplausibleInputError(f"{what} stamp {stamp:.6f} s is {stamp - now:.3f} s ahead of "
                               f"the clock ({now:.6f} s; max_stamp_lead "
                               f"{limits.max_stamp_lead:g} s)")


class PositionGate:
    """Refuses odometry positions that jump further than the rover can move.

    A position ``p`` at stamp ``t`` is accepted when
    ``|p - p_last| <= max_body_speed * (t - t_last) + max_position_jump`` (per axis,
    ``t_last``, ``p_last`` the last accepted sample).  A jump is refused, but if
    ``persist`` consecutive samples all agree with each other (each within the same
    bound of its predecessor) the odometry has relocalised: the newest is accepted as
    the new reference.  The trade-off: a relocalisation is followed ``persist``
    samples late, a single glitch never (docs/safety.md).
    """

    def __init__(self, limits: InputLimits, persist: int = 5) -> None:
        if persist < 1:
            raise ValueError(f"persist = {persist!r} must be >= 1")
        self.limits = limits
        self.persist = persist
        self.reset()

    def reset(self) -> None:
        """Forget the reference: the next position is accepted."""
        self._last: tuple[float, tuple[float, ...]] | None = None
        self._streak: list[tuple[float, tuple[float, ...]]] = []

    def _close(self, a: tuple[float, tuple[float, ...]], b: tuple[float, tuple[float, ...]]
               ) -> bool:
        lim = self.limits
        reach = lim.max_body_speed * abs(b[0] - a[0]) + lim.max_position_jump
        return all(abs(x - y) <= reach for x, y in zip(a[1], b[1], strict=True))

    def accept(self, stamp: float, position: Iterable[float]) -> bool:
        """Whether the position [m] at ``stamp`` [s] is believable (and becomes the
        reference); raises :class:`ImplausibleInputError` for a position beyond
        ``max_position``."""
        p = tuple(float(v) for v in position)
        check_components("odometry position", p, self.limits.max_position, "m")
        sample = (float(stamp), p)
        if self._last is None or self._close(self._last, sample):
            self._last, self._streak = sample, []
            return True
        if self._streak and not self._close(self._streak[-1], sample):
            self._streak = []
        self._streak.append(sample)
        if len(self._streak) >= self.persist:
            self._last, self._streak = sample, []
            return True
        return False
