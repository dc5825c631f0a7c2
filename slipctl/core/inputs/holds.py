"""Held poses of a motion-capture stream: repeats that are not new measurements (no ROS).

A real tracker (OptiTrack, Vicon through their ROS drivers) that loses sight of
the markers for a moment keeps publishing at its rate, with fresh stamps, the
*last* pose it solved: the same position and attitude, bit for bit, for 30 to
150 ms.  When it sees the body again it publishes the current pose: the track
steps by the distance travelled during the hold (0.067 m in 4.5 ms on a real
recording, issue 29).  The step is not a jump: it is the motion of the hold,
late.  A hold is therefore dropped, not differentiated:

* **the rule**: a sample whose position is within ``tolerance`` [m] of the last
  *kept* sample's and whose attitude is within ``angle_tolerance`` [rad] of its
  attitude, stamped later, is *held*: dropped.  The next sample that differs is
  kept, and the motion from the last kept sample to it is continuous (the
  step over the hold's time, at the body's speed).
* **the tolerance**: 1e-5 m and 1e-5 rad by default, exact repeats up to a float32
  round-trip of a pose within 100 m (ulp 7.6e-6 m).  A real tracker's noise is
  0.1-0.5 mm per axis, so two genuine successive samples differ by at least this
  much with probability ~ (tolerance / (sqrt(2) sigma))^3 ~ 1e-6 at sigma = 0.3 mm
  (three independent axes), and the attitude must repeat too.  A noise-free source
  (the simulator, wheel odometry integrated at rest) repeats its pose whenever
  the body stands still: those repeats are dropped too; the motion between the
  kept samples is then still zero.
* **too much of it**: :attr:`Holds.fraction`, the time covered by held samples
  over the track's time; over ``max_fraction`` (default 0.5, "most of the
  track"), the track is refused (:meth:`HoldRule.check`): the poses say where
  the body was at a few moments, not how it moved.

:class:`HoldTracker` applies the rule one sample at a time (a live pose stream,
in arrival order); :func:`find_holds` applies the same tracker to a whole track
(time order), so the live and the offline tools drop the same samples.

Units: times [s], positions [m], angles [rad].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from slipctl.core.errors import DomainError
from slipctl.core.validation import bounded, check_bounds

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


class HoldError(DomainError):
    """A pose track held for most of its time: no motion can be differentiated from it."""


@dataclass(frozen=True)
class HoldRule:
    """When a pose sample is a held repeat (module docstring)."""

    tolerance: float = bounded(1e-5, "pose holds: a sample within this distance of the "
                               "last kept one (and its attitude) repeats it [m]",
                               lo=0.0, hi=0.01)
    angle_tolerance: float = bounded(1e-5, "pose holds: the same for the attitude [rad]",
                                     lo=0.0, hi=0.01)
    max_fraction: float = bounded(0.5, "pose holds: a track held for more of its time is "
                                  "refused [-]", lo=0.0, hi=1.0)

    def __post_init__(self) -> None:
        check_bounds(self, "holds")

    def check(self, holds: Holds, what: str) -> None:
        """Raise :class:`HoldError` (one line naming ``what``) when ``holds`` cover more
        than ``max_fraction`` of the track's time."""
        if holds.fraction > self.max_fraction:
            raise HoldError(
                f"{what}: the pose is held (the same pose repeated with fresh stamps) for "
                f"{100 * holds.fraction:.0f} % of the track ({holds.runs} holds, the "
                f"longest {holds.longest:.2f} s), over {100 * self.max_fraction:.0f} %: the "
                "tracker lost the body; no motion from it (check the markers and the "
                "tracker's rate)")


