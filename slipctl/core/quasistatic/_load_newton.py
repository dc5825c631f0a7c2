"""Batched damped Newton solve of the quasi-static load equations.

Called by :meth:`slipctl.core.quasistatic.model.QuasiStaticModel.load_residuals`.  At
fixed slips the ``n_s`` "load" rows of the planar equilibrium (the force normal
to the mean terrain tangent and the moments, see :mod:`slipctl.core.quasistatic.model`)
are equations in the ``n_s`` pair normal forces alone,

``R(F_N) = P_N F_N + P_D F_DP(F_N, s) + P_M M_R(F_N, s) - P_b = 0``,

with the wheel-soil forces ``F_DP``, ``M_R`` nonlinear in the load.  They are
solved for many slip vectors at once: a Newton step with the wheel-soil model's
load derivatives, halved until the residual norm falls, so where no root exists
the solve ends at the residual's minimum.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

#: Pair drawbar pull [N], resistance moment [N*m], their load derivatives [-, m],
#: sinkage [m] and borne flags at pair loads F_N [N] and slips s [-] (the third
#: argument asks for the derivatives; without it they may be zeros).
PairForces = Callable[[FloatArray, FloatArray, bool],
                      tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray,
                            NDArray[np.bool_]]]

#: Newton tolerance of the load solve, relative to G.
_LOAD_TOL = 1e-12


def newton_loads(P_N: FloatArray, P_D: FloatArray, P_M: FloatArray, P_b: FloatArray,
                 pair_forces: PairForces, slips: FloatArray,
                 weight: float) -> tuple[FloatArray, FloatArray]:
    """Pair normal forces meeting the load equations at each row of slips.

    Parameters
    ----------
    P_N, P_D, P_M : coefficients of the pair normal forces, drawbar pulls and
        resistance moments in the ``n_s`` load rows, shape (n_s, n_s) (row 0 a
        force [N], rows 1.. moments [N*m]: entries [-] or [m]).
    P_b : constant terms of the load rows [N, N*m], shape (n_s,).
    pair_forces : the wheel-soil forces of the planar wheels (see :data:`PairForces`).
    slips : slip ratios [-], shape (m, n_s).
    weight : the rover's weight G [N], the scale of the tolerances.

    Returns
    -------
    (F_N, residual)
        Pair normal forces [N] and the remaining load-row residuals [N, N*m], both
        shape (m, n_s).  The start is the load without traction forces; a row stops
        when converged or stalled (no descent: no root at its slips).
    """
    G = weight

    def resid(F: np.ndarray, ss: np.ndarray, deriv: bool) -> tuple[FloatArray, ...]:
        dp, mr, ddp, dmr, _, _ = pair_forces(np.asarray(F, dtype=float),
                                             np.asarray(ss, dtype=float), deriv)
        return F @ P_N.T + dp @ P_D.T + mr @ P_M.T - P_b, ddp, dmr

    # start: loads without traction forces
    F = np.linalg.solve(P_N, np.broadcast_to(P_b, slips.shape).T).T.copy()
    res, ddp, dmr = resid(F, slips, True)
    norm = np.linalg.norm(res, axis=1)
    active = np.ones(F.shape[0], dtype=bool)
    for _ in range(60):
        idx = np.flatnonzero(active)
        if not idx.size:
            break
        J = (P_N[None, :, :] + P_D[None, :, :] * ddp[idx, None, :]
             + P_M[None, :, :] * dmr[idx, None, :])
        step = np.linalg.solve(J, res[idx, :, None])[..., 0]
        lam = np.ones(idx.size)
        pending = np.arange(idx.size)
        F_new = F[idx].copy()
        n_new = np.full(idx.size, np.inf)
        for _ in range(30):               # backtracking on the residual norm
            cand = F[idx[pending]] - lam[pending, None] * step[pending]
            r_c, _, _ = resid(cand, slips[idx[pending]], False)
            n_c = np.linalg.norm(r_c, axis=1)
            good = n_c < norm[idx[pending]] * (1.0 - 1e-4 * lam[pending]) + 1e-14 * G
            F_new[pending[good]] = cand[good]
            n_new[pending[good]] = n_c[good]
            pending = pending[~good]
            if not pending.size:
                break
            lam[pending] *= 0.5
        moved = np.isfinite(n_new)
        dF = np.where(moved[:, None], np.abs(F_new - F[idx]), 0.0).max(axis=1)
        F[idx] = F_new
        r_all, d1, d2 = resid(F[idx], slips[idx], True)
        res[idx], ddp[idx], dmr[idx] = r_all, d1, d2
        norm[idx] = np.linalg.norm(r_all, axis=1)
        # done: converged, or stalled (no descent: no root at these slips)
        active[idx] = moved & (dF > _LOAD_TOL * G) & (norm[idx] > 1e-13 * G)
    return np.asarray(F, dtype=np.float64), np.asarray(res, dtype=np.float64)
