"""Result records of the quasi-static model (:mod:`slipctl.core.quasistatic.model`).

:class:`EquilibriumState` is one solved state of the planar rover (wheel 1 first);
:class:`QuasiStaticResult` wraps it with whether it is a physical equilibrium.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class EquilibriumState:
    """A solved quasi-static state (arrays of length n_s, wheel 1 first).

    Attributes
    ----------
    slips : slip ratios s_i [-]
    ratios : angular-velocity ratios omega_i / omega_1 [-]
    speed_ratios : wheel-centre speed along its terrain tangent over the body speed [-]
    F_N, F_DP, M_R : normal force [N], drawbar pull [N], resistance moment [N*m] of the
        planar wheel (the axle pair: ``wheels_per_axle`` physical wheels)
    torque : driving torque of one physical wheel ``T_i = M_Ri / k`` [N*m]
    sinkage : rim sinkage [m]
    borne : the soil bears the load before the wheel sinks to its axle
    residual : largest equilibrium residual over G [-] (forces [N]/G, moments [N*m]/(G*m))
    energy_per_metre : effective energy per metre of body travel (Eq. 11) [J/m]
    """

    slips: FloatArray
    ratios: FloatArray
    speed_ratios: FloatArray
    F_N: FloatArray
    F_DP: FloatArray
    M_R: FloatArray
    torque: FloatArray
    sinkage: FloatArray
    borne: NDArray[np.bool_]
    residual: float
    energy_per_metre: float

    def energy(self, distance: float) -> float:
        """Effective energy ``sum_i T_i omega_i * distance / v`` [J] for distance [m]."""
        return self.energy_per_metre * distance


@dataclass(frozen=True)
class QuasiStaticResult:
    """Outcome of a quasi-static solve.

    ``status`` is ``"ok"``, or why no physical equilibrium exists:
    ``"no_equilibrium"`` (not enough drawbar pull at any slip: cannot climb),
    ``"lift_off"`` (a wheel would need F_N < 0), ``"torque_limit"`` (|T| > T_max),
    ``"sinks"`` (the soil does not bear a wheel's load).  ``state`` holds the solved
    (possibly unphysical) state when the force balance itself could be met, else None.
    """

    status: str
    message: str
    state: EquilibriumState | None = None

    @property
    def ok(self) -> bool:
        """True when the state is a physical equilibrium within all limits."""
        return self.status == "ok"
