"""The one calibrated number of the reproduction: the soil's rebound coefficient c3.

The paper names neither the simulation soil nor the rover mass.  Of the preset soil's
parameters, the leaving-angle coefficient c3 (theta2 = -c3*theta1) is the one not
measured but derived (from Ishigami's rear-sinkage ratio, see config/soils.yaml), and
it sets how much compaction resistance, hence slip, the rover meets (docs/results.md
shows the sweep).  We fix it with one published number, the equal-slip ratio of the
quasi-static 4-wheel rover on a 9 degree slope (Fig. 7: s = 0.295), and predict every
other figure with it.
"""

from __future__ import annotations

import dataclasses
import math

from scipy.optimize import brentq

from slipctl.core.errors import DomainError
from slipctl.core.quasistatic.model import QuasiStaticModel
from slipctl.core.quasistatic.optimal import equal_slip
from slipctl.core.quasistatic.planar import PlanarPose, PlanarRover
from slipctl.core.validation import ParameterError

#: Fig. 7 (simulation): equal slip on a 9 degree slope.
PAPER_EQUAL_SLIP_9DEG = 0.295


def equal_slip_on_slope(rover: PlanarRover, c3: float, slope_deg: float = 9.0) -> float:
    """Quasi-static equal-slip ratio [-] of the planar ``rover`` (El-Dorado II's:
    :func:`slipctl.core.quasistatic.from_rover.default_planar`) on a uniform slope
    [deg] with soil c3 [-]."""
    rv = dataclasses.replace(rover, soil=dataclasses.replace(rover.soil, c3=c3))
    result = equal_slip(QuasiStaticModel(rv),
                        PlanarPose.uniform_slope(math.radians(slope_deg), rv.n_s))
    if result.state is None:
        raise ParameterError(f"no equal-slip equilibrium on {slope_deg!r} deg with c3 = {c3!r}: "
                         f"{result.message}")
    return float(result.state.slips[0])


def calibrate_c3(rover: PlanarRover, target: float = PAPER_EQUAL_SLIP_9DEG,
                 slope_deg: float = 9.0, bracket: tuple[float, float] = (0.3, 0.95)) -> float:
    """The c3 [-] for which the equal-slip ratio on ``slope_deg`` equals ``target`` [-].

    Raises ParameterError when the target is not reached inside ``bracket``.
    """
    def gap(c3: float) -> float:
        try:
            return equal_slip_on_slope(rover, c3, slope_deg) - target
        except DomainError:
            return 1.0          # no equilibrium: the soil is far too soft


    lo, hi = bracket
    if gap(lo) * gap(hi) > 0.0:
        raise ParameterError(f"equal slip {target!r} on {slope_deg!r} deg is not reached "
                             f"for c3 in [{lo!r}, {hi!r}]")
    return float(brentq(gap, lo, hi, xtol=1e-4))