@dataclass(frozen=True)
class Holds:
    """What :func:`find_holds` found.

    Attributes
    ----------
    held : (n,) True where a sample repeats the last kept one (dropped).
    runs : number of holds (runs of held samples).
    held_time : time covered by held samples, the intervals ending at one [s].
    duration : the track's time, last minus first stamp [s].
    longest : the longest hold, from its kept sample to its last repeat [s].
    largest_step : the largest catch-up: distance from a hold's kept sample to the
        first sample after it [m].
    """

    held: BoolArray
    runs: int
    held_time: float
    duration: float
    longest: float
    largest_step: float

    @property
    def count(self) -> int:
        """Holds found (:attr:`runs`)."""
        return self.runs

    @property
    def fraction(self) -> float:
        """Held time over the track's time [-] (0 for a track of no duration)."""
        return self.held_time / self.duration if self.duration > 0.0 else 0.0

    def describe(self) -> str:
        """One line for a report."""
        if not self.runs:
            return "no held poses"
        return (f"{int(self.held.sum())} held poses dropped ({self.runs} holds, "
                f"{100 * self.fraction:.1f} % of the time, the longest {self.longest * 1e3:.0f}"
                f" ms, catch-up steps up to {self.largest_step:.3f} m)")

    def to_dict(self) -> dict[str, float | int]:
        """The figures, for JSON."""
        return {"held_samples": int(self.held.sum()), "holds": self.runs,
                "held_fraction": self.fraction, "longest_s": self.longest,
                "largest_catch_up_m": self.largest_step}


def _angle(q: tuple[float, ...], r: tuple[float, ...]) -> float:
    """Angle between two unit quaternions [rad] (sign-blind)."""
    c = abs(sum(a * b for a, b in zip(q, r, strict=True)))
    return 2.0 * math.acos(min(1.0, c))


class HoldTracker:
    """The hold rule one sample at a time (module docstring).

    :meth:`held` answers for each new sample whether it repeats the last kept one;
    the counters accumulate the figures of :class:`Holds`.
    """

    def __init__(self, rule: HoldRule = HoldRule()) -> None:
        self.rule = rule
        self._kept: tuple[float, tuple[float, ...], tuple[float, ...] | None] | None = None
        self._last_t = math.nan
        self._first_t = math.nan
        self._in_hold = False
        self.runs = 0
        self.held_count = 0
        self.held_time = 0.0
        self.longest = 0.0
        self.largest_step = 0.0

    @property
    def duration(self) -> float:
        """Time from the first to the latest sample seen [s]."""
        return self._last_t - self._first_t if self._kept is not None else 0.0

    @property
    def fraction(self) -> float:
        """Held time over the time seen [-]."""
        d = self.duration
        return self.held_time / d if d > 0.0 else 0.0

    def held(self, t: float, p: FloatArray | tuple[float, ...],
             q: FloatArray | tuple[float, ...] | None = None) -> bool:
        """Whether the sample at ``t`` [s], position ``p`` (3,) [m] and unit quaternion
        ``q`` (4,) (x, y, z, w; None: position only) repeats the last kept sample.

        A sample stamped at or before the latest seen is never a hold (it is a
        repeat or a reordering of the stamps, the caller's business).
        """
        pp = tuple(float(x) for x in p)
        qq = None if q is None else tuple(float(x) for x in q)
        kept = self._kept
        if kept is None or not t > self._last_t:
            if kept is None:
                self._first_t = t
                self._last_t = t
                self._kept = (t, pp, qq)
            return False
        kt, kp, kq = kept
        dist = math.sqrt(sum((a - b) ** 2 for a, b in zip(pp, kp, strict=True)))
        same = dist <= self.rule.tolerance
        if same and qq is not None and kq is not None:
            same = _angle(qq, kq) <= self.rule.angle_tolerance
        dt = t - self._last_t
        self._last_t = t
        if same:
            if not self._in_hold:
                self.runs += 1
            self._in_hold = True
            self.held_count += 1
            self.held_time += dt
            self.longest = max(self.longest, t - kt)
            return True
        if self._in_hold:
            self.largest_step = max(self.largest_step, dist)
        self._in_hold = False
        self._kept = (t, pp, qq)
        return False


def find_holds(t: FloatArray, p: FloatArray, q: FloatArray | None = None,
               rule: HoldRule = HoldRule()) -> Holds:
    """The held samples of a whole track: :class:`HoldTracker` over its samples.

    ``t`` (n,) [s] strictly increasing, ``p`` (n, 3) [m], ``q`` (n, 4) unit
    quaternions (x, y, z, w) or None.
    """
    tr = HoldTracker(rule)
    tt = np.asarray(t, float)
    pp = np.asarray(p, float).tolist()
    qq = None if q is None else np.asarray(q, float).tolist()
    held = np.zeros(tt.size, bool)
    for i, ti in enumerate(tt.tolist()):
        held[i] = tr.held(ti, pp[i], None if qq is None else qq[i])
    return Holds(held, tr.runs, tr.held_time, tr.duration, tr.longest, tr.largest_step)
