"""``inverse_kinematics``: Eq. 14-18, wheel velocities and steering angles.

Once per ``/cmd_vel_compensated`` (geometry_msgs/TwistStamped: v_c and yaw rate,
stamped with the odometry sample the compensator stepped on) it computes every
wheel's desired linear velocity v_i [m/s] and steering angle delta_di [rad] for v_c
and for v_d (``/cmd_vel``), from the attitude and body rates of that odometry
sample (``/odom``) and the rocker angles (``/joint_states``, merged by name), with
the contact normals of :func:`slipctl.core.kinematics.tree.contact_normals`.  It
publishes ``~/wheel_targets`` (:func:`slipctl.ros.convert.encode_targets`), also
when it cannot compute them (then marked not ok, so the mux answers with a stop
and names what was missing).  Fail-safe rules: docs/safety.md.

Any rover (docs/rovers.md): with ``rover:=FILE``, or once the driver's
``/robot_description`` names a rover other than the preset's
(:mod:`slipctl.ros.rover_source`), Eq. 14-18 run over that rover's chains
(:meth:`slipctl.core.kinematics.general.ChainKinematics.command`): one speed per wheel,
one angle per steered wheel, from the angles of every steering and suspension joint.
Joint states that do not fit the rover (a joint missing) give no targets, and the
message names the missing and the unexpected joints.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from slipctl.core.control.modes import TargetSet
from slipctl.core.errors import DomainError
from slipctl.core.inputs.joints import JointHistory, joint_mismatch
from slipctl.core.inputs.plausibility import check_components, check_stamp
from slipctl.core.inputs.rockers import RockerStateError, rockers_at
from slipctl.core.kinematics.inverse import command_targets
from slipctl.core.kinematics.tree import contact_normals
from slipctl.core.rover.driven import DrivenRover
from slipctl.core.rover.preset import load_rover
from slipctl.ros import topics
from slipctl.ros.cdr import JointStateReader
from slipctl.ros.convert import (
    OdomSample,
    decode_twist_stamped,
    joint_arrays,
    odom_sample,
    targets_bytes,
    twist_values,
    vector,
)
from slipctl.ros.entry import run_nodes
from slipctl.ros.freshness import Freshness
from slipctl.ros.logs import ProblemLog, ros_seconds
from slipctl.ros.paramspec import ParamSpec, declare_parameters
from slipctl.ros.rover_params import (
    geometry_from,
    geometry_specs,
    joint_specs,
    limit_specs,
    limits_from,
    steering_limit_spec,
)
from slipctl.ros.rover_source import (
    DescriptionWatch,
    load_rover_param,
    rover_spec,
)
from slipctl.ros.timeouts import INPUT_TIMEOUT, input_timeout_spec, sync_tolerance_spec
from slipctl.ros.warmup import ready_kernels

LIMITS = ("max_body_speed", "max_body_rate", "max_position", "max_joint_angle",
          "max_joint_rate", "max_stamp_lead")
#: Odometry samples kept to pair a compensated command with its sample.
ODOM_HISTORY = 16


def param_specs() -> list[ParamSpec]:
    """The node's parameters (defaults from the rover preset)."""
    rover = load_rover()
    return [
        rover_spec(),
        *joint_specs(rover, "rocker_joints"),
        *geometry_specs(rover),
        steering_limit_spec(rover),
        ParamSpec("compensate_slip_angle", False,
                  "subtract the estimated slip angles beta_i (Eq. 18) from the steering"),
        input_timeout_spec(what="/cmd_vel (then v_d = 0) or odometry"),
        # rockers move slowly and a command is answered at once: the last rocker
        # sample of the input timeout serves (the estimator pairs samples: 0.02 s)
        sync_tolerance_spec(INPUT_TIMEOUT),
        *limit_specs(*LIMITS),
    ]


