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
encoders) and runs :class:`slipctl.core.control.slip_estimation.SlipEstimator`, publishing
``~/slip`` and ``~/slip_angle`` (std_msgs/Float64MultiArray, wheel-joint order).
Pairing by stamp, never by arrival, makes the estimate independent of the order in
which the streams arrive (live or replayed from a bag).  Fail-safe rules:
docs/safety.md.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from slipctl.core.control.slip_estimation import (
    ChainSlipEstimator,
    SlipEstimate,
    SlipEstimator,
    SlipEstimatorParams,
)
from slipctl.core.errors import DomainError
from slipctl.core.inputs.joints import JointHistory, JointPick, joint_mismatch
from slipctl.core.inputs.plausibility import check_components, check_stamp
from slipctl.core.inputs.pose_rate import PoseDifferentiator, PoseRateParams
from slipctl.core.inputs.rockers import RockerStateError, rockers_at
from slipctl.core.inputs.timing import SampleClock, StepKind
from slipctl.core.kinematics.general import ChainKinematics
from slipctl.core.offline.wheel_slip import UNITS, WheelSpeedScale
from slipctl.core.rover.driven import DrivenRover
from slipctl.core.rover.preset import load_rover
from slipctl.ros import topics
from slipctl.ros.cdr import JointStateReader
from slipctl.ros.convert import OdomSample, float_array_bytes, joint_arrays, odom_sample
from slipctl.ros.entry import run_nodes
from slipctl.ros.logs import ProblemLog, ros_seconds
from slipctl.ros.motion import MOTION_TYPES, motion_sample, pose_values, twist_sample
from slipctl.ros.paramspec import ParamSpec, declare_parameters
from slipctl.ros.rover_params import (
    geometry_from,
    geometry_specs,
    joint_specs,
    limit_specs,
    limits_from,
    shearing_radius_spec,
)
from slipctl.ros.rover_source import (
    DescriptionWatch,
    load_rover_param,
)
from slipctl.ros.timeouts import input_timeout_spec, sync_tolerance_spec
from slipctl.ros.warmup import ready_kernels

LIMITS = ("max_body_speed", "max_body_rate", "max_position", "max_wheel_speed",
          "max_joint_angle", "max_joint_rate", "max_stamp_lead")
#: Odometry samples waiting for their joint samples, at most.
MAX_PENDING = 64


def param_specs() -> list[ParamSpec]:
    """The node's parameters (defaults from the rover preset and SlipEstimatorParams)."""
    rover = load_rover()
    return [
        ParamSpec("rover", "", "rover file (docs/rovers.md) or the name of a shipped one "
                  "(config/rovers/): its wheels, steering and suspension joints, joint "
                  "chains (the general Eq. 14-17) and shearing radius replace wheel_joints, "
                  "steering_joints, rocker_joints, the El-Dorado II geometry and "
                  "shearing_radius; empty: El-Dorado II", read_only=True),
        *joint_specs(rover, "wheel_joints", "steering_joints", "rocker_joints"),
        *geometry_specs(rover),
        shearing_radius_spec(rover),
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
        input_timeout_spec(what="odometry (a longer pause restarts the filter)"),
        *limit_specs(*LIMITS),
    ]


