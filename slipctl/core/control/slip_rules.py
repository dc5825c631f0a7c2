"""The offline estimator's exclusions applied live, and the trust of each estimate (no ROS).

``bag slip`` (:mod:`slipctl.core.offline.wheel_slip`) leaves samples out before it
takes a median; the live estimator must not publish them as if they were good.
:class:`SlipRules` takes each live estimate with the odometry sample it was computed
on and says, per wheel, whether the slip is kept; an excluded wheel's slip is NaN.
The rules are the offline ones, with the same defaults:

* ``standstill``: body speed, the wheel speed the yaw rate gives at the half track, and
  every ``|r_s omega|`` under ``v_min`` [m/s];
* ``turning in place``: the turn radius ``|v| / |omega_z|`` under ``min_turn_radius``
  [m] (default the half track);
* ``clock offset unknown``: the clock offset between the motion and the encoders is
  being estimated and not found yet (:mod:`slipctl.core.control.live_offset`);
* ``pose held``: the motion-capture stream held its pose over half of its recent
  time (:attr:`slipctl.core.inputs.odometry.PoseIntake.held_recently`; offline, a
  track held most of its time is refused);
* ``motion gap``: more than ``max_gap`` [s] since the previous odometry sample (held
  poses dropped, rejected glitches, a split track, lost messages);
* ``slip-blind`` (the odometry follows the wheel speeds with no residual,
  :mod:`slipctl.core.inputs.slip_blind`) is recorded in the status, not excluded: a
  steady run on uniform ground looks the same for a while;
* a single wheel whose ``|v_lon|`` and ``|r_s omega|`` are both under ``v_min``.

:class:`SlipStatus` (``SlipRules.status``) is the trust record for /diagnostics: the
estimates seen, the fraction excluded by reason, the kept samples and the running
median per wheel (over the last ``MEDIAN_SAMPLES``), as text values.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipctl.core.control.live_offset import GIVEN, OffsetState
from slipctl.core.health import Level
from slipctl.core.validation import ParameterError, check_range

FloatArray = NDArray[np.float64]

#: Kept slips per wheel behind the running median.
MEDIAN_SAMPLES = 5000
REASONS = ("clock offset unknown", "pose held", "standstill", "turning in place",
           "motion gap")


@dataclass(frozen=True)
class Verdict:
    """One estimate judged: ``slip`` [-] with NaN where excluded, ``kept`` per wheel,
    ``reason`` of a whole-sample exclusion ('' when none)."""

    slip: FloatArray
    kept: NDArray[np.bool_]
    reason: str


#: The window [s] of odometry stamps over which dropped odometry samples make the trust
#: a warning (:attr:`SlipStatus.dropped_recent`).
DROP_WINDOW = 10.0


@dataclass(frozen=True)
class SlipStatus:
    """The trust of the live estimate so far (:class:`SlipRules`)."""

    estimates: int
    excluded: tuple[tuple[str, float], ...]
    kept_per_wheel: tuple[int, ...]
    medians: tuple[float, ...]
    slip_blind: bool
    clock: OffsetState = GIVEN
    #: odometry samples dropped from the wait for their joint samples, by reason
    #: (:data:`slipctl.core.inputs.chain_joints.DROP_REASONS`), and how many of them in
    #: the last :data:`DROP_WINDOW` seconds of odometry
    dropped: tuple[tuple[str, int], ...] = ()
    dropped_recent: int = 0

    def to_dict(self) -> dict[str, str]:
        """Key-value text for /diagnostics (never a non-finite number)."""
        c = self.clock
        out = {"estimates": str(self.estimates),
               "slip_blind": "yes" if self.slip_blind else "no",
               "clock_offset_s": f"{c.offset:+.4f}", "clock_offset_source": c.source}
        if math.isfinite(c.correlation):
            out["clock_offset_correlation"] = f"{c.correlation:.3f}"
        out.update({f"excluded {r}": f"{100 * f:.1f} %" for r, f in self.excluded})
        out.update({f"odometry dropped {r}": str(n) for r, n in self.dropped})
        if self.dropped:
            out[f"odometry dropped in the last {DROP_WINDOW:g} s"] = str(self.dropped_recent)
        for i, (n, m) in enumerate(zip(self.kept_per_wheel, self.medians, strict=True)):
            out[f"wheel {i} kept"] = str(n)
            out[f"wheel {i} median"] = f"{m:.4f}" if math.isfinite(m) else "n/a"
        return out

    def level(self) -> tuple[Level, str]:
        """The /diagnostics level and message of this trust record."""
        c = self.clock
        if self.slip_blind:
            return Level.WARN, ("the odometry follows the wheel speeds with no residual "
                                "(slip-blind): the slip it gives is 1 - r/r_s, not the ground's")
        if c.source == "not found":
            return Level.WARN, f"clock offset not found: {c.why}; no estimate trusted"
        if self.dropped_recent:
            so_far = ", ".join(f"{r} {n}" for r, n in self.dropped if n)
            return Level.WARN, (f"{self.dropped_recent} odometry samples dropped in the last "
                                f"{DROP_WINDOW:g} s waiting for their joint states (so far: "
                                f"{so_far}): the estimates are thinned; check the joint "
                                "states' rate and stamps, and the machine's load")
        if not c.known:
            return Level.OK, "estimating the clock offset: no estimate trusted yet"
        if not self.estimates:
            return Level.OK, "no estimate yet"
        kept = sum(self.kept_per_wheel) / (len(self.kept_per_wheel) * self.estimates)
        out = ", ".join(f"{r} {100 * f:.0f} %" for r, f in self.excluded)
        return Level.OK, (f"{100 * kept:.0f} % of the wheel estimates trusted"
                          + (f" (excluded: {out})" if out else "")
                          + f"; clock offset {c.offset:+.4f} s ({c.source})")


class SlipRules:
    """The exclusions of one rover's live estimates (module docstring).

    ``half_track`` [m]: the turning-in-place radius unless ``min_turn_radius`` [m] is
    given; ``v_min`` [m/s] the standstill speed; ``max_gap`` [s] the motion gap.
    """

    def __init__(self, n_wheels: int, half_track: float, v_min: float = 0.02,
                 max_gap: float = 0.1, min_turn_radius: float | None = None) -> None:
        check_range("slip_rules.v_min", v_min, 0.0, None)
        check_range("slip_rules.max_gap", max_gap, 0.0, None, lo_open=True)
        self.n, self.v_min, self.max_gap = n_wheels, v_min, max_gap
        self.r_min = half_track if min_turn_radius is None else min_turn_radius
        self._last: float | None = None
        self._kept: list[deque[float]] = [deque(maxlen=MEDIAN_SAMPLES)
                                          for _ in range(n_wheels)]
        self._counts = dict.fromkeys(REASONS, 0)
        self._kept_n = [0] * n_wheels
        self._seen = 0
        self._blind = False

    def reset(self) -> None:
        """The next sample starts afresh (a filter restart); the statistics stay."""
        self._last = None

    def judge(self, stamp: float, v_body: ArrayLike, w_body: ArrayLike, slip: ArrayLike,
              v_lon: ArrayLike, surface: ArrayLike, slip_blind: bool = False,
              veto: str = "") -> Verdict:
        """The verdict on the estimate ``slip`` (k,) [-] at odometry ``stamp`` [s], body
        twist ``v_body`` [m/s], ``w_body`` [rad/s], wheel travel ``v_lon`` and
        ``surface`` = r_s omega (k,) [m/s]; ``veto``: the caller's reason to exclude
        the whole sample ('' none; ``clock offset unknown`` or ``pose held``, which
        the estimate's inputs say: :mod:`slipctl.core.control.slip_tracking`)."""
        v, w = np.asarray(v_body, float), np.asarray(w_body, float)
        s, vl, u = (np.asarray(a, float) for a in (slip, v_lon, surface))
        speed = math.hypot(float(v[0]), float(v[1]))
        turn = abs(float(w[2])) * self.r_min
        gap = self._last is not None and stamp - self._last > self.max_gap
        self._last = stamp
        self._seen += 1
        self._blind = slip_blind
        reason = ""
        if veto:
            if veto not in REASONS:
                raise ParameterError(f"slip_rules.veto = {veto!r} is not one of {REASONS}")
            reason = veto
        elif gap:
            reason = "motion gap"
        elif speed < self.v_min and turn < self.v_min and bool(np.all(np.abs(u) < self.v_min)):
            reason = "standstill"
        elif speed < turn:
            reason = "turning in place"
        kept = np.isfinite(s) & (np.maximum(np.abs(vl), np.abs(u)) >= self.v_min)
        if reason:
            self._counts[reason] += 1
            kept[:] = False
        for i in np.flatnonzero(kept):
            self._kept[i].append(float(s[i]))
            self._kept_n[i] += 1
        return Verdict(np.where(kept, s, np.nan), kept, reason)

    @property
    def status(self) -> SlipStatus:
        """The trust record now (the clock offset given: see SlipTracker.status)."""
        n = max(self._seen, 1)
        return SlipStatus(self._seen, tuple((r, c / n) for r, c in self._counts.items() if c),
                          tuple(self._kept_n),
                          tuple(float(np.median(k)) if k else math.nan for k in self._kept),
                          self._blind)
