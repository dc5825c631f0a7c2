"""Odometry that cannot see slip: a body speed that follows the wheel speeds exactly (no ROS).

Most rovers' /odom is wheel odometry (diff_drive_controller and the like): its velocity
is ``r * omega`` by construction, so every wheel's travel velocity is a fixed multiple
of its ``r_s * omega`` and the slip comes out ``1 - r / r_s`` on any ground (0.05 for
El-Dorado II's lugged wheel when the odometry uses the wheel radius, 0 when it uses
``r_s``).  A source that sees the ground (visual odometry, motion capture, GNSS, a fusion
of them) leaves a residual: the slip changes with the terrain and the load, and the
sensor has noise of its own.

The test (the same offline and live): per wheel, the least-squares ratio ``c_i`` of the
travel velocity ``v_i`` to ``r_s omega_i`` over the moving samples, and the RMS of
``v_i - c_i r_s omega_i`` relative to the RMS of ``v_i``, pooled over the wheels.
Under ``MAX_RESIDUAL`` (0.2 %) over at least ``MIN_SAMPLES`` moving samples the
odometry is *slip-blind*.  For scale: motion capture with 0.3 mm of noise on a rig of
constant slip leaves 0.6 %; wheel odometry interpolated between its own stamps under
0.01 %.

* :func:`relative_residual`: on arrays (the offline ``bag slip``);
* :class:`SlipBlindCheck`: sample by sample with exponential forgetting over
  ``window`` [s] (the live estimator).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipctl.core.validation import check_range

FloatArray = NDArray[np.float64]

MAX_RESIDUAL = 0.002
MIN_SAMPLES = 50
V_MIN = 0.02


def _residual(svv: FloatArray, svs: FloatArray, sss: FloatArray) -> float:
    """Pooled relative residual from per-wheel sums of v^2, v s and s^2."""
    ok = sss > 0.0
    if not ok.any() or float(np.sum(svv[ok])) <= 0.0:
        return math.nan
    res = np.sum(np.maximum(svv[ok] - svs[ok] ** 2 / sss[ok], 0.0))
    return float(math.sqrt(res / float(np.sum(svv[ok]))))


def relative_residual(v_drive: ArrayLike, surface: ArrayLike, v_min: float = V_MIN
                      ) -> tuple[float, int]:
    """(relative residual [-], moving samples) of travel velocities ``v_drive`` (n, k)
    [m/s] against ``surface`` = ``r_s omega`` (n, k) [m/s] (NaN ignored; a sample is
    moving where ``|v|`` or ``|r_s omega|`` is at least ``v_min`` [m/s])."""
    v = np.asarray(v_drive, float)
    s = np.asarray(surface, float)
    use = np.isfinite(v) & np.isfinite(s) & (np.maximum(np.abs(v), np.abs(s)) >= v_min)
    v0, s0 = np.where(use, v, 0.0), np.where(use, s, 0.0)
    rel = _residual(np.sum(v0 * v0, axis=0), np.sum(v0 * s0, axis=0), np.sum(s0 * s0, axis=0))
    return rel, int(use.sum())


def is_slip_blind(residual: float, samples: int) -> bool:
    """The verdict: enough moving samples and a residual under ``MAX_RESIDUAL``."""
    return samples >= MIN_SAMPLES and math.isfinite(residual) and residual < MAX_RESIDUAL


def describe(residual: float, source: str = "the odometry") -> str:
    """The one line said when the odometry is slip-blind."""
    return (f"{source} follows the wheel speeds with no residual ({100 * residual:.3f} % of "
            f"the driven speed, under {100 * MAX_RESIDUAL:g} %): it is wheel odometry "
            "(v = r * omega), which cannot see slip; the slip reads 1 - r/r_s on any ground. "
            "Give a motion source that sees the ground (visual odometry, motion capture, "
            "GNSS or a fusion of them: docs/interfaces.md)")


@dataclass(frozen=True)
class SlipBlindStatus:
    """What :class:`SlipBlindCheck` says now: ``residual`` [-] (NaN: not measured yet),
    the weight of moving ``samples`` behind it, and ``blind``."""

    residual: float
    samples: float
    blind: bool

    def to_dict(self) -> dict[str, object]:
        """For /diagnostics and JSON (text, never a non-finite number)."""
        return {"relative_residual": "n/a" if not math.isfinite(self.residual)
                else f"{self.residual:.5f}", "moving_samples": f"{self.samples:.0f}",
                "slip_blind": "yes" if self.blind else "no"}


class SlipBlindCheck:
    """The test one sample at a time: sums forgotten with time constant ``window`` [s]."""

    def __init__(self, n_wheels: int, window: float = 20.0, v_min: float = V_MIN) -> None:
        check_range("slip_blind.window", window, 0.0, None, lo_open=True)
        self.window, self.v_min = window, v_min
        self._svv = np.zeros(n_wheels)
        self._svs = np.zeros(n_wheels)
        self._sss = np.zeros(n_wheels)
        self._n = 0.0

    def reset(self) -> None:
        """Forget every sample."""
        self._svv[:] = self._svs[:] = self._sss[:] = 0.0
        self._n = 0.0

    def update(self, v_drive: ArrayLike, surface: ArrayLike, dt: float) -> SlipBlindStatus:
        """Add one sample: travel velocities and ``r_s omega`` per wheel [m/s], ``dt``
        [s] since the previous one; a non-finite or resting wheel adds nothing."""
        v, s = np.asarray(v_drive, float), np.asarray(surface, float)
        keep = math.exp(-max(dt, 0.0) / self.window) if math.isfinite(dt) else 1.0
        use = np.isfinite(v) & np.isfinite(s) & (np.maximum(np.abs(v), np.abs(s)) >= self.v_min)
        v0, s0 = np.where(use, v, 0.0), np.where(use, s, 0.0)
        self._svv = keep * self._svv + v0 * v0
        self._svs = keep * self._svs + v0 * s0
        self._sss = keep * self._sss + s0 * s0
        self._n = keep * self._n + (1.0 if use.any() else 0.0)
        return self.status

    @property
    def status(self) -> SlipBlindStatus:
        """The verdict now."""
        rel = _residual(self._svv, self._svs, self._sss)
        return SlipBlindStatus(rel, self._n, is_slip_blind(rel, int(self._n)))
