"""The clock offset between the motion and the encoders, given or found live (no ROS).

``bag slip`` finds the offset (motion clock minus encoder clock) over the whole run
(:mod:`slipctl.core.offline.clock_offset`): the lag that best correlates each wheel's
``|v_drive|`` (from the motion) with its ``|r_s omega|`` (from the encoders).  Live,
:class:`LiveClockOffset` applies the same search over a sliding window of the
estimator's own samples: at each odometry stamp ``t`` (on the encoder clock, the
offset in force ``c`` taken off) the filtered driven speed ``V(t)`` and surface speed
``U(t)`` of every wheel.  ``U(t)`` is ``r_s omega`` at encoder time ``t``, ``V(t)`` the
motion at motion time ``t + c``; the lag ``L`` that maximises the pooled correlation
of ``|U(t)|`` with ``|V(t + L)|`` is therefore what the offset in force lacks: the
offset becomes ``c + L``.  Both series went through the same filter at the same
stamps, so the filter shifts neither.  ``V`` is interpolated only between samples
at most ``max_gap`` apart (holds dropped, lost frames: not measured there).

Each fit (every ``every`` [s] of data once the window spans ``window`` [s]) is
judged as offline:

* **found** (correlation at least 0.8, inside ``+- max_offset``): a lag over
  ``RESOLUTION`` changes the offset in force (the caller restarts its filter; the
  window starts afresh, its samples paired at the old offset): at once while the
  offset is not known, else only when the next fit finds the same offset (one
  window of lost messages can mislead a fit); a smaller lag confirms it;
* **not found, and it does not matter**: no wheel's speed varies, or the best lag
  is at the end of the range, and the window's median slips at the lags
  ``-max_offset``, 0 and ``+max_offset`` agree within 0.01 (steady speeds: the
  offset neither shows nor matters): the offset in force is kept, known;
* **not found, and it matters** (or the speeds do not match at any lag, correlation
  under 0.8: the slip would mean nothing): said (:attr:`OffsetState.why`); until an
  offset has been found once, it is unknown (the caller's estimates not trusted).

``window`` 0: the offset is given, never estimated.  Units: times [s], speeds [m/s].
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipctl.core.lazy import LazyModule
from slipctl.core.offline.clock_offset import (
    MIN_CORRELATION,
    OffsetFit,
    find_offset,
    pooled_correlation,
)
from slipctl.core.validation import check_range

if TYPE_CHECKING:
    from slipctl.core.terramechanics import slip
else:   # numba at the first estimate, not at import (the mux imports this module)
    slip = LazyModule("slipctl.core.terramechanics.slip", globals(), "slip")

FloatArray = NDArray[np.float64]

#: A found lag under this leaves the offset in force [s]: a 20 s window of the
#: constructed mecanum run fits within 1-8 ms of the truth, a 10 s one within 30 ms
#: (slow speed changes make the correlation flat about its peak); chasing that noise
#: would restart the filter for nothing.
RESOLUTION = 0.01
#: A wheel speed varying less than this over the window is left out of the fit [m/s].
MIN_SPREAD = 1e-3
#: Median slips that move less than this over the search range: the offset does not
#: matter (as :data:`slipctl.core.offline.wheel_slip.OFFSET_INSENSITIVE`) [-].
INSENSITIVE = 0.01


@dataclass(frozen=True)
class OffsetState:
    """The offset in force and where it comes from.

    ``offset`` [s] motion clock minus encoder clock; ``source`` one of ``given``,
    ``estimating`` (no fit yet), ``estimated``, ``does not matter``, ``not found``;
    ``known``: the estimates may be trusted; ``correlation`` [-] of the latest fit
    (NaN: none); ``why`` the latest fit's failure ('' when none); ``fits`` so far.
    """

    offset: float
    source: str
    known: bool
    correlation: float = math.nan
    why: str = ""
    fits: int = 0


#: An offset of 0 s, given: two streams on one clock.
GIVEN = OffsetState(0.0, "given", True)


class LiveClockOffset:
    """The offset in force, refined over a sliding window (module docstring)."""

    def __init__(self, offset: float = 0.0, window: float = 0.0, max_offset: float = 1.0,
                 max_gap: float = 0.1, every: float | None = None) -> None:
        check_range("clock_offset", offset, -1e6, 1e6)
        check_range("clock_offset_window", window, 0.0, 3600.0)
        check_range("clock_offset.max_offset", max_offset, 0.0, 60.0, lo_open=True)
        self.window, self.max_offset, self.max_gap = window, max_offset, max_gap
        self.every = window / 4.0 if every is None else every
        self._t: deque[float] = deque()
        self._v: deque[FloatArray] = deque()
        self._u: deque[FloatArray] = deque()
        self._next = -math.inf
        self._candidate = math.nan
        self.state = (OffsetState(offset, "given", True) if window <= 0.0
                      else OffsetState(offset, "estimating", False))

    @property
    def offset(self) -> float:
        """The offset in force [s]."""
        return self.state.offset

    def add(self, t: float, v_drive: ArrayLike, surface: ArrayLike, r_s: float,
            v_min: float) -> OffsetState | None:
        """One estimate at stamp ``t`` [s] (encoder clock): the filtered driven speeds
        ``v_drive`` and ``r_s omega`` ``surface`` (k,) [m/s]; ``r_s`` [m], ``v_min``
        [m/s] for the slips of the does-not-matter test.  The new state when a fit ran
        (and the offset may have changed), else None."""
        if self.window <= 0.0:
            return None
        if self._t and t <= self._t[-1]:
            self.clear()                   # the stamps went back: a new window
        self._t.append(t)
        self._v.append(np.abs(np.asarray(v_drive, float)))
        self._u.append(np.asarray(surface, float))
        while self._t and self._t[0] < t - self.window:
            self._t.popleft()
            self._v.popleft()
            self._u.popleft()
        if t - self._t[0] < 0.95 * self.window or t < self._next:
            return None
        self._next = t + self.every
        return self._fit(r_s, v_min)

    def clear(self) -> None:
        """Forget the window (the offset in force stays)."""
        self._t.clear()
        self._v.clear()
        self._u.clear()
        self._next = -math.inf

    def _shifted(self, lag: float) -> FloatArray:
        """``|V(t + lag)|`` (n, k) at the window's stamps, NaN outside the window and
        across samples more than ``max_gap`` apart."""
        t = np.asarray(self._t)
        v = np.asarray(self._v)
        at = t + lag
        k = np.clip(np.searchsorted(t, at), 1, len(t) - 1)
        bad = (at < t[0]) | (at > t[-1]) | (t[k] - t[k - 1] > self.max_gap)
        out = np.stack([np.interp(at, t, v[:, j]) for j in range(v.shape[1])], axis=1)
        out[bad] = np.nan
        return out

    def _fit(self, r_s: float, v_min: float) -> OffsetState:
        u = np.abs(np.asarray(self._u))
        # a wheel whose speed does not vary (under 1 mm/s) says nothing of the lag (its
        # correlation would be that of rounding noise)
        u[:, np.nanstd(u, axis=0) < MIN_SPREAD] = np.nan
        fit: OffsetFit = find_offset(lambda lag: pooled_correlation(u, self._shifted(lag)),
                                     self.max_offset)
        old = self.state
        n = old.fits + 1
        if fit.found:
            new = old.offset + fit.offset
            # a known offset moves only when two fits in a row say so (a clock does
            # not jump often; one window of lost messages may mislead a fit)
            moves = abs(fit.offset) > RESOLUTION and (
                not old.known or abs(new - self._candidate) <= RESOLUTION)
            self._candidate = new if abs(fit.offset) > RESOLUTION else math.nan
            self.state = OffsetState(new if moves else old.offset, "estimated", True,
                                     fit.correlation, "", n)
            if moves:
                self.clear()
                self._candidate = math.nan
            return self.state
        unmatched = math.isfinite(fit.correlation) and fit.correlation < MIN_CORRELATION
        if not unmatched and self._insensitive(r_s, v_min):
            self.state = OffsetState(old.offset, old.source if old.known
                                     else "does not matter", True, fit.correlation,
                                     fit.why, n)
            return self.state
        self.state = OffsetState(old.offset, old.source if old.known else "not found",
                                 old.known, fit.correlation, fit.why, n)
        return self.state

    def _insensitive(self, r_s: float, v_min: float) -> bool:
        """Whether the window's median slips move less than INSENSITIVE over the lags
        ``-max_offset``, 0, ``+max_offset`` (driven speeds signless: the magnitudes)."""
        u = np.abs(np.asarray(self._u))
        meds = []
        for lag in (-self.max_offset, 0.0, self.max_offset):
            v = self._shifted(lag)
            moving = np.isfinite(v) & (np.maximum(v, u) >= max(v_min, 0.02))
            with np.errstate(invalid="ignore"):
                s = slip.slip_ratio(np.where(moving, v, 0.0), u / r_s, r_s, v_min)
            s = np.where(moving, s, np.nan)
            if not np.isfinite(s).any(axis=0).all():
                return False
            meds.append(np.nanmedian(s, axis=0))
        return float(np.max(np.ptp(np.array(meds), axis=0))) <= INSENSITIVE
