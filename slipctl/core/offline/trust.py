"""How far an offline slip estimate can be believed (no ROS).

A median slip is a number whatever went in.  :func:`assess` measures what says
whether it means anything:

* the **fit** between the motion and the wheel speeds: the pooled correlation of
  ``|v_drive,i|`` with ``|r_s omega_i|`` at the clock offset used
  (:mod:`slipctl.core.offline.clock_offset`);
* the **fraction excluded**, of the encoder samples, and why (standstill, gaps,
  turning in place, ...), and the wheel samples kept;
* the **residual**: the RMS of ``v_drive,i - (1 - s_i) r_s omega_i`` over the kept
  samples, ``s_i`` the wheel's median slip [m/s], and relative to the RMS of
  ``v_drive``: what a constant slip per wheel leaves unexplained;
* the **track splits** per minute (persistent jumps of the pose track);
* **slip-blind** motion (:mod:`slipctl.core.inputs.slip_blind`): travel velocities
  that follow ``r_s omega`` with no residual are wheel odometry, which cannot see slip.

It warns (``Trust.warnings``, one clause each) when the correlation is under
0.8, most of the run is excluded, a wheel keeps under 50 samples, the relative
residual is over 0.3, the track was split more than 5 times a minute, or the
motion is slip-blind (``Trust.slip_blind``: the one line that says so).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from slipctl.core.inputs.slip_blind import describe, is_slip_blind, relative_residual

FloatArray = NDArray[np.float64]

MIN_CORRELATION = 0.8
MAX_EXCLUDED = 0.5
MIN_SAMPLES = 50
MAX_RELATIVE_RESIDUAL = 0.3
MAX_SPLITS_PER_MINUTE = 5.0


@dataclass(frozen=True)
class Trust:
    """The trust figures of one estimate (see the module docstring).

    Attributes
    ----------
    correlation : speed fit at the clock offset used [-].
    excluded : fraction of the encoder samples excluded [-].
    excluded_by_reason : reason -> fraction of the encoder samples [-].
    kept_per_wheel : wheel samples kept, per wheel.
    residual : RMS residual [m/s].
    relative_residual : residual over the RMS driven speed [-].
    splits_per_minute : persistent jumps of the pose track per minute [1/min].
    warnings : why not to believe it (empty: no reason found).
    blind_residual : residual of the best constant ratio per wheel, relative [-].
    slip_blind : the line saying the motion is wheel odometry (empty: it is not).
    """

    correlation: float
    excluded: float
    excluded_by_reason: tuple[tuple[str, float], ...]
    kept_per_wheel: tuple[int, ...]
    residual: float
    relative_residual: float
    splits_per_minute: float
    warnings: tuple[str, ...]
    blind_residual: float = float("nan")
    slip_blind: str = ""

    @property
    def believable(self) -> bool:
        """No warning."""
        return not self.warnings

    def named(self, source: str) -> Trust:
        """The same, the slip-blind line naming the motion ``source`` (a topic)."""
        if not (self.slip_blind and source):
            return self
        return replace(self, slip_blind=describe(self.blind_residual, source))

    def warning_line(self) -> str:
        """``warning: ...`` (empty when believable)."""
        if not self.warnings:
            return ""
        return "warning: do not trust this slip: " + "; ".join(self.warnings)

    def to_dict(self) -> dict[str, object]:
        """For JSON."""
        return {"correlation": self.correlation, "excluded_fraction": self.excluded,
                "excluded_fraction_by_reason": dict(self.excluded_by_reason),
                "kept_samples_per_wheel": list(self.kept_per_wheel),
                "residual_mps": self.residual, "relative_residual": self.relative_residual,
                "track_splits_per_minute": self.splits_per_minute,
                "believable": self.believable, "warnings": list(self.warnings),
                "blind_residual": self.blind_residual, "slip_blind": self.slip_blind}


def assess(correlation: float, row_excluded: Mapping[str, NDArray[np.bool_]],
           kept: NDArray[np.bool_], v_drive: FloatArray, surface: FloatArray,
           medians: FloatArray, splits: int, minutes: float) -> Trust:
    """The trust figures.

    ``row_excluded``: reason -> (n,) mask of the encoder samples it excluded (disjoint);
    ``kept`` (n, k); ``v_drive``, ``surface`` (n, k) [m/s]; ``medians`` (k,) [-];
    ``splits`` of the track over ``minutes`` [min] of motion.
    """
    n = max(1, kept.shape[0])
    by_reason = tuple((r, float(m.sum()) / n) for r, m in row_excluded.items() if m.any())
    excluded = float(sum(f for _, f in by_reason))
    med = np.nan_to_num(np.asarray(medians, float))
    res = np.where(kept, v_drive - (1.0 - med[None, :]) * surface, np.nan)
    ok = np.isfinite(res)
    residual = float(np.sqrt(np.mean(res[ok] ** 2))) if ok.any() else float("nan")
    scale = float(np.sqrt(np.mean(v_drive[ok] ** 2))) if ok.any() else float("nan")
    rel = residual / scale if scale > 0 else float("nan")
    per_min = splits / minutes if minutes > 0 else 0.0
    counts = tuple(int(c) for c in kept.sum(axis=0))
    w: list[str] = []
    if not correlation >= MIN_CORRELATION:
        w.append(f"the wheel speeds fit the motion poorly (correlation {correlation:.2f}, "
                 f"under {MIN_CORRELATION:g})")
    if excluded > MAX_EXCLUDED:
        top = max(by_reason, key=lambda x: x[1])
        w.append(f"{100 * excluded:.0f} % of the run excluded (most: {top[0]}, "
                 f"{100 * top[1]:.0f} %)")
    if min(counts) < MIN_SAMPLES:
        w.append(f"a wheel keeps {min(counts)} samples (under {MIN_SAMPLES})")
    if not (math.isfinite(rel) and rel <= MAX_RELATIVE_RESIDUAL):
        w.append(f"a constant slip per wheel leaves {100 * rel:.0f} % of the driven speed "
                 f"unexplained (residual {residual:.3f} m/s)")
    if per_min > MAX_SPLITS_PER_MINUTE:
        w.append(f"the pose track was split {per_min:.1f} times a minute (jumps): its "
                 "velocity is not reliable")
    blind_rel, moving = relative_residual(np.where(kept, v_drive, np.nan), surface)
    blind = describe(blind_rel, "the motion") if is_slip_blind(blind_rel, moving) else ""
    if blind:
        w.append("the motion is slip-blind: wheel odometry (see the line below)")
    return Trust(correlation, excluded, by_reason, counts, residual, rel, per_min, tuple(w),
                 blind_rel, blind)
