"""Checking, and repairing, a URDF link's inertia tensor.

A rigid body's principal moments ``I1 <= I2 <= I3`` [kg m^2] are non-negative and obey
the triangle inequality ``I3 <= I1 + I2``.  CAD exports round the moments, and a thin
part (a plate, a disc) sits on the boundary ``I3 = I1 + I2``, so a tensor a little
over it is common: e.g. 3.58e-5, 4.60e-5, 8.35e-5 kg m^2, 2 % over.

:func:`checked_inertia` accepts a tensor on or inside the bound (within a rounding
tolerance), **repairs** one whose excess ``I3 - (I1 + I2)`` is at most
:data:`REPAIR_LIMIT` of ``I3`` and refuses the rest.  The repair keeps the principal
axes and the largest moment and raises the two smaller moments by half the excess
each, so that ``I1' + I2' = I3`` exactly: the nearest physical tensor that changes
neither the axes nor the largest moment, and the smallest change that leaves no
moment lowered.  A negative principal moment (beyond rounding) is refused.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from slipctl.core.errors import DomainError

FloatArray = NDArray[np.float64]

#: Largest triangle-inequality excess repaired, relative to the largest moment [-].
REPAIR_LIMIT = 0.10
#: Relative rounding tolerance of the checks [-].
ROUNDING = 1e-9


class InertiaError(DomainError):
    """Principal moments no body has (negative, or far off the triangle inequality)."""


@dataclass(frozen=True)
class InertiaRepair:
    """A repaired tensor's principal moments before and after [kg m^2] (ascending) and
    the excess ``I3 - (I1 + I2)`` relative to ``I3`` [-]."""

    before: tuple[float, float, float]
    after: tuple[float, float, float]
    excess: float

    def describe(self) -> str:
        """One phrase: ``3.58e-05, 4.6e-05, 8.35e-05 -> ... kg m^2 (2.0 % over)``."""
        def fmt(m: tuple[float, float, float]) -> str:
            return ", ".join(f"{v:.4g}" for v in m)

        return (f"principal moments {fmt(self.before)} -> {fmt(self.after)} kg m^2 "
                f"({100 * self.excess:.1f} % over)")


def checked_inertia(I: FloatArray) -> tuple[FloatArray, InertiaRepair | None]:
    """``I`` (3 x 3 symmetric [kg m^2]) if a body can have it, else its repair (module
    docstring) and what was changed; raises InertiaError naming the moments when the
    excess is beyond :data:`REPAIR_LIMIT` or a moment is negative."""
    ev, vec = np.linalg.eigh(np.asarray(I, dtype=float))
    top = float(np.max(np.abs(ev)))
    tol = ROUNDING * max(1.0, top)
    moments = [float(v) for v in ev]
    if ev[0] < -tol:
        raise InertiaError(f"principal moments {moments} kg m^2: a negative moment, no body "
                           "has it")
    excess = float(ev[2] - ev[0] - ev[1])
    if excess <= tol:
        return np.asarray(I, dtype=float), None
    rel = excess / float(ev[2])
    if rel > REPAIR_LIMIT:
        raise InertiaError(
            f"principal moments {moments} kg m^2: the largest exceeds the sum of the other "
            f"two by {100 * rel:.1f} % of it (beyond the {100 * REPAIR_LIMIT:g} % repaired "
            "as rounding): no body has it")
    new = np.array([ev[0] + excess / 2, ev[1] + excess / 2, ev[2]])
    fixed = vec @ np.diag(new) @ vec.T
    fixed = 0.5 * (fixed + fixed.T)
    before = (moments[0], moments[1], moments[2])
    after = (float(new[0]), float(new[1]), float(new[2]))
    return np.asarray(fixed, dtype=float), InertiaRepair(before, after, rel)
