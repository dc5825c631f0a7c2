"""``soil_estimator``: the soil identified while driving, and each wheel's traction reserve.

Subscribes ``/odom`` and ``/joint_states`` (wheel encoders; efforts: wheel torques [N*m],
or motor currents [A] with ``effort_unit`` A, times ``torque_constant`` [N*m/A] and
``gear_ratio``, as ``bag soil``) and runs the slip estimator's own
:class:`~slipctl.core.control.slip_tracking.SlipTracker`; at each slip estimate
:class:`slipctl.core.soil.tracking.SoilTracker` holds an instant for
:class:`slipctl.core.soil.live.LiveSoilEstimator` (which also keeps every joint sample:
the chain's rates on rough ground), the ``bag soil`` fit over the last ``window``
seconds and ``window_distance`` metres.  Once a second (steady clock):

* ``~/soil`` (std_msgs/String, JSON): ``status`` ("identified" or "not identifiable
  yet"), ``parameters`` {name: {value, std, identified, unit, reason}} (a value only
  when identified), ``torque_rms_relative``, ``instants``, ``distance_m``;
* ``~/traction_reserve`` (Float64MultiArray, wheel order): each wheel's drawbar-pull
  margin ``1 - F_DP(s)/max F_DP`` [-] on the identified soil (the rover file's until
  then), NaN at standstill;
* ``/diagnostics``: ``soil_estimator: soil`` and ``soil_estimator: traction`` (WARN
  when a wheel's reserve is under ``warn_reserve``).

The fit (about 3 s for 5400 instants) runs in a worker thread, one at a time.  In
``ros2 run slipctl controller`` the node idles unless ``-p soil_estimation:=true``.
docs/soil.md.
"""

from __future__ import annotations

import json
import threading
from dataclasses import replace
from typing import Any

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from slipctl.core.control.slip_tracking import SlipTracker, SlipTracking
from slipctl.core.errors import DomainError, Problem
from slipctl.core.inputs.odometry import OdometryIntake
from slipctl.core.inputs.wheel_speed import WheelSpeedScale
from slipctl.core.rover.driven import DrivenRover
from slipctl.core.soil import live, tracking
from slipctl.core.soil.identify import DriveSamples
from slipctl.core.soil.live import LiveEstimate, LiveSettings
from slipctl.nodes import slip_estimator
from slipctl.ros import topics
from slipctl.ros.cdr import JointStateReader
from slipctl.ros.convert import float_array_bytes, joint_arrays, odometry
from slipctl.ros.diagnostics import DiagnosticsPublisher
from slipctl.ros.entry import run_nodes
from slipctl.ros.logs import ProblemLog, ros_seconds
from slipctl.ros.paramspec import ParamSpec, declare_parameters
from slipctl.ros.rover_params import limits_from
from slipctl.ros.rover_source import load_rover_param, rover_spec

#: The live estimate's parameters (:class:`LiveSettings`' bounded fields).
LIVE_PARAMS = ("window", "window_distance", "min_instants", "warn_reserve", "change_distance",
               "change_misfit")
#: The slip estimator's parameters this node shares (its own slip estimate).
SLIP_PARAMS = ("filter_time_constant", "min_speed", "sync_tolerance", "rate_window",
               "restart_gap", "joint_history", "wheel_speed_unit", "gear_ratio",
               "ticks_per_rev", *slip_estimator.LIMITS)


def param_specs(enabled: bool = True) -> list[ParamSpec]:
    """The node's parameters (``enabled``: the default of ``soil_estimation``)."""
    return [
        ParamSpec("soil_estimation", enabled, "estimate the soil (false: the node idles; "
                  "the controller's default)", read_only=True),
        rover_spec(),
        *(ParamSpec.from_field(LiveSettings, n, read_only=True) for n in LIVE_PARAMS),
        ParamSpec.from_field(tracking.TrackingSettings, "sample_period", read_only=True),
        ParamSpec("effort_unit", "N*m", "unit of the wheel joints' effort: the wheel torque "
                  "(N*m) or the motor current (A: times torque_constant and gear_ratio), as "
                  "bag soil's --effort-unit", choices=live.EFFORT_UNITS, read_only=True),
        ParamSpec("torque_constant", 1.0, "the motors' torque constant [N*m/A] (with "
                  "effort_unit A)", lo=1e-9, hi=1e6, read_only=True),
        *(s for s in slip_estimator.param_specs() if s.name in SLIP_PARAMS),
    ]


