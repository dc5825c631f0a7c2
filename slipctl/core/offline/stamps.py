"""Real-world sample times: their statistics, and a track put in time order (no ROS).

Recorded stamps are not a clock's ticks.  A motion-capture stream at 169 Hz has
intervals from microseconds (two samples delivered together, stamped on arrival)
to a fifth of a second (dropped frames), repeats a sample now and then, and a
bag may hold samples out of stamp order.  :func:`stamp_stats` measures that;
:func:`in_time_order` sorts the samples by stamp (stable) and merges samples with
the same stamp into one (their mean; quaternion rows are sign-aligned first by
the caller), so that the differentiation sees strictly increasing times.  Nothing
is dropped silently: the counts are in :class:`StampStats`.

Units: times [s].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

#: Intervals shorter than this count as "bunched" (delivered together) [s].
BUNCHED = 1e-3


@dataclass(frozen=True)
class StampStats:
    """Timing of one stream's samples, as recorded (before sorting).

    Attributes
    ----------
    samples : number of samples.
    median_dt, min_dt, max_dt : intervals between successive distinct stamps [s].
    bunched : fraction of those intervals under :data:`BUNCHED` (1 ms) [-].
    duplicates : samples sharing their stamp with an earlier one (merged).
    out_of_order : samples stamped earlier than the sample recorded before them.
    gaps : intervals longer than the ``gap`` given to :func:`stamp_stats`.
    gap : that threshold [s].
    """

    samples: int
    median_dt: float
    min_dt: float
    max_dt: float
    bunched: float
    duplicates: int
    out_of_order: int
    gaps: int
    gap: float

    def describe(self) -> str:
        """One line for a report."""
        if self.samples < 2:
            return f"{self.samples} samples"
        rate = 1.0 / self.median_dt if self.median_dt > 0 else float("inf")
        return (f"{self.samples} samples, median interval {self.median_dt * 1e3:.2f} ms "
                f"({rate:.0f} Hz), {self.min_dt * 1e6:.0f} us .. {self.max_dt:.3f} s, "
                f"{100 * self.bunched:.1f} % under {BUNCHED * 1e3:g} ms, "
                f"{self.duplicates} repeated stamps, {self.out_of_order} out of order, "
                f"{self.gaps} gaps over {self.gap:g} s")

    def to_dict(self) -> dict[str, float | int]:
        """The fields, for JSON."""
        return {"samples": self.samples, "median_dt_s": self.median_dt,
                "min_dt_s": self.min_dt, "max_dt_s": self.max_dt,
                "fraction_under_1ms": self.bunched, "duplicates": self.duplicates,
                "out_of_order": self.out_of_order, "gaps": self.gaps, "gap_s": self.gap}


def stamp_stats(t: FloatArray, gap: float = 0.1) -> StampStats:
    """Timing statistics of stamps ``t`` [s] in recorded order (see :class:`StampStats`)."""
    t = np.asarray(t, float)
    t = t[np.isfinite(t)]
    n = int(t.size)
    if n < 2:
        nan = float("nan")
        return StampStats(n, nan, nan, nan, 0.0, 0, 0, 0, gap)
    out_of_order = int(np.sum(np.diff(t) < 0.0))
    ts = np.sort(t, kind="stable")
    u = np.unique(ts)
    d = np.diff(u)
    if d.size == 0:
        return StampStats(n, 0.0, 0.0, 0.0, 1.0, n - 1, out_of_order, 0, gap)
    return StampStats(n, float(np.median(d)), float(d.min()), float(d.max()),
                      float(np.mean(d < BUNCHED)), n - int(u.size), out_of_order,
                      int(np.sum(d > gap)), gap)


def in_time_order(t: FloatArray, *columns: FloatArray
                  ) -> tuple[FloatArray, tuple[FloatArray, ...]]:
    """Samples sorted by time, rows with the same stamp merged (mean of each column).

    ``t`` (n,) [s], each column (n,) or (n, m); non-finite stamps are dropped (the
    caller counts them with :func:`stamp_stats`).  Returns strictly increasing times.
    """
    t = np.asarray(t, float)
    ok = np.isfinite(t)
    order = np.flatnonzero(ok)[np.argsort(t[ok], kind="stable")]
    ts = t[order]
    cols = [np.asarray(c, float)[order] for c in columns]
    if ts.size < 2 or np.all(np.diff(ts) > 0.0):
        return ts, tuple(cols)
    ut, inv, cnt = np.unique(ts, return_inverse=True, return_counts=True)
    merged = []
    for c in cols:
        acc = np.zeros((ut.size, *c.shape[1:]))
        np.add.at(acc, inv, c)
        merged.append(acc / cnt.reshape(-1, *([1] * (c.ndim - 1))))
    return ut, tuple(merged)
