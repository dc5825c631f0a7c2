"""Sample times as real recorders give them: the timing of a motion-capture stream.

Measured on a real 4-wheel mecanum robot's OptiTrack PoseStamped topic (issue 21):
about 169 Hz, intervals from 6 us to 0.2 s around a 5.9 ms median, 4 % of them
under 1 ms.  :func:`recorded_times` builds such a stream from a 169 Hz grid:

* jitter: every stamp moved by N(0, 0.3 ms);
* late samples: a fraction ``late`` is stamped 4.9 .. 5.8 ms late, so the next
  interval is under 1 ms (the pose is of its stamp: the exposure was late);
* bursts: a few times a minute, 3 .. 6 samples delivered together and stamped
  6 .. 50 us apart at the arrival of the last (their poses are of the earlier
  true times: a stamp error of up to five periods);
* gaps: a few times a minute, 5 .. 33 samples dropped (up to 0.2 s);
* repeats: a fraction ``dup`` of the samples recorded twice (same stamp, same pose);
* out of order: a fraction ``swap`` of neighbours recorded in swapped order.

Returns the true times (when each pose was measured) and the stamps, in the
recorded order.
"""

from __future__ import annotations

import numpy as np


def recorded_times(duration: float, rng: np.random.Generator, rate: float = 169.0,
                   late: float = 0.045, bursts_per_min: float = 6.0,
                   gaps_per_min: float = 6.0, dup: float = 0.005, swap: float = 0.005
                   ) -> tuple[np.ndarray, np.ndarray]:
    """(true times [s], stamps [s]) in recorded order (see the module docstring)."""
    n = int(duration * rate)
    grid = np.arange(n) / rate
    true = grid + rng.normal(0.0, 3e-4, n)
    lt = rng.random(n) < late
    true[lt] += rng.uniform(4.9e-3, 5.8e-3, int(lt.sum()))
    true = np.sort(np.clip(true, 0.0, duration))
    stamp = true.copy()
    minutes = duration / 60.0
    for _ in range(rng.poisson(bursts_per_min * minutes)):
        k, m = int(rng.integers(10, n - 10)), int(rng.integers(3, 7))
        last = true[k + m - 1]
        stamp[k:k + m] = last + np.cumsum(rng.uniform(6e-6, 5e-5, m)) - 5e-5 * m
    keep = np.ones(n, bool)
    for _ in range(rng.poisson(gaps_per_min * minutes)):
        k = int(rng.integers(10, n - 40))
        keep[k:k + int(rng.integers(5, 34))] = False
    idx = np.flatnonzero(keep)
    rep = idx[rng.random(idx.size) < dup]
    idx = np.sort(np.concatenate([idx, rep]), kind="stable")
    sw = np.flatnonzero(rng.random(idx.size - 1) < swap)
    for i in sw:
        idx[i], idx[i + 1] = idx[i + 1], idx[i]
    return true[idx], stamp[idx]