class SoilEstimatorNode(Node):
    """Thin shell over :class:`slipctl.core.soil.tracking.SoilTracker`."""

    def __init__(self, enabled: bool = True, **kwargs: Any) -> None:
        super().__init__("soil_estimator", **kwargs)
        self._params = p = declare_parameters(self, param_specs(enabled))
        if not p["soil_estimation"]:
            return
        model = load_rover_param("soil_estimator", str(p["rover"]))
        rover = DrivenRover.from_model(model)
        self._joints = rover.wheel_joints
        limits = limits_from(p)
        gear = float(p["gear_ratio"])
        self._effort_factor = live.effort_factor(str(p["effort_unit"]),
                                            float(p["torque_constant"]), gear)
        speed = WheelSpeedScale(str(p["wheel_speed_unit"]), gear,
                                float(p["ticks_per_rev"])).factor
        self._slips = SlipTracker(rover, SlipTracking(
            tau=float(p["filter_time_constant"]), v_min=float(p["min_speed"]),
            sync_tolerance=float(p["sync_tolerance"]), rate_window=float(p["rate_window"]),
            restart_gap=float(p["restart_gap"]), speed_factor=speed),
            limits, float(p["joint_history"]))
        settings = LiveSettings(**{n: p[n] for n in LIVE_PARAMS})
        settings = replace(settings, fit=replace(
            settings.fit, saturation_torque=live.wheel_torque_limit(model)))
        loads = live.rover_loads(model, live.LIVE_SLIP_CELL)
        self._soil = tracking.SoilTracker(
            live.LiveSoilEstimator(model.wheel, model.soil, loads, self._joints, settings,
                                   model, speed),
            tracking.TrackingSettings(float(p["sample_period"])))
        self._estimate = self._soil.estimator.estimate_of(None)
        self._fit: threading.Thread | None = None
        self._result: LiveEstimate | str | None = None      # the fit's outcome, or why not
        self._log = ProblemLog(self)
        self._intake = OdometryIntake(odometry, limits)
        self._joint_reader = JointStateReader()
        self._pub_soil = self.create_publisher(String, "~/soil", 10)
        self._pub_reserve = self.create_publisher(Float64MultiArray, "~/traction_reserve", 10)
        self._diag = DiagnosticsPublisher(self, hardware_id=model.name)
        self.create_subscription(Odometry, topics.ODOM, self._on_odom, 100, raw=True)
        self.create_subscription(JointState, topics.JOINT_STATES, self._on_joints, 100,
                                 raw=True)
        self.create_timer(1.0, self._on_tick, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _on_odom(self, msg: bytes) -> None:
        got = self._intake.take(msg, ros_seconds(self))
        if got.sample is None:
            self._log.report(got.problem)
            return
        self._take(self._slips.add_odometry(got.sample))

    def _on_joints(self, msg: bytes) -> None:
        try:
            names, pos, vel, effort, stamp = joint_arrays(msg, self._joint_reader)
            self._soil.estimator.add_joints(names, pos, vel, stamp)    # the chain's rates
            self._take(self._slips.add_joints(names, pos, vel, effort, stamp))
        except DomainError as exc:
            self._log.warn("joints", f"joint state dropped: {exc}")

    def _take(self, results: Any) -> None:
        """Each new slip estimate with its odometry and efforts to the soil tracker."""
        for got in results:
            odom = self._slips.last_odometry
            if isinstance(got, Problem) or odom is None:
                continue            # the slip estimator logs these; here they only wait
            effort = self._slips.joints.pick(self._joints, "effort", odom.stamp,
                                             self._slips.settings.sync_tolerance).values
            self._soil.add(odom.stamp, odom.R, odom.v_body, got.slip, got.surface_speed,
                           got.valid, np.asarray(effort) * self._effort_factor, odom.w_body)

    def _on_tick(self) -> None:
        """Once a second: the finished fit in, the next one started, everything out."""
        if self._fit is not None and not self._fit.is_alive():
            got, self._fit = self._result, None
            if isinstance(got, str):
                self._log.warn("fit", f"soil fit failed: {got}")
            elif got is not None:
                self._estimate = got
        self._estimate = self._soil.after_change(self._estimate)
        if self._fit is None:       # a daemon: a fit under way never holds up a stop
            self._fit = threading.Thread(target=self._run_fit, name="soil_fit", daemon=True,
                                         args=(self._soil.estimator.window_samples(),))
            self._fit.start()
        e, board = self._estimate, self._diag.board
        record = tracking.estimate_record(e, self._soil.distance)
        self._pub_soil.publish(String(data=json.dumps(record)))
        board.set("soil", *tracking.soil_status(e), status=e.status, instants=e.instants,
                  distance_m=self._soil.distance, unsteady=self._soil.unsteady)
        reserve = self._soil.reserve(e.soil)
        self._pub_reserve.publish(float_array_bytes(reserve))
        level, text = tracking.traction_status(self._joints, reserve,
                                      self._soil.estimator.settings.warn_reserve, e.identified)
        board.set("traction", level, text,
                  **{j: float(r) for j, r in zip(self._joints, reserve, strict=True)})

    def _run_fit(self, drive: DriveSamples | None) -> None:
        """The worker: the fit of ``drive`` (a copy of the window) into ``_result``."""
        try:
            self._result = self._soil.estimator.estimate_of(drive)
        except (DomainError, ValueError, ArithmeticError) as exc:
            self._result = str(exc)


class OptionalSoilEstimator(SoilEstimatorNode):
    """The controller's soil estimator: idle unless ``-p soil_estimation:=true``."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(enabled=False, **kwargs)


def main(args: list[str] | None = None) -> int:
    """``ros2 run slipctl soil_estimator``."""
    return run_nodes([SoilEstimatorNode], args)
