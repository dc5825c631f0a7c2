"""What the simulator needs of a rover, for any number of wheels (no pybullet).

:class:`SimRover` names the URDF and the roles of its joints: the wheels (velocity
motors, terramechanics contact at each), the steering joints of the steered wheels
(position motors), the passive joints (no motor: suspension), the held joints
(position motors at zero: deployment or walking joints) and an optional
differential (two passive joints geared to turn opposite, as El-Dorado II's and a
rocker-bogie's rockers).  :meth:`SimRover.from_preset` gives El-Dorado II from its
preset, exactly as the simulator always built it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sim_bridge.urdf import rover_urdf
from slipctl.core.rover.params import ParameterError, SoilParams, WheelParams, _check
from slipctl.core.rover.preset import RoverParams

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class SimRover:
    """A rover as the simulator plays it.

    Attributes
    ----------
    name : the rover's name.
    urdf : the URDF text pybullet loads (inertials complete).
    wheel_joints : the wheels' spin joints, in wheel order (the command order).
    steering_joints : the steering joints of the steered wheels, in command order
        (empty for a skid-steer rover).
    passive_joints : joints without a motor (suspension).
    held_joints : actuated joints held at zero position.
    differential : two passive joints geared to ``q_a = -q_b``, or None.
    wheel, soil : the wheel-soil model's parameters.
    mass : whole-rover mass [kg] (the static sinkage at the start pose).
    wheel_offsets : (n, 3) wheel centres in base_link at zero joint values [m].
    omega_max : wheel speed limit [rad/s]; t_max : wheel torque limit [N*m];
    steering_limit : steering angle limit [rad].
    """

    name: str
    urdf: str
    wheel_joints: tuple[str, ...]
    steering_joints: tuple[str, ...]
    passive_joints: tuple[str, ...]
    held_joints: tuple[str, ...]
    differential: tuple[str, str] | None
    wheel: WheelParams
    soil: SoilParams
    mass: float
    wheel_offsets: FloatArray
    omega_max: float
    t_max: float
    steering_limit: float

    def __post_init__(self) -> None:
        n = len(self.wheel_joints)
        if n < 1:
            raise ParameterError(f"rover {self.name}: no wheel joints")
        if np.shape(self.wheel_offsets) != (n, 3) or not np.all(
                np.isfinite(self.wheel_offsets)):
            raise ParameterError(f"rover {self.name}: wheel_offsets must be ({n}, 3) finite "
                                 f"numbers [m], got {np.asarray(self.wheel_offsets).tolist()}")
        names = self.joint_names
        if len(set(names)) != len(names):
            raise ParameterError(f"rover {self.name}: a joint has two roles in {names}")
        if self.differential is not None and not set(self.differential) <= set(
                self.passive_joints):
            raise ParameterError(f"rover {self.name}: differential {self.differential} "
                                 "must join two passive joints")
        for field in ("mass", "omega_max", "t_max", "steering_limit"):
            _check(f"rover.{field}", getattr(self, field), 0.0, None, lo_open=True)

    @property
    def n_wheels(self) -> int:
        """Number of wheels."""
        return len(self.wheel_joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The joints of ``/joint_states``: passive, held, steering, then wheels."""
        return (*self.passive_joints, *self.held_joints, *self.steering_joints,
                *self.wheel_joints)

    def weight(self, g: float = 9.81) -> float:
        """Whole-rover weight [N] for gravity g [m/s^2]."""
        return self.mass * g

    @classmethod
    def from_preset(cls, rv: RoverParams) -> SimRover:
        """El-Dorado II (or another four-wheel rocker preset) as it always was simulated:
        rockers passive (geared when ``rv.differential``), four steered wheels."""
        off = np.asarray(rv.geometry.wheel_offsets(), dtype=float)
        off.setflags(write=False)
        return cls(name=rv.name, urdf=rover_urdf(rv), wheel_joints=rv.wheel_joints,
                   steering_joints=rv.steering_joints, passive_joints=rv.rocker_joints,
                   held_joints=(),
                   differential=((rv.rocker_joints[0], rv.rocker_joints[1])
                                 if rv.differential else None),
                   wheel=rv.wheel, soil=rv.soil, mass=rv.total_mass, wheel_offsets=off,
                   omega_max=rv.omega_max, t_max=rv.t_max, steering_limit=rv.steering_limit)
