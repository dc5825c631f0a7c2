"""Quasi-static planar robot model (paper Sec. III, Eq. 8-10, 12).

The rover is the planar system of :mod:`slipctl.core.quasistatic.planar` (Fig. 3; the
Eq. 7 DOF count is there too): each planar wheel stands for the axle *pair* of
physical wheels (left + right), and ``G`` is the whole rover's weight.  The
planar wheel forces are therefore pair forces: the wheel-soil model
(:class:`~slipctl.core.terramechanics.wheel.WheelSoilModel`, one physical wheel) is
solved at the per-wheel load ``F_Ni / k`` and its drawbar pull and resistance
moment are multiplied by ``k`` (``k = wheels_per_axle``, 2 for El-Dorado II).

Frames and signs (see docs/quasistatic.md; the body frame and the contact angles
``gamma_i`` are defined in :mod:`slipctl.core.quasistatic.planar`):

* world frame: ``X`` horizontal in the direction of travel, ``Z`` up; moments
  positive counter-clockwise (from +X towards +Z), so a forward-rolling wheel
  turns clockwise and the soil's resistance moment ``M_R`` (> 0 when driving)
  acts counter-clockwise on the rover;
* the soil force on wheel i is ``F_Ni * n_i + F_DPi * t_i`` with
  ``t_i = (cos g, sin g)``, ``n_i = (-sin g, cos g)`` (``g = gamma_i``), acting
  through the wheel centre, plus the couple ``M_Ri``.

Equations (``n_s + 1`` of them): horizontal and vertical force balance, the
moment about the body origin, and the moment of each passive joint's distal
sub-assembly about its pivot (bogies, ``n_s - 2`` joints).  The unknowns are the
``n_s`` normal forces and the ``n_s`` slips, so ``n_s - 1`` slip relations are
free: the angular-velocity ratios (Eq. 8, 9).

The solved states are the records of :mod:`slipctl.core.quasistatic.records`; the
load equations are solved by :func:`slipctl.core.quasistatic._load_newton.newton_loads`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from slipctl.core.quasistatic._load_newton import newton_loads
from slipctl.core.quasistatic.planar import PlanarPose, PlanarRover
from slipctl.core.quasistatic.records import EquilibriumState, QuasiStaticResult
from slipctl.core.terramechanics.slip import slip_ratio
from slipctl.core.terramechanics.travel import travel_ratio, wheel_speed_for
from slipctl.core.terramechanics.wheel import WheelSoilModel
from slipctl.core.validation import ParameterError

FloatArray = NDArray[np.float64]

#: Slip range searched and allowed by the solvers [-]: deep skid to near-spinning.
SLIP_MIN = -0.95
SLIP_MAX = 0.98
#: Largest equilibrium residual (over G) a solved state may have [-].
RESIDUAL_TOL = 1e-8
#: Normal force [N per physical wheel] below which the wheel-soil forces are
#: extended proportionally to zero (lets the solver pass through lift-off).
_W_FLOOR = 1e-3


def _rot(a: float) -> FloatArray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s], [s, c]])


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """z component of the planar cross product (arrays of shape (..., 2))."""
    return np.asarray(a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0], dtype=float)


# --------------------------------------------------------------------------- model
@dataclass(frozen=True)
class QuasiStaticModel:
    """The planar quasi-static equations (Eq. 9-10, generalised) with the wheel-soil model.

    Parameters
    ----------
    rover : the planar rover.
    n_quad : Gauss-Legendre nodes of the wheel-soil model.
    """

    rover: PlanarRover
    n_quad: int = 8
    wheel_model: WheelSoilModel = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "wheel_model",
                           WheelSoilModel(self.rover.wheel, self.rover.soil, self.n_quad))

    # ---------------------------------------------------------------- geometry
    def world_points(self, pose: PlanarPose) -> tuple[FloatArray, FloatArray, FloatArray,
                                                      FloatArray]:
        """World positions [m]: wheel centres (n_s, 2), pivots (n_j, 2), joint COMs
        (n_j, 2) and the rover's COM (2,), body origin at the world origin."""
        rv = self.rover
        n_j = len(rv.joints)
        if len(pose.gammas) != rv.n_s or len(pose.joint_angles) not in (0, n_j):
            raise ParameterError(
                f"pose has {len(pose.gammas)} contact angles and {len(pose.joint_angles)} "
                f"joint angles; the rover needs {rv.n_s} and {n_j}")
        wheels = rv.body_points()
        pivots = np.array([j.pivot for j in rv.joints], dtype=float).reshape(n_j, 2)
        coms = np.array([j.com for j in rv.joints], dtype=float).reshape(n_j, 2)
        angles = pose.joint_angles or (0.0,) * n_j
        sets = [set(j.wheels) for j in rv.joints]
        # inner joints first; an outer joint also moves the pivots nested in it
        for j in sorted(range(n_j), key=lambda k: len(sets[k])):
            if angles[j] == 0.0:
                continue
            R, q = _rot(angles[j]), pivots[j].copy()
            idx = sorted(sets[j])
            wheels[idx] = (wheels[idx] - q) @ R.T + q
            coms[j] = R @ (coms[j] - q) + q
            for k in range(n_j):
                if k != j and sets[k] < sets[j]:
                    pivots[k] = R @ (pivots[k] - q) + q
                    coms[k] = R @ (coms[k] - q) + q
        R = _rot(pose.pitch)
        com = R @ np.asarray(rv.com, dtype=float)
        return wheels @ R.T, pivots @ R.T, coms @ R.T, com

    def speed_ratios(self, pose: PlanarPose) -> FloatArray:
        """Wheel-centre speeds along their terrain tangents over the body speed [-].

        The instantaneous motion (body twist and joint rates) that keeps every wheel
        centre moving along its terrain tangent is the null space of the contact
        constraints ``v_i . n_i = 0`` (the generalisation of Eq. 9's
        ``v1 cos(theta_r) = v2 cos(beta_r)``).  The body speed is that of the body
        origin.  On a uniform slope every ratio is 1.
        """
        rv = self.rover
        p, q, _, _ = self.world_points(pose)
        g = np.asarray(pose.gammas, dtype=float)
        n = np.column_stack([-np.sin(g), np.cos(g)])
        t = np.column_stack([np.cos(g), np.sin(g)])
        n_j = len(rv.joints)
        # velocity of wheel i = V + Om * e_z x p_i + sum_j phidot_j * e_z x (p_i - q_j)
        A = np.zeros((rv.n_s, 3 + n_j))
        V = np.zeros((rv.n_s, 2, 3 + n_j))   # wheel velocity per unit generalised speed
        for i in range(rv.n_s):
            V[i, :, 0] = (1.0, 0.0)
            V[i, :, 1] = (0.0, 1.0)
            V[i, :, 2] = (-p[i, 1], p[i, 0])
            for j, joint in enumerate(rv.joints):
                if i in joint.wheels:
                    V[i, :, 3 + j] = (-(p[i, 1] - q[j, 1]), p[i, 0] - q[j, 0])
            A[i] = n[i] @ V[i]
        _, sv, vt = np.linalg.svd(A)
        rank = int(np.sum(sv > 1e-9 * sv[0]))
        if A.shape[1] - rank != 1:
            raise ParameterError(
                f"pose {pose!r}: the contact constraints leave {A.shape[1] - rank} "
                "degrees of freedom of motion (need exactly 1)")
        x = vt[-1]
        body_speed = float(math.hypot(x[0], x[1]))
        v_t = np.einsum("ik,ik->i", t, V @ x)
        if body_speed < 1e-12:
            raise ParameterError(f"pose {pose!r}: the body origin cannot move")
        ratios = v_t / body_speed
        if ratios[0] < 0.0:
            ratios = -ratios
        return np.asarray(ratios, dtype=float)

    def _matrices(self, pose: PlanarPose) -> tuple[FloatArray, FloatArray, FloatArray,
                                                   FloatArray, FloatArray, FloatArray]:
        """Linear form ``R = A_N F_N + A_D F_DP + A_M M_R - b`` of the equilibrium.

        Rows: sum F_X, sum F_Z, moment about the body origin, one moment per joint.
        Also returns the projections onto the traction row (force along the mean
        terrain tangent) and onto the n_s remaining ("load") rows.
        """
        rv = self.rover
        p, q, cj, com = self.world_points(pose)
        g = np.asarray(pose.gammas, dtype=float)
        n = np.column_stack([-np.sin(g), np.cos(g)])
        t = np.column_stack([np.cos(g), np.sin(g)])
        G = rv.weight
        E = rv.n_s + 1
        A_N, A_D, A_M = np.zeros((E, rv.n_s)), np.zeros((E, rv.n_s)), np.zeros((E, rv.n_s))
        b = np.zeros(E)
        A_N[0], A_D[0] = n[:, 0], t[:, 0]
        A_N[1], A_D[1] = n[:, 1], t[:, 1]
        b[1] = G
        A_N[2], A_D[2], A_M[2] = _cross(p, n), _cross(p, t), 1.0
        b[2] = G * com[0]           # moment of (0, -G) at com is -G*com_x
        for j, joint in enumerate(rv.joints):
            idx = list(joint.wheels)
            A_N[3 + j, idx] = _cross(p[idx] - q[j], n[idx])
            A_D[3 + j, idx] = _cross(p[idx] - q[j], t[idx])
            A_M[3 + j, idx] = 1.0
            b[3 + j] = joint.weight * (cj[j, 0] - q[j, 0])
        gm = float(np.mean(g))
        trac = np.zeros(E)
        trac[:2] = (math.cos(gm), math.sin(gm))
        load = np.zeros((rv.n_s, E))
        load[0, :2] = (-math.sin(gm), math.cos(gm))
        load[1:, 2:] = np.eye(E - 2)
        return A_N, A_D, A_M, b, trac, load

    # ---------------------------------------------------------------- wheel forces
    def _pair_forces(self, F_N: FloatArray, s: FloatArray, derivative: bool = False
                     ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray,
                                FloatArray, NDArray[np.bool_]]:
        """Pair drawbar pull and resistance moment at pair loads F_N [N] and slips s.

        Below ``_W_FLOOR`` per wheel the forces are extended proportionally to the
        load (through zero, so negative loads give a smooth virtual continuation).
        Returns F_DP, M_R, dF_DP/dF_N, dM_R/dF_N, sinkage, borne.
        """
        k = float(self.rover.wheels_per_axle)
        w = F_N / k
        w_eval = np.maximum(w, _W_FLOOR)
        low = w < _W_FLOOR
        if derivative:
            h = 1e-6 * w_eval
            st = self.wheel_model.solve_load(np.concatenate([w_eval.ravel(),
                                                             (w_eval + h).ravel()]),
                                             np.concatenate([s.ravel(), s.ravel()]),
                                             rtol=1e-13)
            m = w.size
            dp0, mr0 = st.F_DP[:m].reshape(w.shape), st.M_R[:m].reshape(w.shape)
            ddp = (st.F_DP[m:].reshape(w.shape) - dp0) / h
            dmr = (st.M_R[m:].reshape(w.shape) - mr0) / h
            sink, borne = st.sinkage[:m].reshape(w.shape), st.converged[:m].reshape(w.shape)
        else:
            st = self.wheel_model.solve_load(w_eval, s, rtol=1e-13)
            dp0, mr0, sink, borne = st.F_DP, st.M_R, st.sinkage, st.converged
            ddp = dmr = np.zeros_like(w)
        scale = np.where(low, w / _W_FLOOR, 1.0)
        dp = k * dp0 * scale
        mr = k * mr0 * scale
        ddp = np.where(low, dp0 / _W_FLOOR, ddp)
        dmr = np.where(low, mr0 / _W_FLOOR, dmr)
        return dp, mr, ddp, dmr, np.where(low, 0.0, sink), borne | low

    # ---------------------------------------------------------------- load solve
    def solve_loads(self, pose: PlanarPose, slips: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Normal forces meeting the n_s "load" equations at given slips (batched).

        Parameters
        ----------
        pose : the terrain under the wheels.
        slips : slip ratios [-], shape (..., n_s).

        Returns
        -------
        (F_N, traction)
            Pair normal forces [N], shape (..., n_s) (negative: the wheel would
            need to be pulled down, i.e. it lifts off), and the traction residual
            [N] (force along the mean terrain tangent; > 0: the wheels pull more
            than the slope needs, the rover would accelerate).  Where the load
            equations have no solution at these slips the result is the closest
            point found; :meth:`load_residuals` tells.
        """
        F, trac, _ = self.load_residuals(pose, slips)
        return F, trac

    def load_residuals(self, pose: PlanarPose, slips: ArrayLike
                       ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:meth:`solve_loads` plus the remaining load-equation residuals [N, N*m], (..., n_s).

        Damped Newton on the n_s load equations (normal force balance, moments) with
        the wheel-soil model's load derivatives; a step is halved until the residual
        norm falls, so where no root exists the solve ends at the residual's minimum
        (:func:`~slipctl.core.quasistatic._load_newton.newton_loads`).
        """
        A_N, A_D, A_M, b, trac, load = self._matrices(pose)
        s = np.asarray(slips, dtype=float)
        shape = s.shape
        if shape[-1] != self.rover.n_s:
            raise ParameterError(f"slips of shape {shape}: last axis must be n_s = "
                                 f"{self.rover.n_s}")
        s2 = np.clip(s.reshape(-1, shape[-1]), -1.0, 1.0)
        P_N, P_D, P_M, P_b = load @ A_N, load @ A_D, load @ A_M, load @ b
        F_out, res = newton_loads(P_N, P_D, P_M, P_b, self._pair_forces, s2,
                                  self.rover.weight)
        dp, mr, _, _, _, _ = self._pair_forces(F_out, np.asarray(s2, dtype=np.float64))
        traction = F_out @ (trac @ A_N) + dp @ (trac @ A_D) + mr @ (trac @ A_M) - trac @ b
        return (np.asarray(F_out.reshape(shape), dtype=float),
                np.asarray(traction, dtype=float).reshape(shape[:-1]),
                np.asarray(res, dtype=float).reshape(shape))

    def residuals(self, pose: PlanarPose, F_N: FloatArray, F_DP: FloatArray,
                  M_R: FloatArray) -> FloatArray:
        """All n_s + 1 equilibrium residuals [N, N, N*m, N*m ...] of pair forces."""
        A_N, A_D, A_M, b, _, _ = self._matrices(pose)
        return np.asarray(A_N @ F_N + A_D @ F_DP + A_M @ M_R - b, dtype=float)

    # ---------------------------------------------------------------- a full state
    def state(self, pose: PlanarPose, slips: ArrayLike) -> tuple[EquilibriumState, float]:
        """The state at given slips [-] and its traction residual [N] (0 at equilibrium)."""
        st, trac, _ = self.state_and_residuals(pose, slips)
        return st, trac

    def state_and_residuals(self, pose: PlanarPose, slips: ArrayLike
                            ) -> tuple[EquilibriumState, float, FloatArray]:
        """:meth:`state` plus the load-equation residuals of :meth:`load_residuals`."""
        s = np.asarray(slips, dtype=float).reshape(self.rover.n_s)
        F, trac, load_res = self.load_residuals(pose, s)
        dp, mr, _, _, sink, borne = self._pair_forces(F, s)
        res = self.residuals(pose, F, dp, mr)
        c = self.speed_ratios(pose)
        r_s = self.rover.wheel.r_s
        q = travel_ratio(s)
        omega_per_v = c / (r_s * q)                  # omega_i per unit body speed [rad/m]
        e = float(np.sum(mr * omega_per_v))           # sum_i T_pair,i omega_i / v  [J/m]
        st = EquilibriumState(
            slips=s.copy(), ratios=omega_per_v / omega_per_v[0], speed_ratios=c, F_N=F,
            F_DP=dp, M_R=mr, torque=mr / self.rover.wheels_per_axle, sinkage=sink,
            borne=borne, residual=float(np.max(np.abs(res))) / self.rover.weight,
            energy_per_metre=e)
        return st, float(trac), load_res

    def classify(self, st: EquilibriumState, load_margin: float = 0.0) -> QuasiStaticResult:
        """Check a force-balanced state against F_N >= 0, |T| <= T_max and the sinkage."""
        rv = self.rover
        if not st.residual <= RESIDUAL_TOL:
            return QuasiStaticResult(
                "no_equilibrium", f"no equilibrium: the loads cannot balance the moments at "
                f"slips {np.array2string(st.slips, precision=3)} (residual "
                f"{st.residual:.2g} G)", st)
        lifted = np.flatnonzero(st.F_N - load_margin * rv.weight < 0.0)
        if lifted.size:
            i = int(lifted[0])
            return QuasiStaticResult(
                "lift_off", f"no equilibrium: wheel {i + 1} would leave the ground "
                f"(F_N{i + 1} = {st.F_N[i]:.3g} N < 0)", st)
        over = np.flatnonzero(np.abs(st.torque) > rv.t_max)
        if over.size:
            i = int(over[0])
            return QuasiStaticResult(
                "torque_limit", f"no equilibrium: wheel {i + 1} needs |T| = "
                f"{abs(st.torque[i]):.3g} N*m > T_max = {rv.t_max:g} N*m", st)
        sunk = np.flatnonzero(~st.borne)
        if sunk.size:
            i = int(sunk[0])
            return QuasiStaticResult(
                "sinks", f"no equilibrium: wheel {i + 1} sinks to its axle under "
                f"{st.F_N[i] / rv.wheels_per_axle:.3g} N", st)
        return QuasiStaticResult("ok", "equilibrium", st)

    # ---------------------------------------------------------------- Eq. 9-10
    def slips_for_ratios(self, pose: PlanarPose, ratios: ArrayLike,
                         s1: ArrayLike) -> FloatArray:
        """Slips of all wheels from wheel 1's slip and omega_i/omega_1 (Eq. 9, 10 first line).

        ``v_i = r_s omega_i q(s_i)`` with ``q = travel_ratio``, so
        ``q(s_i) = (v_i/v_1)(omega_1/omega_i) q(s_1)``; on a uniform slope with
        two wheels ``s_2 = 1 - (omega_1/omega_2)(1 - s_1)`` while driving.
        Returns shape (..., n_s).
        """
        rho = np.asarray(ratios, dtype=float)
        c = self.speed_ratios(pose)
        q1 = travel_ratio(np.asarray(s1, dtype=float))[..., None]
        q = (c / c[0]) / rho * q1
        return slip_ratio(q, 1.0, 1.0)

    def solve_ratios(self, pose: PlanarPose, ratios: ArrayLike,
                     n_scan: int = 48) -> QuasiStaticResult:
        """Forward problem: the equilibrium reached with angular-velocity ratios.

        Parameters
        ----------
        pose : the terrain.
        ratios : ``omega_i / omega_1`` for i = 2..n_s (n_s - 1 values) or for all i
            (n_s values, the first 1).  For two wheels pass ``omega_2/omega_1``,
            i.e. ``1 / (omega_1/omega_2)``.
        n_scan : grid points of the bracketing scan over wheel 1's slip.

        Returns
        -------
        QuasiStaticResult
            status ``"no_equilibrium"`` (with ``state = None``) when no slip of
            wheel 1 in [SLIP_MIN, SLIP_MAX] balances the forces.
        """
        n = self.rover.n_s
        rho = np.atleast_1d(np.asarray(ratios, dtype=float))
        if rho.size == n - 1:
            rho = np.concatenate([[1.0], rho])
        if rho.size != n or not np.all(np.isfinite(rho)) or np.any(rho <= 0.0):
            raise ParameterError(f"ratios = {ratios!r}: need {n - 1} finite positive "
                                 "omega_i/omega_1 values")
        # grid of wheel-1 slips whose implied slips all stay within the range
        grid = np.linspace(SLIP_MAX, SLIP_MIN, n_scan)
        s_all = self.slips_for_ratios(pose, rho, grid)
        keep = np.all((s_all >= SLIP_MIN) & (s_all <= SLIP_MAX), axis=1)
        if not np.any(keep):
            return QuasiStaticResult("no_equilibrium", "no equilibrium: these angular-"
                                     "velocity ratios put a wheel outside the slip range")
        grid, s_all = grid[keep], s_all[keep]
        F_scan, trac = self.solve_loads(pose, s_all)
        if trac[0] < 0.0:
            need = self.rover.weight * math.sin(float(np.mean(pose.gammas)))
            lifted = np.flatnonzero(F_scan[0] < 0.0)
            why = "".join(f"; wheel {i + 1} would leave the ground (F_N{i + 1} = "
                          f"{F_scan[0, i]:.3g} N)" for i in lifted)
            return QuasiStaticResult(
                "no_equilibrium",
                f"no equilibrium: the rover cannot climb (at the highest slips "
                f"{np.array2string(s_all[0], precision=2)} the wheels fall "
                f"{-trac[0]:.3g} N short of balancing the {need:.3g} N slope force{why})")
        # first crossing from the high-slip side going down in slip = the lowest-slip
        # root, reached when the wheels spin up from rest
        sign = np.flatnonzero((trac[:-1] >= 0.0) & (trac[1:] < 0.0))
        if not sign.size:
            if trac[-1] == 0.0:
                return self.classify(self.state(pose, s_all[-1])[0])
            return QuasiStaticResult(
                "no_equilibrium", f"no equilibrium: even at wheel-1 slip {grid[-1]:.2f} the "
                f"wheels push {trac[-1]:.3g} N more than the slope needs (cannot hold back)")
        # a crossing where a wheel would need a pulling load lies on the virtual
        # continuation below lift-off (spurious roots there, e.g. a 6-wheel rover on
        # 4 deg); the physical root is preferred when there is one
        standing = np.all(F_scan >= 0.0, axis=-1)
        physical = sign[standing[sign] & standing[sign + 1]]
        k = int(physical[-1] if physical.size else sign[-1])

        def f(s1: float) -> float:
            return float(self.solve_loads(pose, self.slips_for_ratios(pose, rho, s1))[1])

        s1 = brentq(f, float(grid[k + 1]), float(grid[k]), xtol=1e-13, rtol=1e-13)
        st, _ = self.state(pose, self.slips_for_ratios(pose, rho, s1))
        return self.classify(st)

    # ---------------------------------------------------------------- Eq. 12
    def wheel_speeds(self, pose: PlanarPose, slips: ArrayLike,
                     body_speed: float) -> FloatArray:
        """Eq. 12: wheel angular velocities [rad/s] giving body speed [m/s] at slips [-].

        ``omega_i = v_i / [r_s (1 - s_i)]`` with ``v_i`` the wheel-centre speed the
        body speed implies (kinematics of :meth:`speed_ratios`).
        """
        c = self.speed_ratios(pose)
        return wheel_speed_for(c * body_speed, np.asarray(slips, dtype=float),
                               self.rover.wheel.r_s)
