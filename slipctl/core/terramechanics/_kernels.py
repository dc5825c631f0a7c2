"""Compiled loops of the wheel-soil model (numba), called by :mod:`terramechanics`.

Kept apart so the equations read in one place: each function below is the
scalar form of the formulas documented in :mod:`slipctl.core.terramechanics.wheel`,
looped over states.  Why compiled: the simulator evaluates four wheels every
1 ms physics step and the optimiser solves thousands of loads; a numpy
expression of the same quadrature costs ~40 ufunc calls (~50 us) per call for
four wheels, whatever the batch, while the loop costs a few microseconds.

Parameter vector ``p`` (all SI): r, r_s, b, k_c, k_phi, n0, n1, c, tan(phi),
K, K_y, c1, c2, c3.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from slipctl.core.terramechanics.slip import travel_speed_scalar

# indices into the parameter vector
R, RS, B, KC, KPHI, N0, N1, C, TPHI, KX, KY, C1, C2, C3 = range(14)
N_PARAMS = 14


@njit(cache=True, nogil=True)
def state_forces(t1: float, s: float, tb: float, p: np.ndarray, u: np.ndarray,
                 wu: np.ndarray) -> tuple[float, float, float, float]:
    """(F_N, F_DP, M_R, F_L) of one state: entrance angle t1 [rad], slip s [-],
    tb = tan(slip angle) [-]; u, wu: Gauss-Legendre nodes and weights on [0, 1]."""
    if t1 <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    r = p[R]
    r_s = p[RS]
    k = min(max(p[C1] + p[C2] * s, -p[C3]), 1.0)
    n = p[N0] + p[N1] * abs(s)
    vw = travel_speed_scalar(r_s, s)
    tm = k * t1
    t2 = -p[C3] * t1
    k_sig = (p[KC] / p[B] + p[KPHI]) * r ** n
    cos1 = math.cos(t1)
    sin1 = math.sin(t1)
    inv_k = 1.0 / p[KX]
    inv_ky = 1.0 / p[KY]
    s_sc = 0.0  # Int sigma*cos
    s_ss = 0.0  # Int sigma*sin
    s_tc = 0.0  # Int tau*cos
    s_ts = 0.0  # Int tau*sin
    s_t = 0.0   # Int tau
    s_ty = 0.0  # Int tau_y
    front = t1 - tm
    rear = tm - t2
    for piece in range(2):
        for q in range(u.shape[0]):
            uq = u[q]
            if piece == 0:
                th = tm + front * uq
                te = th
                w = front * wu[q]
            else:
                th = t2 + rear * uq
                te = t1 - uq * front
                w = rear * wu[q]
            if w == 0.0:
                continue
            base = math.cos(te) - cos1
            sig = k_sig * base ** n if base > 0.0 else 0.0
            ct = math.cos(th)
            st = math.sin(th)
            j = r_s * (t1 - th) - vw * (sin1 - st)
            t_max = p[C] + sig * p[TPHI]
            tau = -t_max * math.expm1(-abs(j) * inv_k)
            if j < 0.0:
                tau = -tau
            s_sc += w * sig * ct
            s_ss += w * sig * st
            s_tc += w * tau * ct
            s_ts += w * tau * st
            s_t += w * tau
            if tb != 0.0:
                jy = vw * (t1 - th) * tb
                tau_y = -t_max * math.expm1(-abs(jy) * inv_ky)
                if jy < 0.0:
                    tau_y = -tau_y
                s_ty += w * tau_y
    b = p[B]
    f_n = b * (r * s_sc + r_s * s_ts)
    f_dp = b * (r_s * s_tc - r * s_ss)
    m_r = b * r_s * r_s * s_t
    f_l = -b * r_s * s_ty
    return f_n, f_dp, m_r, f_l


@njit(cache=True, nogil=True)
def forces_many(t1: np.ndarray, s: np.ndarray, tb: np.ndarray, p: np.ndarray, u: np.ndarray,
                wu: np.ndarray, out: np.ndarray) -> None:
    """Fill out[i] = (F_N, F_DP, M_R, F_L) for 1-D state arrays t1, s, tb."""
    for i in range(t1.shape[0]):
        f_n, f_dp, m_r, f_l = state_forces(t1[i], s[i], tb[i], p, u, wu)
        out[i, 0] = f_n
        out[i, 1] = f_dp
        out[i, 2] = m_r
        out[i, 3] = f_l


@njit(cache=True, nogil=True)
def _bekker_theta1(W: float, s: float, p: np.ndarray, t_max: float) -> float:
    """Bekker's closed-form rigid-wheel sinkage for load W [N], as an angle [rad]."""
    n = p[N0] + p[N1] * abs(s)
    k_eq = p[KC] + p[B] * p[KPHI]
    z = (3.0 * W / (max(3.0 - n, 0.2) * k_eq * math.sqrt(2.0 * p[R]))) ** (2.0 / (2.0 * n + 1.0))
    c = 1.0 - z / p[R]
    c = min(max(c, math.cos(0.95 * t_max)), 1.0 - 1e-12)
    return math.acos(c)


