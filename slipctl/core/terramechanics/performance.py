"""Single-wheel performance against slip: the curves of the paper's Fig. 2."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipctl.core.terramechanics.travel import driving_power, tractive_efficiency
from slipctl.core.terramechanics.wheel import WheelSoilModel, simplified_resistance_torque
from slipctl.core.validation import ParameterError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class TractionCurve:
    """Load-solved wheel states over a slip sweep (arrays of one length).

    Attributes
    ----------
    slip : slip ratio [-]
    sinkage : rim sinkage [m]
    theta1 : entrance angle [rad]
    drawbar_pull : F_DP [N]
    resistance_torque : M_R = driving torque T [N*m]
    resistance_torque_eq2 : M_R from the closed form of Eq. 2 [N*m]
    power : P = T*omega at the travel speed (Eq. 5) [W]
    tractive_efficiency : TE (Eq. 6) [-]
    converged : the load solve met F_N = W
    load : vertical load W [N]
    speed : travel speed v [m/s]
    """

    slip: FloatArray
    sinkage: FloatArray
    theta1: FloatArray
    drawbar_pull: FloatArray
    resistance_torque: FloatArray
    resistance_torque_eq2: FloatArray
    power: FloatArray
    tractive_efficiency: FloatArray
    converged: NDArray[np.bool_]
    load: float
    speed: float

    def eq2_relative_error(self) -> FloatArray:
        """|M_R(Eq. 2) - M_R(integrated)| / |M_R(integrated)| [-] per point."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.asarray(np.abs(self.resistance_torque_eq2 - self.resistance_torque)
                              / np.abs(self.resistance_torque), dtype=float)

    def te_peak_slip(self) -> float:
        """Slip ratio [-] where the tractive efficiency peaks (NaN if none is positive)."""
        te = np.where(self.converged & np.isfinite(self.tractive_efficiency),
                      self.tractive_efficiency, -np.inf)
        if not np.any(te > 0.0):
            return float("nan")
        return float(self.slip[int(np.argmax(te))])


def traction_curve(model: WheelSoilModel, load: float, slips: ArrayLike,
                   speed: float = 0.01) -> TractionCurve:
    """Solve Eq. 4 at each slip for vertical load ``load`` [N]; travel speed [m/s].

    Raises ValueError (LoadError, SlipRangeError) for a bad load, slip or speed.
    """
    if not np.isfinite(speed) or speed <= 0.0:
        raise ParameterError(f"travel speed must be finite and > 0 m/s, got {speed!r}")
    s = np.asarray(slips, dtype=float)
    st = model.solve_load(np.full(s.shape, float(load)), s)
    r_s = model.wheel.r_s
    m_eq2 = simplified_resistance_torque(st.F_DP, st.F_N, st.theta1, st.theta_m, st.theta2, r_s)
    return TractionCurve(
        slip=s, sinkage=st.sinkage, theta1=st.theta1, drawbar_pull=st.F_DP,
        resistance_torque=st.M_R, resistance_torque_eq2=m_eq2,
        power=driving_power(st.M_R, speed, s, r_s),
        tractive_efficiency=tractive_efficiency(st.F_DP, st.M_R, s, r_s),
        converged=st.converged, load=float(load), speed=float(speed))