class InverseKinematicsNode(Node):
    """Thin shell over :func:`slipctl.core.kinematics.tree.command_targets`."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("inverse_kinematics", **kwargs)
        self._p = declare_parameters(self, param_specs(), on_change=self._on_change)
        self._geom = geometry_from(self._p)
        self._limits = limits_from(self._p)
        self._log = ProblemLog(self)
        ready_kernels(self)                 # not at the first message
        self._rockers = tuple(self._p["rocker_joints"])
        self._rover: DrivenRover | None = None
        self._n_wheels, self._n_steering = 4, 4
        self._joints = JointHistory()
        self._odom: deque[OdomSample] = deque(maxlen=ODOM_HISTORY)
        self._pending: tuple[int, float, float] | None = None
        self._nominal = (0.0, 0.0)
        self._nominal_rx = Freshness(self, bool(self.get_parameter("use_sim_time").value))
        self._beta = np.zeros(4)
        self._last_delta = np.zeros(4)
        self._pub = self.create_publisher(Float64MultiArray, "~/wheel_targets", 10)
        # raw: the few fields used are read off the bytes (slipctl.ros.cdr)
        self.create_subscription(Twist, topics.CMD_VEL, self._on_cmd, 10, raw=True)
        self.create_subscription(TwistStamped, topics.CMD_VEL_COMPENSATED,
                                 self._on_compensated, 10, raw=True)
        self.create_subscription(Odometry, topics.ODOM, self._on_odom, 10, raw=True)
        self._joint_reader = JointStateReader()
        self.create_subscription(JointState, topics.JOINT_STATES, self._on_joints, 10,
                                 raw=True)
        # the slip angles only while they are used (one delivery a period less)
        self._beta_sub: Any = None
        self._subscribe_beta(bool(self._p["compensate_slip_angle"]))
        if self._p["rover"]:
            self._use(DrivenRover.from_model(load_rover_param(
                "inverse_kinematics", str(self._p["rover"]))))
        else:
            self._description = DescriptionWatch(self, self._use)

    # ----------------------------------------------------------------- the rover
    def _use(self, rover: DrivenRover) -> None:
        """Drive ``rover`` from now on (any chain, Eq. 14-18)."""
        self._rover = rover
        self._n_wheels, self._n_steering = rover.n_wheels, rover.n_steering
        self._beta = np.zeros(rover.n_wheels)
        self._last_delta = np.zeros(rover.n_steering)

    def _on_change(self, changed: dict[str, Any]) -> None:
        new = {**self._p, **changed}
        limits = limits_from(new)                      # raises before anything changes
        self._p, self._limits = new, limits
        self._subscribe_beta(bool(new["compensate_slip_angle"]))

    def _subscribe_beta(self, on: bool) -> None:
        if on and self._beta_sub is None:
            self._beta_sub = self.create_subscription(Float64MultiArray, topics.SLIP_ANGLE,
                                                      self._on_beta, 10, raw=True)
        elif not on and self._beta_sub is not None:
            self.destroy_subscription(self._beta_sub)
            self._beta_sub = None
            self._beta = np.zeros(self._n_wheels)

    # ----------------------------------------------------------------- inputs
    def _on_cmd(self, msg: Twist | bytes) -> None:
        try:
            self._nominal = twist_values(msg, self._limits)
        except DomainError as exc:
            self._log.warn("cmd_vel", f"/cmd_vel dropped: {exc}")
            return
        self._nominal_rx.mark()

    def _on_odom(self, msg: bytes) -> None:
        try:
            sample = odom_sample(msg, self._limits)
            check_stamp("odometry", sample.stamp, ros_seconds(self), self._limits)
        except DomainError as exc:
            self._log.warn("odom", f"odometry dropped: {exc}")
            return
        if self._odom and sample.stamp_ns < self._odom[-1].stamp_ns:
            self._odom.clear()                    # the source restarted
        self._odom.append(sample)
        pending = self._pending
        if pending is not None and pending[0] <= sample.stamp_ns:
            self._pending = None
            self._compute(*pending)

    def _on_joints(self, msg: JointState | bytes) -> None:
        try:
            self._joints.update(*joint_arrays(msg, self._joint_reader))
        except DomainError as exc:
            self._log.warn("joints", f"joint state dropped: {exc}")

    def _on_beta(self, msg: Float64MultiArray | bytes) -> None:
        try:
            beta = vector(msg, self._n_wheels, "slip angles")
            check_components("slip angles", beta, np.pi, "rad")
        except DomainError as exc:
            self._log.warn("beta", f"slip angles dropped: {exc}")
            return
        self._beta = beta

    def _on_compensated(self, msg: TwistStamped | bytes) -> None:
        try:
            stamp, v_c, yaw_c = decode_twist_stamped(msg, self._limits,
                                                     topics.CMD_VEL_COMPENSATED)
        except DomainError as exc:
            self._log.warn("cmd_vel_compensated", f"{topics.CMD_VEL_COMPENSATED} dropped: "
                           f"{exc}")
            return
        if not self._odom or stamp > self._odom[-1].stamp_ns:
            self._pending = (stamp, v_c, yaw_c)      # its odometry sample is on its way
            return
        self._compute(stamp, v_c, yaw_c)

    # ----------------------------------------------------------------- output
    def _odom_at(self, stamp: int) -> OdomSample | None:
        best = None
        for s in reversed(self._odom):
            if s.stamp_ns <= stamp:
                best = s
                break
        return best

    def _compute(self, stamp: int, v_c: float, yaw_c: float) -> None:
        """Targets for the compensated command stamped ``stamp`` [ns]."""
        targets, why = self._targets(stamp, v_c, yaw_c)
        if targets is None:
            self._log.warn(f"no-targets:{why.split(':')[0]}", f"no wheel targets: {why}")
        self._pub.publish(targets_bytes(targets, stamp, n_wheels=self._n_wheels,
                                        n_steering=self._n_steering))

    def _targets(self, stamp: int, v_c: float, yaw_c: float) -> tuple[TargetSet | None, str]:
        p = self._p
        timeout = float(p["input_timeout"])
        odom = self._odom_at(stamp)
        if odom is None:
            return None, "no odometry sample at or before the command's stamp"
        if (stamp - odom.stamp_ns) * 1e-9 > timeout:
            return None, f"odometry stale: {(stamp - odom.stamp_ns) * 1e-9:.3f} s old"
        if self._rover is not None:
            return self._chain_targets(self._rover, odom, v_c, yaw_c)
        try:
            rk = rockers_at(self._joints, self._rockers, odom.stamp,
                            float(p["sync_tolerance"]), self._limits)
        except RockerStateError as exc:
            mismatch = joint_mismatch(self._rockers, self._joints.names)
            return None, (f"joint states do not fit the rover: {mismatch}" if mismatch
                          else str(exc))
        except DomainError as exc:
            return None, f"implausible joint state: {exc}"
        if rk.missing_rates:
            self._log.info("rocker-rates", "rocker rates unavailable "
                           f"({', '.join(rk.missing_rates)}): using 0")
        q, rates = rk.angles, rk.rates
        v_d, yaw_d = (self._nominal if not self._nominal_rx.stale(timeout) else (0.0, 0.0))
        try:
            normals = contact_normals(self._geom, odom.R, q)
        except DomainError as exc:            # KinematicsError: e.g. the rover on its side
            return None, f"kinematics: {exc}"
        kw: dict[str, Any] = dict(
            w_body=odom.w_body, q_dot=rates, normals=normals,
            beta=self._beta if p["compensate_slip_angle"] else None,
            delta_fallback=self._last_delta, steering_limit=p["steering_limit"])
        return self._pair(lambda v, yaw: command_targets(self._geom, odom.R, q, v, yaw, **kw),
                          (v_d, yaw_d), (v_c, yaw_c))

    def _pair(self, command: Callable[[float, float], Any], nominal_cmd: tuple[float, float],
              compensated_cmd: tuple[float, float]) -> tuple[TargetSet | None, str]:
        """The targets of ``command(v, yaw_rate)`` for v_d and for v_c (Eq. 18 output
        with ``v`` [m/s] and ``delta`` [rad] rows)."""
        try:
            nominal = command(*nominal_cmd)
            compensated = command(*compensated_cmd)
        except DomainError as exc:            # KinematicsError: e.g. the rover on its side
            return None, f"kinematics: {exc}"
        self._last_delta = compensated.delta
        return TargetSet(v_nominal=nominal.v, v_compensated=compensated.v,
                         delta_nominal=nominal.delta, delta_compensated=compensated.delta,
                         v_d=float(nominal_cmd[0])), ""


    def _chain_targets(self, rover: DrivenRover, odom: OdomSample, v_c: float,
                       yaw_c: float) -> tuple[TargetSet | None, str]:
        """:meth:`_targets` for a rover file's rover (any chain)."""
        p = self._p
        mismatch = joint_mismatch(rover.required_joints, self._joints.names,
                                  rover.other_joints)
        if mismatch:
            return None, f"joint states do not fit rover {rover.name}: {mismatch}"
        tol = float(p["sync_tolerance"])
        pos = self._joints.pick(rover.chain_joints, "position", at=odom.stamp, tolerance=tol)
        if not pos.complete:
            return None, (f"joint angles unavailable: "
                          f"{', '.join(pos.unavailable(rover.chain_joints))} (no finite "
                          f"position within {tol:g} s of the odometry stamp "
                          f"{odom.stamp:.3f} s)")
        try:
            check_components("joint angles", pos.values, self._limits.max_joint_angle, "rad")
        except DomainError as exc:
            return None, f"implausible joint state: {exc}"
        # rates where the driver sends them; a missing or implausible one counts as 0 (a
        # steering joint snapping to a new angle moves faster than any suspension)
        rates = self._joints.pick(rover.chain_joints, "velocity", at=odom.stamp,
                                  tolerance=tol).values
        q, q_dot = rover.joint_vectors(pos.values, rates, self._limits.max_joint_rate)
        v_d, yaw_d = (self._nominal if not self._nominal_rx.stale(float(p["input_timeout"]))
                      else (0.0, 0.0))
        limit = np.minimum(float(p["steering_limit"]), rover.steering_limits)
        kw: dict[str, Any] = dict(
            w_body=odom.w_body, q_dot=q_dot,
            beta=self._beta if p["compensate_slip_angle"] else None,
            delta_fallback=self._last_delta, steering_limit=limit)
        k = rover.yaw_gain                        # a skid-steer's effective track
        return self._pair(lambda v, yaw: rover.kinematics.command(odom.R, q, v, k * yaw, **kw),
                          (v_d, yaw_d), (v_c, yaw_c))


def main(args: list[str] | None = None) -> int:
    """``ros2 run slipctl inverse_kinematics``."""
    return run_nodes([InverseKinematicsNode], args)
