"""``inverse_kinematics``: Eq. 14-18, wheel velocities and steering angles.

Once per ``/cmd_vel_compensated`` (v_c, stamped with the odometry sample the
compensator stepped on) it computes each wheel's speed v_i [m/s] and each steered
wheel's angle delta_di [rad] for v_c and for v_d (``/cmd_vel``) over the rover's chains
(:meth:`slipctl.core.kinematics.general.ChainKinematics.command`), at that odometry
sample (:class:`slipctl.core.inputs.odometry.OdometryHistory`) and its joint angles
(:class:`slipctl.core.control.wheel_targets.WheelTargetSolver`), and publishes
``~/wheel_targets``, marked not ok with the reason when it cannot (the mux then answers
with a stop).  The rover: El-Dorado II, ``rover:=FILE`` or the driver's
``/robot_description`` (docs/rovers.md).  Fail-safe rules: docs/safety.md.
"""

from __future__ import annotations

from typing import Any

from geometry_msgs.msg import Twist, TwistStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from slipctl.core.control.modes import TargetSet
from slipctl.core.control.wheel_targets import TargetRules, WheelTargetSolver
from slipctl.core.errors import DomainError
from slipctl.core.inputs.joints import JointHistory
from slipctl.core.inputs.odometry import OdometryHistory
from slipctl.core.rover.driven import steering_limits
from slipctl.core.rover.rover_file import default_rover
from slipctl.ros import topics
from slipctl.ros.cdr import JointStateReader
from slipctl.ros.convert import (
    decode_twist_stamped,
    handed_targets,
    joint_arrays,
    twist_values,
    vector,
)
from slipctl.ros.entry import run_nodes
from slipctl.ros.freshness import Freshness
from slipctl.ros.logs import ProblemLog, ros_seconds
from slipctl.ros.managed import ManagedNode
from slipctl.ros.motion import motion_intake, motion_specs, subscribe_motion
from slipctl.ros.paramspec import ParamSpec, declare_parameters
from slipctl.ros.rover_params import limit_specs, limits_from, steering_limit_spec
from slipctl.ros.rover_source import rover_spec
from slipctl.ros.timeouts import input_timeout_spec, max_odom_lag_spec, sync_tolerance_spec
from slipctl.ros.warmup import ready_kernels

LIMITS = ("max_body_speed", "max_body_rate", "max_position", "max_joint_angle",
          "max_joint_rate", "max_stamp_lead")
#: Odometry samples kept to pair a compensated command with its sample.
ODOM_HISTORY = 16


def param_specs() -> list[ParamSpec]:
    """The node's parameters (the steering limit's default: the default rover's)."""
    return [
        rover_spec(),
        steering_limit_spec(min(steering_limits(default_rover()))),
        ParamSpec("compensate_slip_angle", False,
                  "subtract the estimated slip angles beta_i (Eq. 18) from the steering"),
        input_timeout_spec(what="/cmd_vel (then v_d = 0)"),
        max_odom_lag_spec(),
        # joints move slowly and a command is answered at once: the last joint sample
        # of a quarter second serves (the estimator pairs samples: 0.02 s)
        sync_tolerance_spec(0.25),
        *motion_specs(),
        *limit_specs(*LIMITS),
    ]


