"""Body twist from a live pose stream (motion capture), causal (no ROS).

The live counterpart of :func:`slipctl.core.offline.trajectory.motion_from_poses`:
:class:`PoseDifferentiator` takes one pose sample at a time, as
``geometry_msgs/PoseStamped`` brings them, and gives the body motion from the
least-squares straight line through the samples of the last ``window`` [s]:

* the line's value and slope are those at the window's *mean sample time*, so the
  result is stamped there (about ``window / 2`` behind the newest sample), and the
  consumer pairs it with the encoders by that stamp.  The slope of a least-squares
  line is the derivative at the mean time exactly for linear motion, whatever the
  spacing of the stamps; for an acceleration ``a`` it is off by
  ``a/2 * m3 / m2`` (third over second central moment of the window's times), zero
  for symmetric spacing and never more than ``a * window / 2``: jittered or bunched
  stamps give no bias at constant speed;
* attitude = the line's value of the rotation matrix entries made orthonormal
  again, body angular velocity = vee(R^T dR/dt), body velocity = R^T dp/dt.

Real stamps (docs/bags.md, :mod:`slipctl.core.offline.stamps`) are handled as the
bag tools handle them: a sample with the stamp of the previous one is merged into
it (mean), a sample stamped earlier than the newest is put in its place while it
is inside the window (else dropped), a pause over ``max_gap`` restarts the window.
Glitches: a sample farther from the window's line, extrapolated to its stamp,
than ``max(n_sigma * scale, min_jump)`` (``scale`` = 1.4826 x the median of the
recent accepted residuals), or turned farther from the newest accepted attitude
than ``min_angle + max_rate * dt``, is rejected; rejections that persist over
``jump_window`` [s] are a jump (the tracker re-initialised): the window restarts
on the new track.  Held poses (motion capture repeating its last pose with fresh
stamps) are dropped by the offline rule (:class:`slipctl.core.inputs.holds.HoldTracker`)
before anything else, so that the catch-up is continuous motion.  Every such event
is counted in :attr:`PoseDifferentiator.counts`.

Units: times [s], positions [m], velocities [m/s], angular velocities [rad/s];
rotations R = base -> world.
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from slipctl.core.inputs.holds import HoldTracker
from slipctl.core.kinematics.rotations import quat_matrix_into, quaternion_from_rotation
from slipctl.core.validation import bounded, check_bounds

FloatArray = NDArray[np.float64]

#: Recent accepted residuals kept for the robust scale.
RESIDUALS = 200
#: Stamps closer than this are the same sample [s].
SAME_STAMP = 1e-9


@dataclass(frozen=True)
class PoseRateParams:
    """Settings of :class:`PoseDifferentiator` (SI units; module docstring)."""

    window: float = bounded(0.1, "pose differentiation: width of the causal least-squares "
                            "window [s]", lo=0.005, hi=5.0)
    min_samples: int = bounded(3, "pose differentiation: samples a window needs",
                               lo=2, hi=1000)
    max_gap: float = bounded(0.25, "pose differentiation: a longer pause between pose "
                             "samples restarts the window [s]", lo=0.001, hi=60.0)
    n_sigma: float = bounded(6.0, "pose glitches: rejection threshold in robust standard "
                             "deviations [-]", lo=1.0, hi=100.0)
    min_jump: float = bounded(0.02, "pose glitches: never reject a sample closer than "
                              "this to the window's line [m]", lo=0.0, hi=100.0)
    min_angle: float = bounded(0.1, "pose glitches: never reject an attitude turned less "
                               "than this [rad]", lo=0.0, hi=math.pi)
    max_rate: float = bounded(10.0, "pose glitches: believable attitude rate [rad/s]",
                              lo=0.0, hi=1000.0)
    jump_window: float = bounded(0.1, "pose glitches: rejections persisting this long "
                                 "are a jump, the track restarts [s]", lo=0.0, hi=10.0)

    def __post_init__(self) -> None:
        check_bounds(self, "pose_rate")


@dataclass(frozen=True)
class BodyMotion:
    """One output: the motion at ``stamp`` [s] (the window's mean sample time).

    ``position`` (3,) [m] and ``R`` (3, 3) base -> world; ``v_body`` [m/s] and
    ``w_body`` [rad/s] (3,) in the base frame; ``samples``: how many poses the
    window held.
    """

    stamp: float
    position: FloatArray
    R: FloatArray
    v_body: FloatArray
    w_body: FloatArray
    samples: int


class _Sample:
    """One kept pose: ``row`` = (t, p (3), R entries (9) row-major), ``q`` its
    sign-aligned unit quaternion, ``n`` the samples merged into it."""

    __slots__ = ("n", "q", "row")

    def __init__(self, t: float, p: FloatArray, q: FloatArray) -> None:
        self.row = np.concatenate([[t], p, _rotation(q)])
        self.q = q
        self.n = 1

    @property
    def t(self) -> float:
        return float(self.row[0])

    @property
    def p(self) -> FloatArray:
        return self.row[1:4]

    def merge(self, p: FloatArray, q: FloatArray) -> None:
        """Average another sample with the same stamp into this one."""
        n = self.n
        self.q = (self.q * n + q) / (n + 1)
        self.q /= float(np.linalg.norm(self.q))
        self.row[1:4] = (self.row[1:4] * n + p) / (n + 1)
        self.row[4:] = _rotation(self.q)
        self.n = n + 1


def _rotation(q: FloatArray) -> FloatArray:
    R = np.empty((3, 3))
    quat_matrix_into(float(q[0]), float(q[1]), float(q[2]), float(q[3]), R)
    return R.reshape(9)


def _median(values: deque[float]) -> float:
    """The median of ``values`` (non-empty), as ``np.median`` gives it (the mean of the
    two middle values of an even count), without its ~60 us of overhead."""
    v = sorted(values)
    n = len(v)
    return v[n // 2] if n % 2 else (v[n // 2 - 1] + v[n // 2]) / 2.0


def _orthonormal(M: FloatArray) -> FloatArray:
    """The rotation nearest a mean of rotation matrices (through its quaternion:
    Shepperd's method, then normalised; second order in the spread, as the polar
    factor)."""
    R = np.empty((3, 3))
    quat_matrix_into(*quaternion_from_rotation(M), R)
    return R


class PoseDifferentiator:
    """Causal body twist of a pose stream; one :meth:`update` per sample."""

    def __init__(self, params: PoseRateParams = PoseRateParams()) -> None:
        self.params = params
        self.counts: dict[str, int] = dict.fromkeys(
            ("samples", "merged", "held", "late", "dropped_late", "outliers", "jumps",
             "gaps"), 0)
        #: The held poses (the same pose repeated with fresh stamps), dropped.
        self.holds = HoldTracker()
        self.reset()

    def reset(self) -> None:
        """Forget the window (the counts stay)."""
        self._win: list[_Sample] = []
        self._cand: list[_Sample] = []
        self._res: deque[float] = deque(maxlen=RESIDUALS)
        self._scale = 0.0
        self._line: tuple[float, FloatArray, FloatArray] | None = None
        self._last_out = -math.inf

    def update(self, t: float, position: FloatArray, quaternion: FloatArray
               ) -> tuple[BodyMotion | None, str]:
        """Fold in the pose at ``t`` [s] (position [m], unit quaternion x, y, z, w).

        Returns ``(motion or None, what happened)``: ``"ok"``, ``"filling"`` (the
        window is too short yet), ``"merged"`` (same stamp as the previous sample),
        ``"late"`` (out of order, put in its place), ``"dropped late"`` (out of order
        and older than the window), ``"outlier"``, ``"jump"`` (track restarted),
        ``"gap"`` (window restarted after a pause), ``"held"`` (the last pose repeated
        with a fresh stamp: dropped, :mod:`slipctl.core.inputs.holds`).  The caller
        checks finiteness.
        """
        f = self.params
        self.counts["samples"] += 1
        p = np.asarray(position, float).reshape(3)
        q = np.asarray(quaternion, float).reshape(4)
        q = q / float(np.linalg.norm(q))
        if self.holds.held(t, p, q):
            self.counts["held"] += 1
            return None, "held"
        w = self._win
        if w:
            if float(q @ w[-1].q) < 0.0:
                q = -q
            last = w[-1].t
            if abs(t - last) <= SAME_STAMP:
                w[-1].merge(p, q)
                self.counts["merged"] += 1
                return None, "merged"
            if t < last:
                if t <= last - f.window or t <= self._last_out:
                    self.counts["dropped_late"] += 1
                    return None, "dropped late"
                k = bisect.bisect([s.t for s in w], t)
                w.insert(k, _Sample(t, p, q))
                self.counts["late"] += 1
                return None, "late"
            if t - last > f.max_gap:
                self.counts["gaps"] += 1
                self.reset()
                self._win.append(_Sample(t, p, q))
                return None, "gap"
        sample = _Sample(t, p, q)
        if self._glitch(sample):
            self._cand.append(sample)
            if self._cand[-1].t - self._cand[0].t >= f.jump_window and \
                    len(self._cand) >= f.min_samples:
                self.counts["jumps"] += 1
                cand = self._cand
                self.reset()
                self._win.extend(cand)
                return None, "jump"
            self.counts["outliers"] += 1
            return None, "outlier"
        self._cand.clear()
        w.append(sample)
        while w and w[0].t < t - f.window:
            w.pop(0)
        return self._fit()

    def _glitch(self, s: _Sample) -> bool:
        f = self.params
        w = self._win
        if not w:
            return False
        dt = s.t - w[-1].t
        ang = 2.0 * math.acos(min(1.0, abs(float(s.q @ w[-1].q))))
        if ang > f.min_angle + f.max_rate * dt:
            return True
        if self._line is None:
            return False
        tm, p0, v = self._line       # the latest window's line (kept samples only)
        r = float(np.linalg.norm(s.p - p0 - v * (s.t - tm)))
        if r > max(f.n_sigma * self._scale, f.min_jump):
            return True
        self._res.append(r)
        if len(self._res) >= 10 and len(self._res) % 10 == 0:
            self._scale = 1.4826 * _median(self._res)
        return False

    def _fit(self) -> tuple[BodyMotion | None, str]:
        f = self.params
        w = self._win
        if len(w) < f.min_samples or w[-1].t - w[0].t < 0.5 * f.window:
            self._line = None
            return None, "filling"
        Y = np.array([x.row for x in w])            # (n, 13): t, p, R entries
        mean = Y.mean(axis=0)
        tc = Y[:, 0] - mean[0]
        slope = (tc @ (Y[:, 1:] - mean[1:])) / float(tc @ tc)
        tm = float(mean[0])
        self._line = (tm, mean[1:4], slope[:3])
        if tm <= self._last_out:
            return None, "filling"
        self._last_out = tm
        R = _orthonormal(mean[4:].reshape(3, 3))
        W = R.T @ slope[3:].reshape(3, 3)           # R^T dR/dt, skew for a rotation
        w_body = 0.5 * np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]])
        return BodyMotion(tm, mean[1:4].copy(), R, R.T @ slope[:3], w_body, len(w)), "ok"
