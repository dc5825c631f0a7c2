"""Energy-optimal slip distribution (Eq. 11), equal slip (Eq. 13), ratio sweeps (Fig. 7).

All functions work on a :class:`~slipctl.core.quasistatic.model.QuasiStaticModel` and a
:class:`~slipctl.core.quasistatic.planar.PlanarPose`; they return
:class:`~slipctl.core.quasistatic.records.QuasiStaticResult` objects whose ``status`` says
whether a physical equilibrium within the limits exists (never NaN, never an
exception for an unclimbable slope).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

from slipctl.core.quasistatic.model import SLIP_MAX, SLIP_MIN, QuasiStaticModel
from slipctl.core.quasistatic.planar import PlanarPose
from slipctl.core.quasistatic.records import EquilibriumState, QuasiStaticResult

FloatArray = NDArray[np.float64]

#: omega_1/omega_2 values of the paper's Fig. 7 simulation (and their inverses).
PAPER_RATIOS = (1.0, 1.05, 1.1, 1.2, 1.4, 1.7, 2.0)
#: Smallest normal force the optimiser accepts, as a fraction of G [-]: an optimum
#: on the lift-off boundary is returned just inside it, so F_N > 0 strictly.
LOAD_MARGIN = 1e-6
#: Likewise for the torque limit, as a fraction of T_max [-].
TORQUE_MARGIN = 1e-6


def paper_ratio_set(base: Sequence[float] = PAPER_RATIOS) -> list[float]:
    """The ratios and their inverses, ascending, without duplicates [-]."""
    vals = {round(float(r), 12) for r in base} | {round(1.0 / float(r), 12) for r in base}
    return sorted(vals)


def front_rear_ratio(st: EquilibriumState) -> float:
    """``omega_1 / omega_2`` [-] of a state (front over the next wheel)."""
    return float(1.0 / st.ratios[1])


# --------------------------------------------------------------------------- Eq. 13
def equal_slip(model: QuasiStaticModel, pose: PlanarPose) -> QuasiStaticResult:
    """Eq. 13: all wheels at one slip ratio, solved for equilibrium.

    Equal slips mean ``omega_i / omega_1 = v_i / v_1`` (equal travel ratios), so this
    is the forward problem at those ratios (1 on a uniform slope).
    """
    c = model.speed_ratios(pose)
    return model.solve_ratios(pose, c / c[0])


# --------------------------------------------------------------------------- Eq. 11
@dataclass(frozen=True)
class OptimumInfo:
    """Diagnostics of :func:`optimal_slips`: scipy's success flag, message, iterations."""

    success: bool
    message: str
    iterations: int
    start: str


