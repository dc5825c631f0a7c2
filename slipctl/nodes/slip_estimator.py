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
``~/slip`` and ``~/slip_angle`` (std_msgs/Float64MultiArray, wheel-joint order; the
mux's input) and ``~/slip_trusted``: the slip where ``bag slip``'s rules keep it, NaN
where they exclude it (standstill, turning in place, motion gaps, the clock offset
``clock_offset`` not known yet; the verdict on /diagnostics as "slip trust").
Pairing by stamp, never by arrival, makes the estimate independent of the order in
which the streams arrive (live or replayed from a bag).  Fail-safe: docs/safety.md.
The pairing, the joint picks, the restarts, the filter, the rules and the offset are
:class:`slipctl.core.control.slip_tracking.SlipTracker`, the intake of the motion
:class:`slipctl.core.inputs.odometry.OdometryIntake` (a pose stream:
:class:`~slipctl.core.inputs.odometry.PoseIntake`).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from slipctl.core.control.slip_estimation import SlipEstimate, SlipEstimatorParams
from slipctl.core.control.slip_tracking import SlipTracker, SlipTracking, trusted
from slipctl.core.errors import DomainError, Problem
from slipctl.core.inputs.wheel_speed import UNITS, WheelSpeedScale
from slipctl.ros import topics
from slipctl.ros.cdr import JointStateReader
from slipctl.ros.convert import float_array_bytes, joint_arrays
from slipctl.ros.entry import run_nodes
from slipctl.ros.logs import ProblemLog, ros_seconds
from slipctl.ros.managed import ManagedNode
from slipctl.ros.motion import motion_intake, motion_specs, subscribe_motion
from slipctl.ros.node_health import Report, estimator_statuses
from slipctl.ros.paramspec import ParamSpec, declare_parameters
from slipctl.ros.rover_params import limit_specs, limits_from
from slipctl.ros.timeouts import (
    clock_offset_specs,
    joint_history_spec,
    restart_gap_spec,
    sync_tolerance_spec,
)
from slipctl.ros.warmup import ready_kernels

LIMITS = ("max_body_speed", "max_body_rate", "max_position", "max_wheel_speed",
          "max_joint_angle", "max_joint_rate", "max_stamp_lead")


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
        *motion_specs(),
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
        ParamSpec("max_estimate_rate", 0.0, "> 0: odometry samples estimated at most this "
                  "often [Hz] of their stamps (the others skipped after the motion intake: "
                  "169 Hz motion capture at 100 Hz: half the estimates, a fifth less CPU); "
                  "0: every sample",
                  lo=0.0, hi=10000.0),
        *clock_offset_specs(),
        joint_history_spec(),
        *limit_specs(*LIMITS),
    ]


class SlipEstimatorNode(ManagedNode):
    """Thin shell over :class:`slipctl.core.control.slip_tracking.SlipTracker` (managed:
    :mod:`slipctl.ros.managed`; deactivated it estimates nothing, the mux stops SLIP_FF)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("slip_estimator", **kwargs)

    def configure(self) -> None:
        self._params = declare_parameters(self, param_specs(), on_change=self._on_change)
        params = self._params
        self._limits = limits_from(params)
        self._speed_factor = WheelSpeedScale(str(params["wheel_speed_unit"]),
                                             float(params["gear_ratio"]),
                                             float(params["ticks_per_rev"])).factor
        self._tracker = SlipTracker(self.rover_in_force(
            str(params["rover"]),
            lambda r: self._tracker.use_rover(r),          # noqa: PLW0108 (made here)
            lambda: self._tracker.rover, lambda: self._tracker.joints),
            self._tracking(params), self._limits, float(params["joint_history"]))
        self._log = ProblemLog(self)
        self._intake = motion_intake(str(params["motion_type"]),
                                     float(params["pose_window"]), self._limits)
        ready_kernels(self)                 # not at the first message
        self._pub_slip = self.create_publisher(Float64MultiArray, "~/slip", 10)
        self._pub_beta = self.create_publisher(Float64MultiArray, "~/slip_angle", 10)
        self._pub_trusted = self.create_publisher(Float64MultiArray, "~/slip_trusted", 10)
        # deep queues: a burst from the driver (or a bag replay) must not be dropped
        subscribe_motion(self, str(params["motion_type"]), self._on_motion)
        self._joint_reader = JointStateReader()
        self.create_sensor_subscription(JointState, topics.JOINT_STATES, self._on_joints, 100)

    def _tracking(self, params: dict[str, Any]) -> SlipTracking:
        """The tracker's settings of the parameters ``params``."""
        return SlipTracking(tau=float(params["filter_time_constant"]),
                            v_min=float(params["min_speed"]),
                            sync_tolerance=float(params["sync_tolerance"]),
                            rate_window=float(params["rate_window"]),
                            restart_gap=float(params["restart_gap"]),
                            speed_factor=self._speed_factor,
                            clock_offset=float(params["clock_offset"]),
                            offset_window=float(params["clock_offset_window"]),
                            max_rate=float(params["max_estimate_rate"]))

    def _on_change(self, changed: dict[str, Any]) -> None:
        new = {**self._params, **changed}
        limits = limits_from(new)
        self._tracker.configure(self._tracking(new), limits)   # raises before any change
        self._params, self._limits = new, limits
        self._intake.limits = limits

    def _on_motion(self, msg: bytes) -> None:
        """A motion message converted, checked, queued for its joint samples."""
        got = self._intake.take(msg, ros_seconds(self))
        if got.sample is None:
            self._log.report(got.problem)
            return
        self._publish(self._tracker.add_odometry(got.sample, got.held))

    def _on_joints(self, msg: JointState | bytes) -> None:
        try:
            results = self._tracker.add_joints(*joint_arrays(msg, self._joint_reader))
        except DomainError as exc:
            self._log.warn("joints", f"joint state dropped: {exc}")
            return
        self._publish(results)

    def health_statuses(self) -> list[Report]:
        """The estimate's trust and the wheels' torque on /diagnostics, once a period."""
        return estimator_statuses(self.health, self._tracker.rover, self._tracker.joints,
                                  topics.SLIP, self._tracker.status)

    def _publish(self, results: Iterable[SlipEstimate | Problem]) -> None:
        """Publish each new estimate, log each reason there is none."""
        for got in results:
            if isinstance(got, Problem):
                self._log.report(got)
            else:
                self._pub_slip.publish(float_array_bytes(got.slip))
                self._pub_beta.publish(float_array_bytes(got.slip_angle))
                self._pub_trusted.publish(float_array_bytes(trusted(got)))


def main(args: list[str] | None = None) -> int:
    """``ros2 run slipctl slip_estimator``."""
    return run_nodes([SlipEstimatorNode], args)