class SlipEstimatorNode(Node):
    """Thin shell over :class:`SlipEstimator`."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("slip_estimator", **kwargs)
        self._p = declare_parameters(self, param_specs(), on_change=self._on_change)
        p = self._p
        self._wheels = tuple(p["wheel_joints"])
        self._steer = tuple(p["steering_joints"])
        self._rockers = tuple(p["rocker_joints"])
        self._required = self._wheels + self._steer + self._rockers
        self._geom = geometry_from(p)
        self._limits = limits_from(p)
        self._kin: ChainKinematics | None = None
        self._r_s = float(p["shearing_radius"])
        self._driven: DrivenRover | None = None
        if p["rover"]:
            self._use_rover(str(p["rover"]))
        self._estimator = self._make_estimator()
        self._speed_factor = WheelSpeedScale(str(p["wheel_speed_unit"]),
                                             float(p["gear_ratio"]),
                                             float(p["ticks_per_rev"])).factor
        self._stamps = SampleClock(float(p["input_timeout"]))
        self._log = ProblemLog(self)
        ready_kernels(self)                 # not at the first message
        self._joints = JointHistory(horizon=max(0.5, 4.0 * float(p["input_timeout"])))
        self._pending: deque[OdomSample] = deque(maxlen=MAX_PENDING)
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
                                                 preset=(self._wheels, self._steer))

    def _use_rover(self, spec: str) -> None:
        """Any rover: its joint table, wheels and chain joints from the rover file."""
        self._use_model(DrivenRover.from_model(load_rover_param("slip_estimator", spec)))

    def _use_model(self, rover: DrivenRover) -> None:
        """Estimate for ``rover`` (any chain, the general Eq. 14-17) from now on."""
        self._driven = rover
        self._kin = rover.kinematics
        self._wheels = rover.wheel_joints
        self._steer = rover.steering_joints
        self._rockers = ()
        # every moving joint of the chains but the wheels' spin: steering, suspension
        self._chain_index = list(rover.chain_index)
        self._chain_joints = rover.chain_joints
        self._required = rover.required_joints
        self._r_s = rover.r_s

    def _on_description(self, rover: DrivenRover) -> None:
        self._use_model(rover)
        self._estimator = self._make_estimator()
        self._joints.clear()
        self._pending.clear()

    def _make_estimator(self, p: dict[str, Any] | None = None
                        ) -> SlipEstimator | ChainSlipEstimator:
        p = self._p if p is None else p
        r_s = float(p["shearing_radius"]) if self._kin is None else self._r_s
        params = SlipEstimatorParams(r_s=r_s, tau=float(p["filter_time_constant"]),
                                     v_min=float(p["min_speed"]))
        if self._kin is not None:
            return ChainSlipEstimator(self._kin, params)
        return SlipEstimator(self._geom, params)

    def _on_change(self, changed: dict[str, Any]) -> None:
        new = {**self._p, **changed}
        estimator = self._make_estimator(new)       # raises before anything changes
        limits = limits_from(new)
        self._p, self._estimator, self._limits = new, estimator, limits
        self._stamps = SampleClock(float(new["input_timeout"]))

    def _on_odom(self, msg: bytes) -> None:
        self._take("odometry", "odom", odom_sample, msg)

    def _on_twist(self, msg: bytes) -> None:
        self._take("twist", "twist", twist_sample, msg)

    def _take(self, what: str, kind: str, convert: Callable[[bytes, Any], OdomSample],
              msg: bytes) -> None:
        """A motion message converted, checked, queued for its joint samples."""
        try:
            sample = convert(msg, self._limits)
            check_stamp(what, sample.stamp, ros_seconds(self), self._limits)
        except DomainError as exc:
            self._log.warn(kind, f"{what} dropped: {exc}")
            return
        self._pending.append(sample)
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
        self._pending.append(sample)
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
        newest = self._joints.newest(self._required)
        while self._pending:
            odom = self._pending[0]
            if newest is None or newest < odom.stamp:
                # the joint samples at or after this stamp are still to come, unless the
                # odometry is already far ahead of the encoders
                latest = self._pending[-1].stamp
                if latest - odom.stamp <= self._joints.horizon:
                    return
                mismatch = joint_mismatch(self._required, self._joints.names,
                                          self._driven.other_joints if self._driven else ())
                if mismatch:
                    rover = self._driven.name if self._driven else "the preset rover"
                    self._log.error("mismatch", "no slip estimate: the joint states do "
                                    f"not fit {rover}: {mismatch}")
                else:
                    self._log.warn("no-joints", "no slip estimate: no joint states for "
                                   f"{', '.join(self._missing(odom.stamp)) or 'some joints'}"
                                   f" near odometry stamp {odom.stamp:.3f} s")
                self._pending.popleft()
                continue
            self._pending.popleft()
            self._estimate_one(odom)

    def _missing(self, stamp: float) -> list[str]:
        tol = float(self._p["sync_tolerance"])
        return list(self._joints.pick(self._required, "position", at=stamp,
                                      tolerance=tol).missing)

    def _wheel_speeds(self, at: float, tol: float) -> JointPick:
        """The wheels' encoder speeds at ``at`` [s] (differentiated positions where the
        driver sends no velocity), in the driver's unit."""
        j = self._joints
        omega = j.pick(self._wheels, "velocity", at=at, tolerance=tol)
        if not omega.complete:          # position-only encoders: differentiate
            rate = j.slope(self._wheels, at, 0.5 * float(self._p["rate_window"]))
            omega = JointPick(tuple(v if math.isfinite(v) else r for v, r in
                                    zip(omega.values, rate.values, strict=True)),
                              omega.stamps, ())
        return omega

    def _complete(self, picks: tuple[tuple[str, JointPick, tuple[str, ...]], ...],
                  tol: float, stamp: float) -> bool:
        """Whether every pick (what, values, names) is complete; logs the first that
        is not."""
        for what, pick, names in picks:
            if not pick.complete:
                self._log.warn(f"missing-{what}", f"no slip estimate: {what} of "
                               f"{', '.join(pick.unavailable(names))} unavailable within "
                               f"{tol:g} s of odometry stamp {stamp:.3f} s")
                return False
        return True

    def _estimate_chain(self, odom: OdomSample) -> None:
        """:meth:`_estimate_one` for a rover file's rover (any chain)."""
        assert self._kin is not None
        tol = float(self._p["sync_tolerance"])
        omega = self._wheel_speeds(odom.stamp, tol)
        pos = self._joints.pick(self._chain_joints, "position", at=odom.stamp,
                                tolerance=tol)
        if not self._complete((("wheel speeds", omega, self._wheels),
                               ("joint angles", pos, self._chain_joints)), tol, odom.stamp):
            return
        # joint rates where the driver sends them (empty or NaN count as 0)
        rates = self._joints.pick(self._chain_joints, "velocity", at=odom.stamp,
                                  tolerance=tol).values
        lim = self._limits
        try:
            wheel_speeds = tuple(self._speed_factor * v for v in omega.values)
            check_components("wheel speeds", wheel_speeds, lim.max_wheel_speed, "rad/s")
            check_components("joint angles", pos.values, lim.max_joint_angle, "rad")
        except DomainError as exc:
            self._log.warn("implausible-joints", f"no slip estimate: {exc}")
            return
        n = self._kin.table.n_joints
        q, q_dot = np.zeros(n), np.zeros(n)
        q[self._chain_index] = pos.values
        q_dot[self._chain_index] = [v if math.isfinite(v) and abs(v) <= lim.max_joint_rate
                                    else 0.0 for v in rates]
        step = self._stamps.advance(odom.stamp)
        if step.kind is StepKind.REPEAT:
            return
        if step.restart:
            self._estimator.reset()
        estimator = self._estimator
        assert isinstance(estimator, ChainSlipEstimator)
        self._update_and_publish(estimator.update, R=odom.R, v_body=odom.v_body,
                                 omega_body=odom.w_body, q=q, omega_wheels=wheel_speeds,
                                 dt=step.dt, q_dot=q_dot)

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
        if self._kin is not None:
            self._estimate_chain(odom)
            return
        tol = float(self._p["sync_tolerance"])
        j = self._joints
        omega = self._wheel_speeds(odom.stamp, tol)
        delta = j.pick(self._steer, "position", at=odom.stamp, tolerance=tol)
        if not self._complete((("wheel speeds", omega, self._wheels),
                               ("steering angles", delta, self._steer)), tol, odom.stamp):
            return
        lim = self._limits
        try:
            wheel_speeds = tuple(self._speed_factor * v for v in omega.values)
            check_components("wheel speeds", wheel_speeds, lim.max_wheel_speed, "rad/s")
            check_components("steering angles", delta.values, lim.max_joint_angle, "rad")
            rk = rockers_at(j, self._rockers, odom.stamp, tol, lim)
        except RockerStateError as exc:
            self._log.warn("missing-rocker angles", f"no slip estimate: {exc}")
            return
        except DomainError as exc:
            self._log.warn("implausible-joints", f"no slip estimate: {exc}")
            return
        rates = rk.rates
        step = self._stamps.advance(odom.stamp)
        if step.kind is StepKind.REPEAT:
            return
        if step.kind in (StepKind.BACK, StepKind.GAP):
            self._log.warn(f"restart-{step.kind.value}", "odometry stamp "
                           + ("went back" if step.kind is StepKind.BACK else "paused")
                           + f" (now {odom.stamp:.6f} s): slip filter restarted")
        if step.restart:
            self._estimator.reset()
        estimator = self._estimator
        assert isinstance(estimator, SlipEstimator)
        self._update_and_publish(estimator.update, R=odom.R, v_body=odom.v_body,
                                 omega_body=odom.w_body, q=rk.angles, delta=delta.values,
                                 omega_wheels=wheel_speeds, dt=step.dt, q_dot=rates)


def main(args: list[str] | None = None) -> int:
    """``ros2 run slipctl slip_estimator``."""
    return run_nodes([SlipEstimatorNode], args)
