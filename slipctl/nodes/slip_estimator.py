"""``slip_estimator``: per-wheel slip ratio and slip angle from odometry and encoders.

Subscribes ``/odom``, the body motion, as ``motion_type`` says: nav_msgs/Odometry
(attitude and twist; the default), geometry_msgs/PoseStamped (motion capture,
differentiated by :class:`slipctl.core.inputs.pose_rate.PoseDifferentiator` and
stamped at its window's mean time) or geometry_msgs/TwistStamped (visual odometry,
body frame, the rover taken level); see :mod:`slipctl.ros.motion` and docs/bags.md.  And
``/joint_states`` (wheel encoders, steering and rocker angles, merged by joint name
with per-joint stamps: a driver may split them over several messages).  Once per
odometry sample it takes the joint samples nearest that stamp (within
``sync_tolerance``; odometry may be stamped tens of milliseconds behind the
encoders) and runs :class:`slipctl.core.control.slip_estimation.ChainSlipEstimator`
over the rover's joint table (El-Dorado II by default, :mod:`slipctl.ros.rover_source`),
publishing
``~/slip`` and ``~/slip_angle`` (std_msgs/Float64MultiArray, wheel-joint order).
Pairing by stamp, never by arrival, makes the estimate independent of the order in
which the streams arrive (live or replayed from a bag).  Fail-safe rules:
docs/safety.md.  The pairing and the joint picks are
:class:`slipctl.core.inputs.chain_joints.OdometryWait` and
:class:`~slipctl.core.inputs.chain_joints.ChainJointReader`, the intake of the motion
:class:`slipctl.core.inputs.odometry.OdometryIntake`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from slipctl.core.control.slip_estimation import (
    ChainSlipEstimator,
    SlipEstimate,
    SlipEstimatorParams,
)
from slipctl.core.errors import DomainError, Problem
from slipctl.core.inputs.chain_joints import ChainJointReader, ChainState, OdometryWait
from slipctl.core.inputs.joints import JointHistory
from slipctl.core.inputs.odometry import OdometryIntake, OdomSample
from slipctl.core.inputs.plausibility import check_stamp
from slipctl.core.inputs.pose_rate import PoseDifferentiator, PoseRateParams
from slipctl.core.inputs.timing import SampleClock, StepKind
from slipctl.core.inputs.wheel_speed import UNITS, WheelSpeedScale
from slipctl.core.rover.driven import DrivenRover
from slipctl.ros import topics
from slipctl.ros.cdr import JointStateReader
from slipctl.ros.convert import float_array_bytes, joint_arrays, odometry
from slipctl.ros.entry import run_nodes
from slipctl.ros.logs import ProblemLog, ros_seconds
from slipctl.ros.motion import MOTION_TYPES, motion_sample, pose_values, twist_sample
from slipctl.ros.paramspec import ParamSpec, declare_parameters
from slipctl.ros.rover_params import limit_specs, limits_from
from slipctl.ros.rover_source import DescriptionWatch, driven_rover_param
from slipctl.ros.timeouts import joint_history_spec, restart_gap_spec, sync_tolerance_spec
from slipctl.ros.warmup import ready_kernels

LIMITS = ("max_body_speed", "max_body_rate", "max_position", "max_wheel_speed",
          "max_joint_angle", "max_joint_rate", "max_stamp_lead")
#: Odometry samples waiting for their joint samples, at most.
MAX_PENDING = 64


def param_specs() -> list[ParamSpec]:
    """The node's parameters (defaults from SlipEstimatorParams)."""
    return [
        ParamSpec("rover", "", "rover file (docs/rovers.md) or the name of a shipped one "
                  "(config/rovers/): its wheels, steering and suspension joints, joint "
                  "chains (the general Eq. 14-17) and shearing radius; empty: El-Dorado II "
                  "(config/rovers/eldorado2.yaml) until the driver's /robot_description "
                  "describes another rover", read_only=True),
        ParamSpec.from_field(SlipEstimatorParams, "tau", "filter_time_constant"),
        ParamSpec.from_field(SlipEstimatorParams, "v_min", "min_speed"),
        sync_tolerance_spec(),
        ParamSpec("motion_type", "odometry",
                  "message on the motion topic (/odom): odometry (nav_msgs/Odometry), pose "
                  "(geometry_msgs/PoseStamped, motion capture: differentiated over "
                  "pose_window) or twist (geometry_msgs/TwistStamped in the body frame, "
                  "visual odometry; the rover is taken level)", choices=MOTION_TYPES,
                  read_only=True),
        ParamSpec.from_field(PoseRateParams, "window", "pose_window", read_only=True),
        ParamSpec("wheel_speed_unit", "rad/s",
                  "unit of the wheel joints' velocity (and position): rad/s, motor rpm or "
                  "encoder ticks (see gear_ratio, ticks_per_rev), as the bag tools' "
                  "--wheel-speed-unit", choices=UNITS, read_only=True),
        ParamSpec("gear_ratio", 1.0, "motor revolutions per wheel revolution (1: the values "
                  "are the wheel's own)", lo=1e-6, hi=1e6, read_only=True),
        ParamSpec("ticks_per_rev", 1024.0, "encoder ticks per motor revolution (with "
                  "wheel_speed_unit ticks)", lo=1e-6, hi=1e9, read_only=True),
        ParamSpec("rate_window", 0.1, "wheel speeds of joints that send no velocity (empty "
                  "or NaN) are the slope of their positions over +- half this [s]",
                  lo=0.001, hi=2.0),
        restart_gap_spec("the slip filter (between odometry stamps)"),
        joint_history_spec(),
        *limit_specs(*LIMITS),
    ]