@njit(cache=True, nogil=True)
def solve_many(W: np.ndarray, s: np.ndarray, p: np.ndarray, u: np.ndarray, wu: np.ndarray,
               t_min: float, t_max: float, rtol: float, max_iter: int,
               theta1: np.ndarray, ok: np.ndarray) -> None:
    """Entrance angles with F_N(theta1, s) = W, for 1-D arrays W [N], s [-].

    Safeguarded secant on g(x) = log F_N(exp x) - log W, x = log theta1: nearly
    linear because F_N ~ theta1^(2n+1).  ok[i] is False where the load is not
    borne before theta1 = t_max (the wheel would sink past its axle).
    """
    for i in range(W.shape[0]):
        w_i = W[i]
        if w_i <= 0.0:
            theta1[i] = 0.0
            ok[i] = True
            continue
        s_i = s[i]
        log_w = math.log(w_i)
        lo = math.log(t_min)
        hi = math.log(t_max)
        x0 = math.log(_bekker_theta1(w_i, s_i, p, t_max))
        g0 = math.log(max(state_forces(math.exp(x0), s_i, 0.0, p, u, wu)[0], 1e-300)) - log_w
        theta1[i] = math.exp(x0)
        ok[i] = abs(g0) <= rtol
        if ok[i]:
            continue
        if g0 < 0.0:
            lo = x0
        else:
            hi = x0
        x1 = x0 - g0 / (2.0 * (p[N0] + p[N1] * abs(s_i)) + 1.0)
        x1 = min(max(x1, lo), hi)
        for _ in range(max_iter):
            g1 = math.log(max(state_forces(math.exp(x1), s_i, 0.0, p, u, wu)[0], 1e-300)) - log_w
            if abs(g1) <= rtol:
                theta1[i] = math.exp(x1)
                ok[i] = True
                break
            if g1 < 0.0:
                lo = x1
            else:
                hi = x1
            if hi - lo < 1e-14:
                theta1[i] = math.exp(x1)
                break
            den = g1 - g0
            x2 = x1 - g1 * (x1 - x0) / den if den != 0.0 else math.nan
            if not (lo < x2 < hi):
                x2 = 0.5 * (lo + hi)
            x0 = x1
            g0 = g1
            x1 = x2
        else:
            theta1[i] = math.exp(x1)


@njit(cache=True, nogil=True)
def solve_and_evaluate(W: np.ndarray, s: np.ndarray, tb: np.ndarray, p: np.ndarray,
                       u: np.ndarray, wu: np.ndarray, t_min: float, t_max: float, rtol: float,
                       max_iter: int, theta1: np.ndarray, ok: np.ndarray,
                       out: np.ndarray) -> None:
    """:func:`solve_many`, then :func:`forces_many` at the solved angles, in one call."""
    solve_many(W, s, p, u, wu, t_min, t_max, rtol, max_iter, theta1, ok)
    forces_many(theta1, s, tb, p, u, wu, out)