class InverseKinematicsNode(ManagedNode):
    """Thin shell over :class:`slipctl.core.control.wheel_targets.WheelTargetSolver`."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("inverse_kinematics", **kwargs)

    def configure(self) -> None:
        self._params = declare_parameters(self, param_specs(), on_change=self._on_change)
        self._limits = limits_from(self._params)
        self._log = ProblemLog(self)
        self._intake = motion_intake(str(self._params["motion_type"]),
                                     float(self._params["pose_window"]), self._limits)
        ready_kernels(self)                 # not at the first message
        self._joints = JointHistory()
        self._odom = OdometryHistory(ODOM_HISTORY)
        self._nominal = (0.0, 0.0)
        self._nominal_rx = Freshness(self, bool(self.get_parameter("use_sim_time").value))
        self._pub = self.create_publisher(Float64MultiArray, "~/wheel_targets", 10)
        # raw: the few fields used are read off the bytes (slipctl.ros.cdr)
        self._cmd = self.create_intake(Twist, topics.CMD_VEL, self._on_cmd)   # per command
        self.create_subscription(TwistStamped, topics.CMD_VEL_COMPENSATED,    # in process:
                                 self._on_compensated, 10, raw=True, values=True)  # values
        subscribe_motion(self, str(self._params["motion_type"]), self._on_odom)
        self._joint_reader = JointStateReader()
        self.create_sensor_subscription(JointState, topics.JOINT_STATES, self._on_joints, 10)
        # the slip angles only while they are used (one delivery a period less)
        self._beta_sub: Any = None
        self._solver = WheelTargetSolver(self.rover_in_force(
            str(self._params["rover"]), lambda r: self._solver.use_rover(r),  # noqa: PLW0108
            lambda: self._solver.rover, lambda: self._joints), self._rules(self._params),
            self._limits)                                 # (PLW0108: the solver is made here)
        self._subscribe_beta(bool(self._params["compensate_slip_angle"]))

    def deactivate(self) -> None:                # managed: "no targets", the mux stops
        rover = self._solver.rover
        self._pub.publish(handed_targets(self._pub, None, 0, rover.n_wheels, rover.n_steering))

    # ----------------------------------------------------------------- parameters
    @staticmethod
    def _rules(params: dict[str, Any]) -> TargetRules:
        """The solver's settings of the parameters ``params``."""
        return TargetRules(steering_limit=float(params["steering_limit"]),
                           max_odom_lag=float(params["max_odom_lag"]),
                           sync_tolerance=float(params["sync_tolerance"]),
                           compensate_slip_angle=bool(params["compensate_slip_angle"]))

    def _on_change(self, changed: dict[str, Any]) -> None:
        new = {**self._params, **changed}
        limits = limits_from(new)                      # raises before anything changes
        self._params, self._limits = new, limits
        self._intake.limits = limits
        self._solver.configure(self._rules(new), limits)
        self._subscribe_beta(bool(new["compensate_slip_angle"]))

    def _subscribe_beta(self, on: bool) -> None:
        if on and self._beta_sub is None:
            self._beta_sub = self.create_subscription(Float64MultiArray, topics.SLIP_ANGLE,
                                                      self._on_beta, 10, raw=True)
        elif not on and self._beta_sub is not None:
            self.destroy_subscription(self._beta_sub)
            self._beta_sub = None

    # ----------------------------------------------------------------- inputs
    def _on_cmd(self, msg: Twist | bytes) -> None:
        try:
            self._nominal = twist_values(msg, self._limits)
        except DomainError as exc:
            self._log.warn("cmd_vel", f"/cmd_vel dropped: {exc}")
            return
        self._nominal_rx.mark()

    def _on_odom(self, msg: bytes) -> None:
        got = self._intake.take(msg, ros_seconds(self))
        if got.sample is None:
            self._log.report(got.problem)
            return
        pending = self._odom.add(got.sample, got.went_back)
        if pending is not None:                   # a command that waited for this sample
            self._compute(*pending)

    def _on_joints(self, msg: JointState | bytes) -> None:
        try:
            self._joints.update(*joint_arrays(msg, self._joint_reader))
        except DomainError as exc:
            self._log.warn("joints", f"joint state dropped: {exc}")

    def _on_beta(self, msg: Float64MultiArray | bytes) -> None:
        try:
            self._solver.set_slip_angles(vector(msg, self._solver.rover.n_wheels,
                                                "slip angles"))
        except DomainError as exc:
            self._log.warn("beta", f"slip angles dropped: {exc}")

    def _on_compensated(self, msg: TwistStamped | bytes | tuple[int, float, float]) -> None:
        try:
            stamp, v_c, yaw_c = decode_twist_stamped(msg, self._limits,
                                                     topics.CMD_VEL_COMPENSATED)
        except DomainError as exc:
            self._log.warn("cmd_vel_compensated", f"{topics.CMD_VEL_COMPENSATED} dropped: "
                           f"{exc}")
            return
        if self._odom.request(stamp, (stamp, v_c, yaw_c)):   # else its sample is on its way
            self._compute(stamp, v_c, yaw_c)

    # ----------------------------------------------------------------- output
    def _compute(self, stamp: int, v_c: float, yaw_c: float) -> None:
        """Targets for the compensated command stamped ``stamp`` [ns]."""
        targets, why = self._targets(stamp, v_c, yaw_c)
        if targets is None:
            self._log.warn(f"no-targets:{why.split(':')[0]}", f"no wheel targets: {why}")
        rover = self._solver.rover              # in process: the values to the mux first
        self._pub.publish(handed_targets(self._pub, targets, stamp, rover.n_wheels,
                                         rover.n_steering))

    def _targets(self, stamp: int, v_c: float, yaw_c: float) -> tuple[TargetSet | None, str]:
        """The solver's targets for v_c and v_d (zero once /cmd_vel is stale) at the
        command's odometry sample (None: no targets, and why)."""
        self._cmd.poll(float(self._params["input_timeout"]))
        nominal = ((0.0, 0.0) if self._nominal_rx.stale(float(self._params["input_timeout"]))
                   else self._nominal)
        got = self._solver.solve(stamp, (v_c, yaw_c), nominal, self._odom.at(stamp),
                                 self._joints)
        return (None, got) if isinstance(got, str) else (got, "")


def main(args: list[str] | None = None) -> int:
    """``ros2 run slipctl inverse_kinematics``."""
    return run_nodes([InverseKinematicsNode], args)
