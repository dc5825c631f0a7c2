"""Snapshots of the simulated world (no pybullet): :class:`SimState`, :class:`WheelTruth`.

The records :class:`sim_bridge.world.SimWorld` returns and the message builders of
:mod:`sim_bridge.messages` read; arrays are read-only copies.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class WheelTruth:
    """Ground truth of the n wheels (rows in the rover's wheel order), from the last step.

    Attributes
    ----------
    slip : slip ratio [-] used by the wheel-soil model (Eq. 3; regularised below
        ``contact_params.v_eps``).
    slip_angle : slip angle beta [rad].
    sinkage : rim sinkage [m] (<= 0: no contact).
    theta1 : entrance angle [rad].
    omega : wheel spin about its axle [rad/s] (absolute, not relative to the body).
    contact_normal : (n, 3) unit terrain normal [-], odom frame.
    wheel_frame : (n, 3, 3) rows forward, lateral, normal [-] of each wheel frame, odom.
    terramechanics : (n, 4) F_N [N], F_DP [N], M_R [N*m], F_L [N] of the wheel-soil model,
        signed as applied (F_DP along forward, F_L along lateral, M_R resisting spin).
    wrench : (n, 6) applied force [N] and torque [N*m] at the wheel centre in the wheel
        frame (forward, lateral, normal): the terramechanics forces plus the
        documented damping (:mod:`sim_bridge.contact`).
    soil_region : (n,) the soil region under each wheel [-]: 0 the rover's soil, i the
        i-th soil patch (:class:`sim_bridge.contact.SoilPatch`); all 0 without patches.
    """

    slip: FloatArray
    slip_angle: FloatArray
    sinkage: FloatArray
    theta1: FloatArray
    omega: FloatArray
    contact_normal: FloatArray
    wheel_frame: FloatArray
    terramechanics: FloatArray
    wrench: FloatArray
    soil_region: FloatArray = field(default_factory=lambda: np.zeros(0))


@dataclass(frozen=True)
class SimState:
    """A snapshot of the world (arrays are read-only copies).

    Attributes
    ----------
    time : simulation time [s] (steps * dt).
    step : physics steps taken [-].
    position : base_link origin in odom [m].
    orientation : base_link orientation in odom, quaternion x, y, z, w [-].
    linear_velocity : base_link origin velocity in odom [m/s].
    angular_velocity : body angular velocity in odom [rad/s].
    linear_velocity_body, angular_velocity_body : the same in base_link axes
        (the REP 105 child-frame twist of nav_msgs/Odometry) [m/s, rad/s].
    imu_linear_acceleration : specific force (acceleration minus gravity) at the
        base_link origin in base_link axes [m/s^2], over the last physics step
        (at rest on flat ground: (0, 0, +g)).
    imu_angular_velocity : = angular_velocity_body [rad/s].
    joint_names : rocker, steering, then wheel joints, preset order.
    joint_position [rad], joint_velocity [rad/s], joint_effort [N*m] : per joint name
        (effort: the motor torque applied during the last step; 0 for the rockers).
    wheels : per-wheel ground truth.
    effective_work : integral of sum_i T_i*omega_i dt over the wheel motors [J].
    """

    time: float
    step: int
    position: FloatArray
    orientation: FloatArray
    linear_velocity: FloatArray
    angular_velocity: FloatArray
    linear_velocity_body: FloatArray
    angular_velocity_body: FloatArray
    imu_linear_acceleration: FloatArray
    imu_angular_velocity: FloatArray
    joint_names: tuple[str, ...]
    joint_position: FloatArray
    joint_velocity: FloatArray
    joint_effort: FloatArray
    wheels: WheelTruth
    effective_work: float

    def joint(self, name: str) -> tuple[float, float, float]:
        """``(position [rad], velocity [rad/s], effort [N*m])`` of joint ``name``."""
        try:
            i = self.joint_names.index(name)
        except ValueError:
            raise KeyError(f"no joint {name!r}; joints: {', '.join(self.joint_names)}") from None
        return (float(self.joint_position[i]), float(self.joint_velocity[i]),
                float(self.joint_effort[i]))
