"""How close equal slip (M2, Eq. 13) comes to the energy optimum (Eq. 11) on a condition.

The paper (Sec. IV) shows by the quasi-static analysis that equal slip is a
(sub-)optimal solution of Eq. 11.  :func:`equal_vs_optimum` repeats that analysis for
any planar rover (:mod:`slipctl.core.quasistatic.from_rover` builds one from a rover
file) on one pose, and :class:`EqualVsOptimum` carries the figure the docs quote: the
effective work per metre at equal slip over the optimum's.  The two standard poses:

* :func:`slope_pose`: every wheel on one straight slope (the paper's Table 2
  experiment climbs :data:`TABLE2_SLOPE_DEG`, its Fig. 7 simulation 9 degrees);
* :func:`bump_pose`: level ground, the front axle just meeting a bump: its contact
  point has moved up its rim to the contact angle ``gamma_1``
  (:data:`BUMP_CONTACT_DEG`), the wheel centres have not risen yet (pitch 0, every
  joint at 0), the other wheels on the level (``gamma = 0``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from slipctl.core.quasistatic.model import QuasiStaticModel
from slipctl.core.quasistatic.optimal import OptimumInfo, equal_slip, optimal_slips
from slipctl.core.quasistatic.planar import ANGLE_MAX, PlanarPose, PlanarRover
from slipctl.core.quasistatic.records import QuasiStaticResult
from slipctl.core.validation import ParameterError

#: The slope of the paper's Table 2 experiment (Sec. IV) [deg].
TABLE2_SLOPE_DEG = 12.0
#: The front wheel's contact angle of the standard bump pose [deg].
BUMP_CONTACT_DEG = 20.0


def _angle(name: str, deg: float) -> float:
    a = math.radians(deg) if math.isfinite(deg) else math.nan
    if not abs(a) <= ANGLE_MAX:
        raise ParameterError(f"{name} = {deg!r} deg is outside +-{math.degrees(ANGLE_MAX):g} "
                             "deg")
    return a


def slope_pose(n_s: int, slope_deg: float = TABLE2_SLOPE_DEG) -> PlanarPose:
    """All ``n_s`` wheels on a straight slope of ``slope_deg`` [deg] (uphill positive)."""
    return PlanarPose.uniform_slope(_angle("slope", slope_deg), n_s)


def bump_pose(n_s: int, contact_deg: float = BUMP_CONTACT_DEG) -> PlanarPose:
    """Level ground, the front wheel meeting a bump at contact angle ``contact_deg``
    [deg] (module docstring); pitch and joint angles 0 [rad]."""
    return PlanarPose(0.0, (_angle("bump contact angle", contact_deg),) + (0.0,) * (n_s - 1),
                      (0.0,) * max(n_s - 2, 0))


@dataclass(frozen=True)
class EqualVsOptimum:
    """Equal slip (Eq. 13) and the Eq. 11 optimum on one condition.

    Attributes
    ----------
    condition : what the pose is, in words.
    equal : the equal-slip equilibrium.
    optimum : the optimum (equal slip itself when the optimiser found nothing better,
        see ``info``).
    info : the optimiser's diagnostics.
    """

    condition: str
    equal: QuasiStaticResult
    optimum: QuasiStaticResult
    info: OptimumInfo

    @property
    def ok(self) -> bool:
        """Both points are equilibria within the limits."""
        return (self.equal.ok and self.optimum.ok and self.equal.state is not None
                and self.optimum.state is not None)

    @property
    def ratio(self) -> float | None:
        """Effective work per metre at equal slip over the optimum's [-] (>= 1), or None."""
        if not self.ok:
            return None
        assert self.equal.state is not None and self.optimum.state is not None
        return self.equal.state.energy_per_metre / self.optimum.state.energy_per_metre

    @property
    def excess(self) -> float | None:
        """How much more work equal slip needs than the optimum, ``ratio - 1`` [-]."""
        r = self.ratio
        return None if r is None else r - 1.0

    @property
    def message(self) -> str:
        """Why there is no figure (the first failing point's message), or ``""``."""
        if self.ok:
            return ""
        return self.equal.message if not self.equal.ok else self.optimum.message


def equal_vs_optimum(rover: PlanarRover, pose: PlanarPose, condition: str = ""
                     ) -> EqualVsOptimum:
    """Solve equal slip and the Eq. 11 optimum of ``rover`` at ``pose``.

    Never raises for an unclimbable condition: the record's ``ok`` is False and its
    ``message`` says why (cannot climb, lift-off, torque limit).
    """
    model = QuasiStaticModel(rover)
    eq = equal_slip(model, pose)
    opt, info = optimal_slips(model, pose)
    return EqualVsOptimum(condition, eq, opt, info)