class SlipEstimatorNode(Node):
    """Thin shell over :class:`ChainSlipEstimator`."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("slip_estimator", **kwargs)
        self._p = declare_parameters(self, param_specs(), on_change=self._on_change)
        p = self._p
        self._limits = limits_from(p)
        self._use_model(driven_rover_param("slip_estimator", str(p["rover"])))
        self._estimator = self._make_estimator()
        self._speed_factor = WheelSpeedScale(str(p["wheel_speed_unit"]),
                                             float(p["gear_ratio"]),
                                             float(p["ticks_per_rev"])).factor
        self._stamps = SampleClock(float(p["restart_gap"]))
        self._log = ProblemLog(self)
        self._intakes = {"odometry": OdometryIntake(odometry, self._limits),
                         "twist": OdometryIntake(lambda m: twist_sample(m, self._limits),
                                                 self._limits, what="twist", key="twist")}
        ready_kernels(self)                 # not at the first message
        self._joints = JointHistory(horizon=float(p["joint_history"]))
        self._pending = OdometryWait(MAX_PENDING)
        self._pub_slip = self.create_publisher(Float64MultiArray, "~/slip", 10)
        self._pub_beta = self.create_publisher(Float64MultiArray, "~/slip_angle", 10)
        # deep queues: a burst from the driver (or a bag replay) must not be dropped
        self._motion_type = str(p["motion_type"])
        self._poses = PoseDifferentiator(PoseRateParams(window=float(p["pose_window"])))
        if self._motion_type == "pose":
            self.create_subscription(PoseStamped, topics.ODOM, self._on_pose, 200, raw=True)
        elif self._motion_type == "twist":
            self.create_subscription(TwistStamped, topics.ODOM, self._on_twist, 100,
                                     raw=True)
        else:
            self.create_subscription(Odometry, topics.ODOM, self._on_odom, 100, raw=True)
        self._joint_reader = JointStateReader()
        self.create_subscription(JointState, topics.JOINT_STATES, self._on_joints, 100,
                                 raw=True)
        if not p["rover"]:
            self._description = DescriptionWatch(self, self._on_description,
                                                 lambda: self._driven)

    def _use_model(self, rover: DrivenRover) -> None:
        """Estimate for ``rover`` (any chain, the general Eq. 14-17) from now on."""
        self._driven, self._kin, self._r_s = rover, rover.kinematics, rover.r_s
        # every moving joint of the chains but the wheels' spin: steering, suspension
        self._chain = ChainJointReader.of(rover, float(self._p["sync_tolerance"]),
                                          self._limits)

    def _on_description(self, rover: DrivenRover) -> None:
        self._use_model(rover)
        self._estimator = self._make_estimator()
        self._joints.clear()
        self._pending.clear()

    def _make_estimator(self, p: dict[str, Any] | None = None) -> ChainSlipEstimator:
        p = self._p if p is None else p
        params = SlipEstimatorParams(r_s=self._r_s, tau=float(p["filter_time_constant"]),
                                     v_min=float(p["min_speed"]))
        return ChainSlipEstimator(self._kin, params)

    def _on_change(self, changed: dict[str, Any]) -> None:
        new = {**self._p, **changed}
        estimator = self._make_estimator(new)       # raises before anything changes
        limits = limits_from(new)
        self._p, self._estimator, self._limits = new, estimator, limits
        for intake in self._intakes.values():
            intake.limits = limits
        self._chain = ChainJointReader.of(self._driven, float(new["sync_tolerance"]), limits)
        self._stamps = SampleClock(float(new["restart_gap"]))

    def _on_odom(self, msg: bytes) -> None:
        self._take(self._intakes["odometry"], msg)

    def _on_twist(self, msg: bytes) -> None:
        self._take(self._intakes["twist"], msg)

    def _take(self, intake: OdometryIntake, msg: bytes) -> None:
        """A motion message converted, checked, queued for its joint samples."""
        got = intake.take(msg, ros_seconds(self))
        if got.sample is None:
            self._log.report(got.problem)
            return
        self._pending.add(got.sample)
        self._estimate()

    def _on_pose(self, msg: bytes) -> None:
        """Motion capture: the differentiated pose, stamped at its window's mean time."""
        try:
            ns, pos, quat = pose_values(msg, self._limits)
            check_stamp("pose", ns * 1e-9, ros_seconds(self), self._limits)
            motion, what = self._poses.update(ns * 1e-9, pos, quat)   # type: ignore[arg-type]
            if motion is None:
                if what in ("outlier", "jump", "dropped late", "gap"):
                    self._log.warn(f"pose-{what}", f"pose at {ns * 1e-9:.6f} s: {what} "
                                   f"(so far: {self._pose_counts()})")
                return
            sample = motion_sample(motion, self._limits)
        except DomainError as exc:
            self._log.warn("pose", f"pose dropped: {exc}")
            return
        self._pending.add(sample)
        self._estimate()

    def _pose_counts(self) -> str:
        return ", ".join(f"{k} {v}" for k, v in self._poses.counts.items() if v)

    def _on_joints(self, msg: JointState | bytes) -> None:
        try:
            self._joints.update(*joint_arrays(msg, self._joint_reader))
        except DomainError as exc:
            self._log.warn("joints", f"joint state dropped: {exc}")
            return
        self._estimate()

    def _estimate(self) -> None:
        """Estimate for every pending odometry sample whose joint samples are all in."""
        rover, chain = self._driven, self._chain
        for got in self._pending.ready(self._joints, chain.required, rover.name,
                                       rover.other_joints, chain.tolerance):
            if isinstance(got, Problem):
                self._log.report(Problem(got.key, f"no slip estimate: {got.text}", got.level))
            else:
                self._estimate_one(got)

    def _update_and_publish(self, update: Callable[..., SlipEstimate], **kw: Any) -> None:
        """Fold one measurement in (``update(**kw)``) and publish the new estimate."""
        try:
            est = update(**kw)
        except DomainError as exc:     # KinematicsError: e.g. the rover on its side
            self._log.warn("kinematics", f"no slip estimate: {exc}")
            return
        if est.updated:
            self._pub_slip.publish(float_array_bytes(est.slip))
            self._pub_beta.publish(float_array_bytes(est.slip_angle))

    def _estimate_one(self, odom: OdomSample) -> None:
        """The estimate at odometry sample ``odom``, its joint samples all in."""
        chain = self._chain
        speeds = chain.wheel_speeds(self._joints, odom.stamp, float(self._p["rate_window"]),
                                    self._speed_factor)
        state = chain.state(self._joints, odom.stamp) if isinstance(speeds, tuple) else speeds
        if not isinstance(state, ChainState):
            self._log.report(Problem(state.key, f"no slip estimate: {state.text}",
                                     state.level))
            return
        step = self._stamps.advance(odom.stamp)
        if step.kind is StepKind.REPEAT:
            return
        if step.kind in (StepKind.BACK, StepKind.GAP):
            self._log.warn(f"restart-{step.kind.value}", "odometry stamp "
                           + ("went back" if step.kind is StepKind.BACK else "paused")
                           + f" (now {odom.stamp:.6f} s): slip filter restarted")
        if step.restart:
            self._estimator.reset()
        self._update_and_publish(self._estimator.update, R=odom.R, v_body=odom.v_body,
                                 omega_body=odom.w_body, q=state.q, omega_wheels=speeds,
                                 dt=step.dt, q_dot=state.q_dot)


def main(args: list[str] | None = None) -> int:
    """``ros2 run slipctl slip_estimator``."""
    return run_nodes([SlipEstimatorNode], args)