def optimal_slips(model: QuasiStaticModel, pose: PlanarPose,
                  x0: Sequence[float] | None = None,
                  ) -> tuple[QuasiStaticResult, OptimumInfo]:
    """Eq. 11: the slip distribution minimising effective energy per distance.

    Minimises ``sum_i T_i omega_i / v`` (= ``sum_i T_i / (r_s (1 - s_i))`` on a
    uniform slope) over the slips of all wheels (SLSQP), subject to the equilibrium
    (the n_s load equations are solved exactly inside, the traction equation is an
    equality constraint), ``F_Ni >= LOAD_MARGIN*G``, ``|T_i| <= (1 - TORQUE_MARGIN) T_max`` and the
    wheel-soil model.  The optimum is then re-solved as a forward problem at its
    angular-velocity ratios so that it is an exact equilibrium.

    Parameters
    ----------
    model, pose : the rover and terrain.
    x0 : starting slips [-]; default the equal-slip solution.

    Returns
    -------
    (QuasiStaticResult, OptimumInfo)
        ``status == "ok"`` only for a point meeting every constraint; when the
        optimiser fails but the equal-slip point is feasible, that point is
        returned (it is feasible, so an upper bound) and the info says so.
    """
    rv = model.rover
    eq = equal_slip(model, pose)
    if x0 is not None:
        start = np.asarray(x0, dtype=float)
        start_name = "given"
    elif eq.state is not None:
        start = eq.state.slips
        start_name = "equal slip"
    else:
        return eq, OptimumInfo(False, "no equal-slip equilibrium to start from: "
                               + eq.message, 0, "none")
    start = np.clip(start, SLIP_MIN, SLIP_MAX)
    cache: dict[bytes, tuple[float, FloatArray, FloatArray, FloatArray]] = {}
    e_scale = eq.state.energy_per_metre if eq.state is not None else 1.0
    e_scale = abs(e_scale) if abs(e_scale) > 1e-9 else 1.0

    def evaluate(x: FloatArray) -> tuple[float, FloatArray, FloatArray, FloatArray]:
        key = np.asarray(x, dtype=float).tobytes()
        if key not in cache:
            st, trac, load_res = model.state_and_residuals(pose, x)
            # traction equation, and the load equations as an inequality (their residual
            # is ~1e-15 G wherever the inner solve finds a root, large where none exists)
            cache[key] = (st.energy_per_metre / e_scale,
                          np.array([trac / rv.weight,
                                    1e-9 - float(np.linalg.norm(load_res)) / rv.weight]),
                          st.F_N / rv.weight - LOAD_MARGIN, st.torque / rv.t_max)
        return cache[key]

    cons = [
        {"type": "eq", "fun": lambda x: evaluate(x)[1][:1]},
        {"type": "ineq", "fun": lambda x: evaluate(x)[1][1:]},
        {"type": "ineq", "fun": lambda x: evaluate(x)[2]},
        {"type": "ineq", "fun": lambda x: 1.0 - TORQUE_MARGIN - evaluate(x)[3]},
        {"type": "ineq", "fun": lambda x: 1.0 - TORQUE_MARGIN + evaluate(x)[3]},
    ]
    sol = minimize(lambda x: evaluate(x)[0], start, method="SLSQP",
                   bounds=[(SLIP_MIN, SLIP_MAX)] * rv.n_s, constraints=cons,
                   options={"ftol": 1e-13, "eps": 1e-7, "maxiter": 200})
    info = OptimumInfo(bool(sol.success), str(sol.message), int(sol.nit), start_name)
    st_opt, _ = model.state(pose, sol.x)
    polished = model.solve_ratios(pose, st_opt.ratios)
    if polished.state is not None and polished.state.F_N.min() >= 0.0:
        polished = model.classify(polished.state)
    if polished.ok:
        if (eq.ok and eq.state is not None and polished.state is not None
                and polished.state.energy_per_metre > eq.state.energy_per_metre):
            return eq, OptimumInfo(info.success, "optimiser ended above equal slip; "
                                   "equal slip returned", info.iterations, start_name)
        return QuasiStaticResult("ok", "energy optimum (Eq. 11)", polished.state), info
    if eq.ok:
        return eq, OptimumInfo(False, f"optimiser found no feasible point ({sol.message}); "
                               "equal slip returned", info.iterations, start_name)
    return polished, info


# --------------------------------------------------------------------------- Fig. 7 sweep
@dataclass(frozen=True)
class SweepPoint:
    """One angular-velocity ratio omega_1/omega_2 [-] and its equilibrium."""

    ratio: float
    result: QuasiStaticResult


def ratio_sweep(model: QuasiStaticModel, pose: PlanarPose,
                ratios: Sequence[float]) -> list[SweepPoint]:
    """The forward problem at each ``omega_1/omega_2`` (two-wheel planar rovers).

    For more wheels the remaining ratios are set so that wheels 2..n_s slip alike.
    """
    out = []
    c = model.speed_ratios(pose)
    for r in ratios:
        # omega_i/omega_2 = v_i/v_2 for i >= 2, and omega_2/omega_1 = 1/r
        omega_over_1 = c / c[1] / float(r)
        omega_over_1[0] = 1.0
        out.append(SweepPoint(float(r), model.solve_ratios(pose, omega_over_1)))
    return out
