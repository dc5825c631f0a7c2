"""Scalar reference of the wheel-soil model: scipy ``quad`` + ``brentq``.

The same equations as :mod:`slipctl.core.terramechanics.wheel`, written point by
point and integrated adaptively, with no shared code path: it is the yardstick
for the vectorised model's accuracy (tests, benchmark), not for production use.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from scipy.integrate import quad
from scipy.optimize import brentq

from slipctl.core.rover.params import SoilParams, WheelParams


@dataclass(frozen=True)
class RefState:
    """One reference state: angles [rad], sinkage [m], forces [N], moment [N*m]."""

    theta1: float
    sinkage: float
    F_N: float
    F_DP: float
    M_R: float


class ReferenceModel:
    """Scalar, adaptive-quadrature evaluation of the wheel-soil model."""

    def __init__(self, wheel: WheelParams, soil: SoilParams) -> None:
        self.wheel = wheel
        self.soil = soil

    def _angles(self, theta1: float, s: float) -> tuple[float, float, float]:
        soil = self.soil
        k = min(max(soil.c1 + soil.c2 * s, -soil.c3), 1.0)
        return k * theta1, -soil.c3 * theta1, soil.n0 + soil.n1 * abs(s)

    def sigma(self, theta: float, theta1: float, s: float) -> float:
        """Normal stress [Pa] at angle theta [rad]."""
        tm, t2, n = self._angles(theta1, s)
        if theta >= tm:
            arg = theta
        else:
            arg = theta1 - (theta - t2) / (tm - t2) * (theta1 - tm)
        base = max(math.cos(arg) - math.cos(theta1), 0.0)
        soil, wheel = self.soil, self.wheel
        return float((soil.k_c / wheel.b + soil.k_phi) * wheel.r ** n * base ** n)

    def tau(self, theta: float, theta1: float, s: float) -> float:
        """Shear stress [Pa] at angle theta [rad]."""
        r_s = self.wheel.r_s
        ratio = 1.0 - s if s >= 0.0 else 1.0 / (1.0 + s)
        j = r_s * ((theta1 - theta) - ratio * (math.sin(theta1) - math.sin(theta)))
        mag = (self.soil.c + self.sigma(theta, theta1, s) * math.tan(self.soil.phi)) * (
            1.0 - math.exp(-abs(j) / self.soil.K))
        return math.copysign(mag, j)

    def forces(self, theta1: float, s: float) -> tuple[float, float, float]:
        """``(F_N [N], F_DP [N], M_R [N*m])`` by adaptive quadrature."""
        if theta1 <= 0.0:
            return 0.0, 0.0, 0.0
        tm, t2, _ = self._angles(theta1, s)
        r, r_s, b = self.wheel.r, self.wheel.r_s, self.wheel.b

        def integral(fun: object) -> float:
            total = 0.0
            for lo, hi in ((t2, tm), (tm, theta1)):
                if hi > lo:
                    total += quad(fun, lo, hi, epsabs=1e-12, epsrel=1e-10, limit=200)[0]
            return total

        f_n = b * integral(lambda t: r * self.sigma(t, theta1, s) * math.cos(t)
                           + r_s * self.tau(t, theta1, s) * math.sin(t))
        f_dp = b * integral(lambda t: r_s * self.tau(t, theta1, s) * math.cos(t)
                            - r * self.sigma(t, theta1, s) * math.sin(t))
        m_r = b * r_s * r_s * integral(lambda t: self.tau(t, theta1, s))
        return f_n, f_dp, m_r

    def solve_load(self, W: float, s: float) -> RefState:
        """Entrance angle with ``F_N = W`` by Brent's method, then the forces."""
        theta1 = brentq(lambda t: self.forces(t, s)[0] - W, 1e-9, 0.5 * math.pi,
                        xtol=1e-14, rtol=1e-13)
        f_n, f_dp, m_r = self.forces(theta1, s)
        return RefState(theta1=theta1, sinkage=self.wheel.r * (1.0 - math.cos(theta1)),
                        F_N=f_n, F_DP=f_dp, M_R=m_r)
