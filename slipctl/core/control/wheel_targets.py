"""The wheel targets of one compensated command: Eq. 14-18 at its odometry sample.

What the ``inverse_kinematics`` node computes once per ``/cmd_vel_compensated``, with no
ROS in it: the command is stamped with the odometry sample the compensator stepped on;
at that sample (not older than ``max_odom_lag`` [s] behind the command's stamp) and the
chain joints' angles and rates of its stamp
(:class:`slipctl.core.inputs.chain_joints.ChainJointReader`), Eq. 14-18
(:meth:`slipctl.core.kinematics.general.ChainKinematics.commands`) for the nominal
command v_d and for the compensated one v_c give each wheel's speed [m/s] and each
steered wheel's angle [rad], within the one steering rule
(:func:`slipctl.core.control.command_path.steering_limits`).  A skid-steer's yaw rate is
scaled by its yaw gain at the nominal command's path curvature
(:meth:`slipctl.core.rover.driven.DrivenRover.yaw_gain_at`: ``effective_track /
track``, or the rover file's ``effective_track_by_curvature`` at ``|yaw_d / v_d|``).  Where a
steering angle is undefined (a wheel at rest) the last compensated angle holds.  With
``compensate_slip_angle`` the last estimated slip angles beta_i [rad] are subtracted
from the steering (Eq. 18).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from slipctl.core.control import command_path
from slipctl.core.control.modes import TargetSet
from slipctl.core.errors import DomainError
from slipctl.core.inputs.chain_joints import ChainJointReader, ChainState
from slipctl.core.inputs.joints import JointHistory
from slipctl.core.inputs.odometry import OdomSample
from slipctl.core.inputs.plausibility import InputLimits, check_components
from slipctl.core.rover.driven import DrivenRover

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class TargetRules:
    """The settings of a :class:`WheelTargetSolver` (the node's parameters).

    Attributes
    ----------
    steering_limit : the node's steering limit [rad] (the rover's own limits apply too).
    max_odom_lag : a command's odometry sample may be this much older than it [s].
    sync_tolerance : a joint sample is used if within this of the odometry stamp [s].
    compensate_slip_angle : subtract the slip angles from the steering (Eq. 18).
    """

    steering_limit: float
    max_odom_lag: float
    sync_tolerance: float
    compensate_slip_angle: bool = False


class WheelTargetSolver:
    """The wheel targets of ``rover`` for a compensated command (module docstring).

    Parameters
    ----------
    rover : the rover driven (any chain, Eq. 14-18).
    rules : the node's settings.
    limits : the plausibility bounds of the joint samples.
    """

    def __init__(self, rover: DrivenRover, rules: TargetRules, limits: InputLimits) -> None:
        self.rules, self.limits = rules, limits
        self.use_rover(rover)

    def use_rover(self, rover: DrivenRover) -> None:
        """Drive ``rover`` from now on (the last steering and slip angles at 0)."""
        self.rover = rover
        self._reader = ChainJointReader.of(rover, self.rules.sync_tolerance, self.limits)
        self._steering_limit = command_path.steering_limits(self.rules.steering_limit,
                                                            rover.steering_limits)
        self._last_delta = np.zeros(rover.n_steering)
        self.slip_angles = np.zeros(rover.n_wheels)

    def configure(self, rules: TargetRules, limits: InputLimits) -> None:
        """New settings and bounds from the next command on (the slip angles back at 0
        when they are no longer compensated)."""
        if not rules.compensate_slip_angle:
            self.slip_angles = np.zeros(self.rover.n_wheels)
        self.rules, self.limits = rules, limits
        self._reader = ChainJointReader.of(self.rover, rules.sync_tolerance, limits)
        # per configuration, not per command: the parameter capped by the joints' limits
        self._steering_limit = command_path.steering_limits(rules.steering_limit,
                                                            self.rover.steering_limits)

    def set_slip_angles(self, beta: FloatArray) -> None:
        """The latest slip angles beta_i [rad] (w,); a DomainError (nothing kept) for a
        value beyond pi or not finite."""
        check_components("slip angles", beta, np.pi, "rad")
        self.slip_angles = beta

    def solve(self, stamp_ns: int, compensated: tuple[float, float],
              nominal: tuple[float, float], odom: OdomSample | None, joints: JointHistory
              ) -> TargetSet | str:
        """Eq. 14-18 for the ``compensated`` command (v_c [m/s], yaw rate [rad/s])
        stamped ``stamp_ns`` [ns] and the ``nominal`` one (v_d, yaw rate), at ``odom``
        (the newest sample at or before the stamp; None: none) and the joint samples of
        its stamp; or why there are no targets."""
        if odom is None:
            return "no odometry sample at or before the command's stamp"
        lag = (stamp_ns - odom.stamp_ns) * 1e-9
        if lag > self.rules.max_odom_lag:
            return f"odometry stale: {lag:.3f} s old"
        state = self._reader.state(joints, odom.stamp)
        if not isinstance(state, ChainState):
            return state.text
        rover = self.rover
        # a skid-steer's effective track, at the path the rover is to drive: the
        # nominal command's curvature, for both rows (M3's v_c is not the path's speed)
        gain = rover.yaw_gain_at(*nominal)
        beta = self.slip_angles if self.rules.compensate_slip_angle else None
        try:
            rows = rover.kinematics.commands(          # one input check for both
                odom.R, state.q, [(v, gain * yaw) for v, yaw in (nominal, compensated)],
                w_body=odom.w_body, q_dot=state.q_dot, beta=beta,
                delta_fallback=self._last_delta, steering_limit=self._steering_limit)
        except DomainError as exc:            # KinematicsError: e.g. the rover on its side
            return f"kinematics: {exc}"
        self._last_delta = rows[1].delta
        return TargetSet.of(rows[0], rows[1], nominal[0])
