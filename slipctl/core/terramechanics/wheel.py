"""Wheel-soil interaction of a rigid lugged wheel (paper Sec. II, Eq. 1, 2, 4).

The model is Wong-Reece's stress distribution with Ding's lug effect (the soil
shears at ``r_s = r + lambda_s*h``) and slip-sinkage (``n = n0 + n1*|s|``):

* ``theta_m = (c1 + c2*s) * theta1``, ``theta2 = -c3 * theta1``;
* normal stress ``sigma = (k_c/b + k_phi) * r^n * (cos(theta_e) - cos(theta1))^n``
  where ``theta_e = theta`` in front of ``theta_m`` and
  ``theta_e = theta1 - (theta - theta2)/(theta_m - theta2)*(theta1 - theta_m)`` behind;
* shear displacement ``j = r_s*(theta1 - theta) - (v/omega)*(sin(theta1) - sin(theta))``
  with ``v/omega = r_s*(1 - s)`` when driving and ``r_s/(1 + s)`` when skidding;
* shear stress ``tau = (c + sigma*tan(phi)) * (1 - exp(-|j|/K)) * sign(j)``;
* ``F_N = b*Int(r*sigma*cos + r_s*tau*sin)``, ``F_DP = b*Int(r_s*tau*cos - r*sigma*sin)``,
  ``M_R = b*r_s^2*Int(tau)`` over ``[theta2, theta1]``;
* lateral (Ishigami et al. 2007, without the bulldozing term):
  ``j_y = (v/omega)*(theta1 - theta)*tan(beta)``,
  ``tau_y = (c + sigma*tan(phi)) * (1 - exp(-|j_y|/K_y))``, ``F_L = -b*r_s*Int(tau_y)``
  (it opposes the lateral slip, so it is negative for ``beta > 0``).

Angles are measured from the downward vertical through the wheel centre,
positive towards the direction of travel, in rad.  Every evaluation is
vectorised: states are numpy arrays of any (broadcast) shape, and the
integrals use fixed Gauss-Legendre rules on the two smooth pieces
``[theta_m, theta1]`` and ``[theta2, theta_m]`` (the stress has a kink at theta_m),
looped in compiled code (:mod:`slipctl.core.terramechanics._kernels`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipctl.core.errors import DomainError
from slipctl.core.rover.params import SoilParams, WheelParams
from slipctl.core.terramechanics import _kernels as _k
from slipctl.core.terramechanics.travel import travel_ratio
from slipctl.core.validation import ParameterError

FloatArray = NDArray[np.float64]

#: Largest entrance angle the load solve considers [rad]: the wheel sunk to its axle.
THETA1_MAX = 0.5 * math.pi
#: Smallest entrance angle the load solve considers [rad].
THETA1_MIN = 1e-7
#: Largest |slip angle| used in the lateral shear [rad] (tan stays finite).
BETA_MAX = math.radians(85.0)
#: Slip ratios are clipped to [-SLIP_LIMIT, 1] inside the model (s = -1 is a
#: locked wheel whose v/omega is infinite).
SLIP_LIMIT = 1.0 - 1e-9


class SlipRangeError(DomainError):
    """A slip ratio is not finite or lies outside [-1, 1]."""


class LoadError(DomainError):
    """A vertical load is not finite or is negative."""


@dataclass(frozen=True)
class ContactForces:
    """Soil reaction on one or many wheels (arrays of the state's shape).

    Attributes
    ----------
    F_N : normal force [N]
    F_DP : drawbar pull [N]
    M_R : resistance moment about the axle [N*m]
    F_L : lateral force [N] (0 when no slip angle was given)
    theta1 : entrance angle [rad]
    theta_m : angle of maximum normal stress [rad]
    theta2 : leaving angle [rad]
    n : sinkage exponent [-]
    """

    F_N: FloatArray
    F_DP: FloatArray
    M_R: FloatArray
    F_L: FloatArray
    theta1: FloatArray
    theta_m: FloatArray
    theta2: FloatArray
    n: FloatArray


@dataclass(frozen=True)
class WheelState(ContactForces):
    """A load-solved wheel state (Eq. 4): the forces plus the sinkage.

    Attributes
    ----------
    sinkage : rim sinkage ``r*(1 - cos(theta1))`` [m]
    converged : True where ``F_N = W`` was met (False: the wheel would sink
        past its axle, ``theta1 > pi/2``, under that load)
    """

    sinkage: FloatArray = field(default_factory=lambda: np.zeros(0))
    converged: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))


def _as_slip(s: ArrayLike) -> FloatArray:
    s_a = np.asarray(s, dtype=float)
    if s_a.size and not (s_a.min() >= -1.0 and s_a.max() <= 1.0):   # NaN fails both
        bad = ~np.isfinite(s_a) | (s_a < -1.0) | (s_a > 1.0)
        first = s_a[bad].flat[0] if s_a.ndim else float(s_a)
        raise SlipRangeError(f"slip ratio must be finite and in [-1, 1], got {first!r}")
    return s_a if not s_a.size or s_a.min() >= -SLIP_LIMIT else np.maximum(s_a, -SLIP_LIMIT)


@dataclass(frozen=True)
class WheelSoilModel:
    """A wheel on a soil: vectorised stresses, forces and the load solve.

    Parameters
    ----------
    wheel, soil : the parameter sets (validated on their own construction).
    n_quad : Gauss-Legendre nodes per piece of the contact arc (two pieces);
        8 keeps F_DP and M_R within 0.05 % of adaptive quadrature.
    """

    wheel: WheelParams
    soil: SoilParams
    n_quad: int = 8
    _kernel_params: FloatArray = field(init=False, repr=False, compare=False)
    _quad_nodes: FloatArray = field(init=False, repr=False, compare=False)
    _quad_weights: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if isinstance(self.n_quad, bool) or not 2 <= self.n_quad <= 200:
            raise ParameterError(f"n_quad = {self.n_quad!r} is outside [2, 200]")
        k_sum = self.soil.k_c / self.wheel.b + self.soil.k_phi
        if not k_sum > 0.0:
            raise ParameterError(
                f"soil.k_c/wheel.b + soil.k_phi = {k_sum!r} must be positive "
                f"(k_c = {self.soil.k_c!r}, b = {self.wheel.b!r})")
        x, w = np.polynomial.legendre.leggauss(self.n_quad)
        soil, wheel = self.soil, self.wheel
        p = np.zeros(_k.N_PARAMS)
        p[[_k.R, _k.RS, _k.B]] = wheel.r, wheel.r_s, wheel.b
        p[[_k.KC, _k.KPHI, _k.N0, _k.N1, _k.C]] = soil.k_c, soil.k_phi, soil.n0, soil.n1, soil.c
        p[[_k.TPHI, _k.KX, _k.KY]] = math.tan(soil.phi), soil.K, soil.lateral_K
        p[[_k.C1, _k.C2, _k.C3]] = soil.c1, soil.c2, soil.c3
        object.__setattr__(self, "_kernel_params", p)
        object.__setattr__(self, "_quad_nodes", np.ascontiguousarray(0.5 * (x + 1.0)))
        object.__setattr__(self, "_quad_weights", np.ascontiguousarray(0.5 * w))

    # ------------------------------------------------------------------ angles
    def angle_laws(self, theta1: ArrayLike, s: ArrayLike) -> tuple[FloatArray, FloatArray,
                                                                  FloatArray]:
        """``(theta_m [rad], theta2 [rad], n [-])`` for entrance angle theta1 [rad], slip s [-]."""
        t1, s_a = np.broadcast_arrays(np.asarray(theta1, dtype=float), _as_slip(s))
        soil = self.soil
        k = np.minimum(np.maximum(soil.c1 + soil.c2 * s_a, -soil.c3), 1.0)
        return t1 * k, -soil.c3 * t1, soil.n0 + soil.n1 * np.abs(s_a)

    # ------------------------------------------------------------------ forward
    def forces(self, theta1: ArrayLike, s: ArrayLike,
               beta: ArrayLike | None = None) -> ContactForces:
        """Soil reaction for given entrance angles and slips (forward problem).

        Parameters
        ----------
        theta1 : array_like
            Entrance angle [rad], >= 0 (0: no contact, all forces 0).
        s : array_like
            Slip ratio [-] in [-1, 1] (Eq. 3).
        beta : array_like, optional
            Slip angle [rad] (``atan(v_y / v_x)`` of the wheel centre); None for
            no lateral force.

        Returns
        -------
        ContactForces
            Arrays of the broadcast shape of the inputs.
        """
        t1 = np.maximum(np.asarray(theta1, dtype=float), 0.0)
        s_a = _as_slip(s)
        if beta is None:
            t1, s_a = np.broadcast_arrays(t1, s_a)
            tb = np.zeros(t1.size)
        else:
            t1, s_a, b_a = np.broadcast_arrays(t1, s_a, np.asarray(beta, dtype=float))
            tb = np.tan(np.minimum(np.maximum(b_a.ravel(), -BETA_MAX), BETA_MAX))
        return self._package(t1, s_a, self.forces_raw(t1.ravel(), s_a.ravel(), tb))

    def _package(self, t1: FloatArray, s: FloatArray, out: FloatArray) -> ContactForces:
        shape = t1.shape
        soil = self.soil
        k = np.minimum(np.maximum(soil.c1 + soil.c2 * s, -soil.c3), 1.0)
        return ContactForces(F_N=out[:, 0].reshape(shape), F_DP=out[:, 1].reshape(shape),
                             M_R=out[:, 2].reshape(shape), F_L=out[:, 3].reshape(shape),
                             theta1=t1, theta_m=t1 * k, theta2=-soil.c3 * t1,
                             n=soil.n0 + soil.n1 * np.abs(s))

    def forces_raw(self, theta1: FloatArray, s: FloatArray, tan_beta: FloatArray) -> FloatArray:
        """Hot path for the simulator: no validation, no copies of the inputs.

        Parameters are 1-D float64 arrays of one length: entrance angle [rad]
        (>= 0), slip [-] (already in [-1, 1)), tan of the slip angle [-].
        Returns an ``(n, 4)`` array of ``F_N [N], F_DP [N], M_R [N*m], F_L [N]``.
        """
        out = np.empty((theta1.shape[0], 4))
        _k.forces_many(np.ascontiguousarray(theta1, dtype=float),
                       np.ascontiguousarray(s, dtype=float),
                       np.ascontiguousarray(tan_beta, dtype=float),
                       self._kernel_params, self._quad_nodes, self._quad_weights, out)
        return out

    def stresses(self, theta: ArrayLike, theta1: float, s: float) -> tuple[FloatArray,
                                                                           FloatArray]:
        """Normal and shear stress ``(sigma, tau)`` [Pa] at angles theta [rad] of one state.

        For plots and checks (zero outside ``[theta2, theta1]``).
        """
        th = np.asarray(theta, dtype=float)
        s_a = float(_as_slip(s))
        soil, wheel = self.soil, self.wheel
        tm, t2, n = (float(v) for v in self.angle_laws(theta1, s_a))
        span = tm - t2
        rear = theta1 - (th - t2) / (span if span > 0.0 else 1.0) * (theta1 - tm)
        theta_e = np.where(th >= tm, th, rear)
        inside = (th >= t2) & (th <= theta1)
        base = np.maximum(np.cos(theta_e) - math.cos(theta1), 0.0)
        sigma = np.where(inside, (soil.k_c / wheel.b + soil.k_phi) * wheel.r ** n * base ** n,
                         0.0)
        vw = wheel.r_s * float(travel_ratio(s_a))
        j = wheel.r_s * (theta1 - th) - vw * (math.sin(theta1) - np.sin(th))
        tau = np.where(inside, (soil.c + sigma * math.tan(soil.phi))
                       * np.copysign(-np.expm1(-np.abs(j) / soil.K), j), 0.0)
        return sigma, tau

    # ------------------------------------------------------------------ Eq. 4
    def solve_load(self, W: ArrayLike, s: ArrayLike, beta: ArrayLike | None = None,
                   rtol: float = 1e-10, max_iter: int = 100) -> WheelState:
        """Inverse problem of Eq. 4: the state carrying vertical load W at slip s.

        Solves ``F_N(theta1, s) = W`` for the entrance angle (safeguarded secant
        on ``log F_N`` against ``log theta1``, nearly linear since
        ``F_N ~ theta1^(2n+1)``), then evaluates the forces there.

        Parameters
        ----------
        W : array_like
            Vertical load [N], >= 0 (0 gives no contact and zero forces).
        s : array_like
            Slip ratio [-] in [-1, 1].
        beta : array_like, optional
            Slip angle [rad] for the lateral force.
        rtol : float
            Relative tolerance on ``F_N = W``.

        Returns
        -------
        WheelState
            Forces, angles, sinkage [m] and a ``converged`` mask (False where
            the load exceeds what the soil bears before ``theta1 = pi/2``).

        Raises
        ------
        LoadError
            W is non-finite or negative.
        SlipRangeError
            s is non-finite or outside [-1, 1].
        """
        W_a = np.asarray(W, dtype=float)
        if W_a.size and not (W_a.min() >= 0.0 and W_a.max() < np.inf):   # NaN fails
            bad = ~np.isfinite(W_a) | (W_a < 0.0)
            first = W_a[bad].flat[0] if W_a.ndim else float(W_a)
            raise LoadError(f"vertical load must be finite and >= 0 N, got {first!r}")
        s_a = _as_slip(s)
        if W_a.shape != s_a.shape:
            W_a, s_a = np.broadcast_arrays(W_a, s_a)
        shape = W_a.shape
        n = W_a.size
        theta1 = np.empty(n)
        ok = np.empty(n, dtype=np.bool_)
        out = np.empty((n, 4))
        if beta is None:
            tb = np.zeros(n)
        else:
            b_a = np.broadcast_to(np.asarray(beta, dtype=float), shape).ravel()
            tb = np.tan(np.minimum(np.maximum(b_a, -BETA_MAX), BETA_MAX))
        s_flat = np.ascontiguousarray(s_a.ravel())
        _k.solve_and_evaluate(np.ascontiguousarray(W_a.ravel()), s_flat, tb,
                              self._kernel_params, self._quad_nodes, self._quad_weights,
                              THETA1_MIN, THETA1_MAX, rtol, max_iter, theta1, ok, out)
        t1 = theta1.reshape(shape)
        f = self._package(t1, s_a, out)
        return WheelState(F_N=f.F_N, F_DP=f.F_DP, M_R=f.M_R, F_L=f.F_L, theta1=f.theta1,
                          theta_m=f.theta_m, theta2=f.theta2, n=f.n,
                          sinkage=self.wheel.r * (1.0 - np.cos(t1)),
                          converged=ok.reshape(shape))

def simplified_resistance_torque(F_DP: ArrayLike, F_N: ArrayLike, theta1: ArrayLike,
                                 theta_m: ArrayLike, theta2: ArrayLike,
                                 r_s: float) -> FloatArray:
    """Closed form of Eq. 2 for the resistance moment M_R [N*m].

    ``M_R = r_s*C*(F_DP*A + F_N*B) / (A^2 + B^2)`` with A, B, C of the paper,
    from drawbar pull F_DP [N], normal force F_N [N], angles [rad], r_s [m].
    """
    t1 = np.asarray(theta1, dtype=float)
    tm = np.asarray(theta_m, dtype=float)
    t2 = np.asarray(theta2, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        A = (np.cos(tm) - np.cos(t2)) / (tm - t2) + (np.cos(tm) - np.cos(t1)) / (t1 - tm)
        B = (np.sin(tm) - np.sin(t2)) / (tm - t2) + (np.sin(tm) - np.sin(t1)) / (t1 - tm)
        C = 0.5 * (t1 - t2)
        out = r_s * C * (np.asarray(F_DP) * A + np.asarray(F_N) * B) / (A * A + B * B)
    return np.asarray(out, dtype=float)
