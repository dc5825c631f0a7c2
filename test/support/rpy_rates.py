"""The angular velocity of RPY angle rates: a reference the kinematics tests differentiate
against (the product takes angular velocity from odometry and the IMU, never from RPY
rates)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from slipctl.core.kinematics.rotations import FloatArray, rot_y, rot_z

_EX, _EY, _EZ = np.eye(3)


def angular_velocity_from_rpy_rates(rpy: Sequence[float], rpy_rates: Sequence[float]
                                    ) -> FloatArray:
    """Angular velocity in odom [rad/s] from RPY angles [rad] and their rates [rad/s].

    For ``R = Rz(yaw) Ry(pitch) Rx(roll)``:
    ``omega = yaw_dot*z + pitch_dot*Rz(yaw) y + roll_dot*Rz(yaw) Ry(pitch) x``.
    """
    roll, pitch, yaw = (float(a) for a in rpy)
    dr, dp, dy = (float(a) for a in rpy_rates)
    del roll
    rz = rot_z(yaw)
    return np.asarray(dy * _EZ + dp * (rz @ _EY) + dr * (rz @ rot_y(pitch) @ _EX), dtype=float)
