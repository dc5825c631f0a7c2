"""A rover's chain joints at one odometry stamp: the one pairing rule of the nodes.

The inverse kinematics and the slip estimator both evaluate a rover's chains
(:class:`slipctl.core.kinematics.general.ChainKinematics`) at an odometry sample, so
both need the chain joints' angles and rates of that instant, and the estimator the
wheel speeds too.  :class:`ChainJointReader` answers both from a
:class:`slipctl.core.inputs.joints.JointHistory`, by one rule:

* **angles**: each chain joint's sample nearest the odometry stamp, if within the
  sync tolerance [s]; every angle finite and within ``max_joint_angle``, else no
  state (the :class:`~slipctl.core.errors.Problem` names the joints and why);
* **rates**: from the same samples, *per joint*: a missing, non-finite or
  implausible rate (beyond ``max_joint_rate``) counts as 0.  This is the chain rule
  both nodes already used; the preset path's all-or-nothing rocker rule (one
  missing rate dropped every rate, one implausible rate refused the whole state) is
  not kept: the rates enter Eq. 15-17 only as a correction, a steering joint
  snapping to a new angle moves faster than any suspension, and one joint without a
  rate sensor must not cost the others theirs or stop the rover;
* **waiting** (the estimator, :class:`OdometryWait`): an odometry sample is taken once
  every joint has a sample at or after its stamp (the encoders may be stamped later
  than the odometry; with position-only encoders at or after its stamp plus half the
  rate window, so that the window is complete, as offline), or given up, with the
  reason, once the odometry runs more than the joint history's horizon ahead of it:
  the wait is bounded in time, not by a count (a memory bound of
  :data:`MAX_WAITING` samples only), and every sample dropped is counted and said;
* **wheel speeds** (the estimator): the encoders' velocity nearest the stamp within
  the tolerance; a wheel that sends no velocity (empty or NaN in every sample kept:
  position-only encoders) gets the least-squares slope of its positions over
  ``rate_window`` (samples on both sides of the stamp); scaled to rad/s and within
  ``max_wheel_speed``.  A wheel that sends velocity but has no sample within the
  tolerance (a late or thinned stream) has no speed: its positions are not
  differentiated instead (a driver may send zeros there: a slip of -1 would be
  published as good).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from slipctl.core.errors import DomainError, Problem
from slipctl.core.inputs.joints import JointHistory, JointPick, joint_mismatch
from slipctl.core.inputs.odometry import OdomSample
from slipctl.core.inputs.plausibility import InputLimits, check_components

FloatArray = NDArray[np.float64]


class _Table(Protocol):
    @property
    def n_joints(self) -> int: ...


class _Kinematics(Protocol):
    @property
    def table(self) -> _Table: ...


class _ChainRover(Protocol):
    """What :meth:`ChainJointReader.of` reads of a driven rover."""

    @property
    def name(self) -> str: ...
    @property
    def kinematics(self) -> _Kinematics: ...
    @property
    def chain_joints(self) -> Sequence[str]: ...
    @property
    def chain_index(self) -> Sequence[int]: ...
    @property
    def wheel_joints(self) -> Sequence[str]: ...
    @property
    def other_joints(self) -> Sequence[str]: ...


@dataclass(frozen=True)
class ChainState:
    """The kinematics' full joint vectors at one stamp: ``q`` [rad, m] and ``q_dot``
    [rad/s, m/s] (n,), the joints off the chains (wheel spin, fixed) at 0."""

    q: FloatArray
    q_dot: FloatArray


@dataclass(frozen=True)
class ChainJointReader:
    """The pairing rule (module docstring) for one rover.

    Attributes
    ----------
    rover : the rover's name (in the reasons).
    chain_joints : the joints whose angles and rates the chains read.
    chain_index : their places in the kinematics' joint vector of ``n_joints``.
    n_joints : length of the kinematics' joint vector.
    wheel_joints : the wheel joints (encoders).
    other_joints : the rover's other joints a driver may send too.
    tolerance : a joint's sample is used if within this of the stamp [s].
    limits : the plausibility bounds.
    """

    rover: str
    chain_joints: tuple[str, ...]
    chain_index: tuple[int, ...]
    n_joints: int
    wheel_joints: tuple[str, ...] = ()
    other_joints: tuple[str, ...] = ()
    tolerance: float = 0.02
    limits: InputLimits = field(default_factory=InputLimits)

    @classmethod
    def of(cls, rover: _ChainRover, tolerance: float, limits: InputLimits
           ) -> ChainJointReader:
        """The reader of a driven rover (:class:`slipctl.core.rover.driven.DrivenRover`)."""
        return cls(rover.name, tuple(rover.chain_joints), tuple(rover.chain_index),
                   int(rover.kinematics.table.n_joints), tuple(rover.wheel_joints),
                   tuple(rover.other_joints), float(tolerance), limits)

    def __post_init__(self) -> None:
        if len(self.chain_index) != len(self.chain_joints):
            raise DomainError(f"chain joints {self.chain_joints!r} and their places "
                              f"{self.chain_index!r} differ in length")
        if not (math.isfinite(self.tolerance) and self.tolerance >= 0.0):
            raise DomainError(f"sync tolerance {self.tolerance!r} s must be finite and >= 0")

    @cached_property
    def required(self) -> tuple[str, ...]:
        """Every joint the driver must send: the wheels and the chain joints."""
        return self.wheel_joints + tuple(j for j in self.chain_joints
                                         if j not in self.wheel_joints)

    def mismatch(self, joints: JointHistory) -> str:
        """What is wrong with the joint names received for this rover, or ``""``
        (:func:`slipctl.core.inputs.joints.joint_mismatch`)."""
        return _mismatch(tuple(self.required), joints.names, tuple(self.other_joints))

    def _unavailable(self, what: str, pick: JointPick, names: Sequence[str], at: float
                     ) -> Problem:
        return Problem(f"missing-{what}", f"{what} unavailable: "
                       f"{', '.join(pick.unavailable(names))} (no finite value within "
                       f"{self.tolerance:g} s of the odometry stamp {at:.3f} s)")

    def state(self, joints: JointHistory, at: float) -> ChainState | Problem:
        """The chain state at the odometry stamp ``at`` [s], or why there is none."""
        if not joints.names:
            return Problem("no-joints", f"no joint states yet for rover {self.rover}: "
                           "waiting for /joint_states (the driver's)")
        mismatch = self.mismatch(joints)
        if mismatch:
            return Problem("mismatch", f"joint states do not fit rover {self.rover}: "
                           f"{mismatch}", "error")
        names, tol = self.chain_joints, self.tolerance
        pos, vel = joints.picks(names, ("position", "velocity"), at=at, tolerance=tol)
        if not pos.complete:
            return self._unavailable("joint angles", pos, names, at)
        try:
            check_components("joint angles", pos.values, self.limits.max_joint_angle, "rad")
        except DomainError as exc:
            return Problem("implausible-joints", f"implausible joint state: {exc}")
        rates = vel.values
        q, q_dot = np.zeros(self.n_joints), np.zeros(self.n_joints)
        idx = list(self.chain_index)
        q[idx] = pos.values
        top = self.limits.max_joint_rate
        q_dot[idx] = [v if math.isfinite(v) and abs(v) <= top else 0.0 for v in rates]
        return ChainState(q, q_dot)

    def differentiated(self, joints: JointHistory) -> bool:
        """Whether a wheel's speed is the slope of its positions: it has samples, none
        with a finite velocity (position-only encoders)."""
        return any(joints.has(w) and not joints.sends(w, "velocity")
                   for w in self.wheel_joints)

    def wheel_speeds(self, joints: JointHistory, at: float, rate_window: float,
                     factor: float = 1.0) -> tuple[float, ...] | Problem:
        """The wheels' encoder speeds [rad/s] at ``at`` [s]: the driver's velocity
        times ``factor`` (its unit to rad/s), or the slope of its positions over
        ``rate_window`` [s] where it sends none; or why there are none."""
        wheels = self.wheel_joints
        omega = joints.pick(wheels, "velocity", at=at, tolerance=self.tolerance)
        if not omega.complete:          # position-only encoders: differentiate
            rate = joints.slope(wheels, at, 0.5 * rate_window)
            # only a wheel whose samples carry no velocity at all: one that sends velocity
            # but has no sample within the tolerance (a late or thinned stream) has no
            # speed here (its positions may be anything, e.g. zeros)
            omega = JointPick(tuple(v if math.isfinite(v) or joints.sends(n, "velocity")
                                    else r for n, v, r in
                                    zip(wheels, omega.values, rate.values, strict=True)),
                              omega.stamps, ())
        if not omega.complete:
            return self._unavailable("wheel speeds", omega, wheels, at)
        speeds = tuple(factor * v for v in omega.values)
        try:
            check_components("wheel speeds", speeds, self.limits.max_wheel_speed, "rad/s")
        except DomainError as exc:
            return Problem("implausible-joints", f"implausible joint state: {exc}")
        return speeds


@lru_cache(maxsize=32)
def _mismatch(required: tuple[str, ...], received: frozenset[str],
              known: tuple[str, ...]) -> str:
    """:func:`joint_mismatch`, remembered: a driver keeps sending the same names."""
    return joint_mismatch(required, received, known)


#: Odometry samples that may wait for their joint samples at once: a memory bound only
#: (the wait is bounded in time, by the joint history's horizon); 20,000 is two minutes
#: of 169 Hz motion capture, so a sample dropped for it is a stuck encoder stream.
MAX_WAITING = 20_000

#: Why a waiting odometry sample was dropped (the keys of :attr:`OdometryWait.dropped`).
DROP_REASONS = ("overflow", "no joints", "mismatch")


class OdometryWait:
    """Odometry samples waiting for their joint samples, by the waiting rule of the
    module docstring: at most ``maxlen`` at once (a memory bound; beyond it the oldest is
    dropped and said); each given up once the odometry runs more than the joint
    history's horizon [s] ahead of it.  Every sample dropped is counted by reason
    (:attr:`dropped`, :data:`DROP_REASONS`) and comes back as a Problem."""

    def __init__(self, maxlen: int = MAX_WAITING) -> None:
        if maxlen < 1:
            raise DomainError(f"odometry wait of {maxlen!r} samples: at least 1")
        self.maxlen = int(maxlen)
        self._waiting: deque[OdomSample] = deque()
        #: samples dropped so far, by reason (:data:`DROP_REASONS`)
        self.dropped: dict[str, int] = dict.fromkeys(DROP_REASONS, 0)
        #: the stamps [s] of the latest drops (:meth:`recent`)
        self._drops: deque[float] = deque(maxlen=4096)

    def add(self, sample: OdomSample) -> Problem | None:
        """Queue ``sample`` for its joint samples; the oldest waiting one dropped and
        said if ``maxlen`` were waiting."""
        q = self._waiting
        q.append(sample)
        if len(q) <= self.maxlen:
            return None
        old = q.popleft()
        self._count("overflow", old.stamp)
        return Problem("wait-overflow", f"odometry sample at {old.stamp:.3f} s dropped: "
                       f"{self.maxlen} samples waited for their joint states "
                       f"({self._said()})")

    def clear(self) -> None:
        """Forget every waiting sample (the counts stay)."""
        self._waiting.clear()

    def __len__(self) -> int:
        """How many samples are waiting."""
        return len(self._waiting)

    def recent(self, now: float, window: float) -> int:
        """How many samples were dropped with a stamp within ``window`` [s] before
        ``now`` [s] (odometry stamps)."""
        return sum(1 for t in self._drops if now - window <= t <= now)

    def _count(self, reason: str, stamp: float) -> None:
        self.dropped[reason] += 1
        self._drops.append(stamp)

    def _said(self) -> str:
        return "dropped so far: " + ", ".join(f"{r} {n}" for r, n in self.dropped.items()
                                              if n)

    def ready(self, joints: JointHistory, required: Sequence[str], rover: str,
              known: Sequence[str] = (), tolerance: float = 0.02, lead: float = 0.0
              ) -> Iterator[OdomSample | Problem]:
        """The waiting samples, oldest first, whose joint samples are all in (every
        joint of ``required`` has one at or after the stamp plus ``lead`` [s]: the
        half window of encoders differentiated), or a Problem for each one given up;
        stops at the first that must wait on.  ``required`` the joints the driver must
        send, ``known`` the rover's others (in the reasons)."""
        newest = joints.newest(required)
        q = self._waiting
        while q:
            odom = q[0]
            if newest is None or newest < odom.stamp + lead:
                # the joint samples at or after this stamp are still to come, unless the
                # odometry is already far ahead of the encoders
                if q[-1].stamp - odom.stamp <= joints.horizon:
                    return
                q.popleft()
                mismatch = joint_mismatch(required, joints.names, known)
                if mismatch:
                    self._count("mismatch", odom.stamp)
                    yield Problem("mismatch", f"the joint states do not fit {rover}: "
                                  f"{mismatch}", "error")
                else:
                    self._count("no joints", odom.stamp)
                    missing = joints.pick(required, "position", at=odom.stamp,
                                          tolerance=tolerance).missing
                    yield Problem("no-joints", "no joint states for "
                                  f"{', '.join(missing) or 'some joints'} near odometry "
                                  f"stamp {odom.stamp:.3f} s: given up after "
                                  f"{joints.horizon:g} s of odometry ({self._said()})")
                continue
            q.popleft()
            yield odom
