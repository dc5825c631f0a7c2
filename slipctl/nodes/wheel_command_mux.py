"""``wheel_command_mux``: the command law in force (M1, M2, M3, Eq. 12) to the driver.

Once per ``/inverse_kinematics/wheel_targets`` it applies the law of the method in
force (parameter ``method``, switchable at run time; :func:`slipctl.core.control.modes.command`
picks the wheel speeds and the steering row), the speed, acceleration and steering
limits, and publishes ``/steering_position_controller/commands`` then
``/wheel_velocity_controller/commands``.  Every targets message is answered, with
a stop when the law cannot run (targets not ok, e-stop, stale inputs), and the
answer is tagged with the odometry stamp it belongs to
(:func:`slipctl.ros.convert.encode_command`), so a lockstep driver steps on at once
and never takes another command for its period's answer.

A watchdog on the steady clock stops the wheels (zeros, tagged as watchdog stops,
every ``watchdog_period``) when the targets (or, for SLIP_FF, the slip estimates)
are older than ``input_timeout`` by the rules of :mod:`slipctl.ros.freshness`
(steady clock on a real rover; the simulated clock, and the steady clock once the
simulator is gone, under ``use_sim_time``), when the ROS clock jumps back, or when
the simulated clock falls ``input_timeout`` behind the driver's stamps.  The rate limiter
advances by the targets' stamps and restarts from zero after any stop.
``~/estop`` (std_srvs/SetBool) latches a stop until released, and a ``/cmd_vel`` of
zero (linear.x and angular.z) stops the wheels on its arrival, until a non-zero one
comes: not a control period and a clock later.  Whether to stop is decided by one
rule, :func:`slipctl.core.control.stop.stop_reasons`.  Fail-safe rules: docs/safety.md.

Any rover (docs/rovers.md): with ``rover:=FILE``, or once the driver's
``/robot_description`` names a rover other than the preset's
(:mod:`slipctl.ros.rover_source`), the mux commands that rover's wheels and steered
wheels (their counts, the order of the rover's ``wheel_joints`` and
``steering_joints``), with its r_s, and caps ``omega_max`` and ``steering_limit`` at
the URDF's joint limits.  A rover without steering gets no steering command.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np
from geometry_msgs.msg import Twist
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool

from slipctl.core.control.modes import (
    Mode,
    NonFiniteGuard,
    RateLimiter,
    RateLimits,
    SlipLimits,
    command,
    command_vector,
)
from slipctl.core.control.stop import (
    COMMANDED,
    ClockStepWatch,
    StopInputs,
    asks_standstill,
    stop_reasons,
)
from slipctl.core.errors import DomainError
from slipctl.core.inputs.plausibility import InputLimits
from slipctl.core.inputs.timing import SampleClock
from slipctl.core.rover.driven import DrivenRover
from slipctl.core.rover.preset import load_rover
from slipctl.ros import topics
from slipctl.ros.convert import (
    WATCHDOG,
    command_bytes,
    decode_targets,
    twist_values,
    vector,
)
from slipctl.ros.entry import run_nodes
from slipctl.ros.freshness import ClockLiveliness, Freshness
from slipctl.ros.logs import ProblemLog, ros_seconds
from slipctl.ros.paramspec import ParamSpec, declare_parameters
from slipctl.ros.rover_params import shearing_radius_spec, steering_limit_spec
from slipctl.ros.rover_source import (
    DescriptionWatch,
    load_rover_param,
    rover_spec,
)
from slipctl.ros.timeouts import input_timeout_spec

#: /cmd_vel is read here only for a stop: any finite command up to the largest allowed
#: plausibility bound is looked at (the nodes that steer by it refuse and log the rest).
_ANY_COMMAND = InputLimits(max_body_speed=100.0, max_body_rate=100.0)


def param_specs() -> list[ParamSpec]:
    """The node's parameters (limits from the rover preset)."""
    rover = load_rover()
    return [
        rover_spec(),
        shearing_radius_spec(rover),
        ParamSpec("method", "M3", "command law: M1 equal speeds, M2 equal slip (IK of v_d), "
                  "M3 equal slip + PID (IK of v_c), SLIP_FF Eq. 12 with estimated slips",
                  choices=("M1", "M2", "M3", "SLIP_FF")),
        ParamSpec.from_field(RateLimits, "omega_max", default=rover.omega_max),
        ParamSpec.from_field(RateLimits, "alpha_max", default=rover.alpha_max),
        steering_limit_spec(rover),
        ParamSpec.from_field(SlipLimits, "s_min", "slip_min"),
        ParamSpec.from_field(SlipLimits, "s_max", "slip_max"),
        input_timeout_spec(what="wheel targets (and, for SLIP_FF, slip estimates)"),
        ParamSpec("watchdog_period", 0.05, "how often the watchdog looks [s] (steady "
                  "clock)", lo=0.001, hi=10.0, read_only=True),
    ]


class WheelCommandMuxNode(Node):
    """Thin shell over :mod:`slipctl.core.control.modes`."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("wheel_command_mux", **kwargs)
        self._p = declare_parameters(self, param_specs(), on_change=self._on_change)
        self._mode = Mode.parse(self._p["method"])
        self._slip_limits = SlipLimits(self._p["slip_min"], self._p["slip_max"])
        self._configure(DrivenRover.from_model(load_rover_param(
            "wheel_command_mux", str(self._p["rover"]))) if self._p["rover"] else None)
        self._stamps = SampleClock(float(self._p["input_timeout"]))
        self._log = ProblemLog(self)
        self._held = ProblemLog(self, period=10.0)
        self._sim_time = bool(self.get_parameter("use_sim_time").value)
        live = ClockLiveliness(self, float(self._p["input_timeout"])) if self._sim_time else None
        self._fresh = {k: Freshness(self, self._sim_time, live)
                       for k in ("targets", "slip", "cmd_vel")}
        self._yaw_d = 0.0                          # the latest /cmd_vel yaw rate [rad/s]
        self._targets_stamp = 0.0                  # stamp [s] of the last targets
        self._clock_watch = ClockStepWatch(ros_seconds(self))
        self._estop = False
        self._standstill = False                   # the latest /cmd_vel asks to stand
        self._stopped = True
        self._pub_wheels = self.create_publisher(Float64MultiArray, topics.WHEEL_COMMANDS, 10)
        self._pub_steer = self.create_publisher(Float64MultiArray, topics.STEERING_COMMANDS,
                                                10)
        # refilled per command (publish serializes at once)
        # raw: the arrays are read off the bytes (slipctl.ros.cdr)
        self.create_subscription(Float64MultiArray, topics.WHEEL_TARGETS, self._on_targets,
                                 10, raw=True)
        self.create_subscription(Float64MultiArray, topics.SLIP, self._on_slip, 10, raw=True)
        # a stop is obeyed on arrival, not a control period (and a clock) later
        self.create_subscription(Twist, topics.CMD_VEL, self._on_cmd_vel, 10, raw=True)
        self.create_service(SetBool, "~/estop", self._on_estop)
        self.create_timer(self._p["watchdog_period"], self._watchdog,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        if not self._p["rover"]:
            self._description = DescriptionWatch(self, self._on_description)

    def _configure(self, rover: DrivenRover | None) -> None:
        """Command ``rover`` (None: the preset's four wheels and steered wheels): the
        counts, r_s, the limiter and guard, and every per-wheel state zeroed."""
        self._rover = rover
        self._n, self._s = (4, 4) if rover is None else (rover.n_wheels, rover.n_steering)
        self._r_s = float(self._p["shearing_radius"]) if rover is None else rover.r_s
        self._zeros, self._slip, self._steer = (np.zeros(self._n), np.zeros(self._n),
                                                np.zeros(self._s))
        self._limiter = RateLimiter(self._limits(), self._n)
        self._guard = NonFiniteGuard(self._n, fallback="zero")

    def _on_description(self, rover: DrivenRover) -> None:
        self._configure(rover)
        self._stop(f"rover from /robot_description: {rover.name}", WATCHDOG, commanded=True)

    # ----------------------------------------------------------------- parameters
    def _limits(self, p: dict[str, Any] | None = None) -> RateLimits:
        p = self._p if p is None else p
        cap = self._rover.omega_max if self._rover is not None else float("inf")
        return RateLimits(omega_max=min(float(p["omega_max"]), cap),
                          alpha_max=p["alpha_max"])

    def _steering_limit(self) -> float | np.ndarray:
        limit = float(self._p["steering_limit"])
        if self._rover is None:
            return limit
        return np.minimum(limit, np.asarray(self._rover.steering_limits, dtype=float))

    def _on_change(self, changed: dict[str, Any]) -> None:
        new = {**self._p, **changed}
        mode = Mode.parse(new["method"])                 # raise before changing anything
        limiter = None
        if {"omega_max", "alpha_max"} & changed.keys():
            limiter = RateLimiter(self._limits(new), self._n)
            limiter.reset(self._limiter.output)
        slip_limits = SlipLimits(new["slip_min"], new["slip_max"])
        self._p, self._slip_limits = new, slip_limits
        self._stamps.max_gap = float(new["input_timeout"])
        if limiter is not None:
            self._limiter = limiter
        if mode is not self._mode:
            self._mode = mode
            self.get_logger().info(f"method is now {mode.name}")

    # ----------------------------------------------------------------- inputs
    def _on_slip(self, msg: Float64MultiArray | bytes) -> None:
        try:
            self._slip = command_vector(vector(msg, self._n, "estimated slips"), self._n,
                                        "estimated slips", limit=1.0)
        except DomainError as exc:
            self._log.warn("slip", f"slip estimate dropped: {exc}")
            return
        self._fresh["slip"].mark()

    def _on_cmd_vel(self, msg: Twist | bytes) -> None:
        try:
            v_d, yaw_rate = twist_values(msg, _ANY_COMMAND)
        except DomainError:
            return                    # refused and logged by the nodes that steer by it
        self._standstill = asks_standstill(v_d, yaw_rate)
        self._yaw_d = yaw_rate                     # a skid-steer's M1 steers by it
        self._fresh["cmd_vel"].mark()
        if self._standstill:
            self._watchdog()

    def _on_estop(self, request: SetBool.Request, response: SetBool.Response
                  ) -> SetBool.Response:
        self._estop = bool(request.data)
        if self._estop:
            self._stop("e-stop", tag=WATCHDOG, commanded=True)
        response.success = True
        response.message = "e-stop engaged" if self._estop else "e-stop released"
        self.get_logger().warning(response.message)
        return response

    # ----------------------------------------------------------------- health
    def _faults(self, no_targets: str = "") -> tuple[str, ...]:
        """Why the law must not run now (empty: it may), by
        :func:`slipctl.core.control.stop.stop_reasons` on this instant's facts."""
        now = ros_seconds(self)
        timeout = float(self._p["input_timeout"])
        inputs = ("targets", "slip") if self._mode is Mode.SLIP_FF else ("targets",)
        driver = self._sim_time and self._fresh["targets"].received
        return stop_reasons(StopInputs(
            timeout=timeout, estop=self._estop, standstill=self._standstill,
            clock_fault=self._clock_watch.update(now),
            stale={name: self._fresh[name].stale(timeout) for name in inputs},
            no_targets=no_targets,
            lead=self._targets_stamp - now if driver else None))

    # ----------------------------------------------------------------- output
    def _stop(self, why: str, tag: int, commanded: bool = False) -> None:
        self._limiter.reset(self._zeros)
        self._stamps.reset()
        self._pub_wheels.publish(command_bytes(self._zeros, tag))
        if not self._stopped:
            # one call site per severity: rclpy refuses to change a call site's severity
            if commanded:
                self.get_logger().info(f"wheels stopped: {why}")
            else:
                self.get_logger().warning(f"wheels stopped: {why}")
        else:
            self._held.info(re.sub(r"[-+\d.]+", "#", why), f"wheels held at zero: {why}")
        self._stopped = True

    def _watchdog(self) -> None:
        self._stop_if(self._faults(), tag=WATCHDOG)

    def _stop_if(self, faults: tuple[str, ...], tag: int) -> bool:
        """Stop when there are ``faults``; whether it did."""
        if faults:
            self._stop("; ".join(faults), tag, commanded=set(faults) <= set(COMMANDED))
        return bool(faults)

    def _on_targets(self, msg: Float64MultiArray | bytes) -> None:
        try:
            tm = decode_targets(msg, self._n, self._s)
        except DomainError as exc:
            self._log.warn("targets", f"wheel targets dropped: {exc}")
            return
        self._fresh["targets"].mark()
        self._targets_stamp = tm.stamp_ns * 1e-9
        no_targets = "the inverse kinematics has no targets" if tm.targets is None else ""
        if self._stop_if(self._faults(no_targets), tag=tm.stamp_ns):   # an answer: the
            return                                                       # driver steps on
        assert tm.targets is not None
        mode = self._mode
        try:
            lateral = self._rover.side_lateral if self._rover is not None else None
            yaw = (self._yaw_d if lateral is not None and not self._fresh["cmd_vel"].stale(
                float(self._p["input_timeout"])) else 0.0)
            spin = self._rover.spin if self._rover is not None else None
            target, delta = command(mode, tm.targets, r_s=self._r_s, slips=self._slip,
                                    limits=self._slip_limits, yaw_rate=yaw, lateral=lateral,
                                    spin=spin)
        except DomainError as exc:
            self._stop(f"no command: {exc}", tag=tm.stamp_ns)
            return
        guarded = self._guard.update(target)
        if not guarded.ok:
            self._log.error("non-finite", f"non-finite wheel command {target.tolist()!r} "
                            "refused: zeros sent")
        limit = self._steering_limit()
        try:
            steer = command_vector(delta, self._s, "steering targets")
        except DomainError as exc:
            self._log.error("steering", f"{exc}: steering held")
        else:
            if np.any(np.abs(steer) > limit):
                self._log.warn("steering-limit", f"steering targets {delta.tolist()!r} rad "
                               f"clipped to +-{np.max(limit):g} rad")
                steer = np.minimum(np.maximum(steer, -limit), limit)
            self._steer = steer
        step = self._stamps.advance(self._targets_stamp)
        if step.restart:
            self._limiter.reset(self._zeros)            # (re)start ramps from standstill
        omega = self._limiter.update(guarded.command, step.dt)
        self._stopped = False
        if self._s:                                     # a skid-steer has no steering
            self._pub_steer.publish(command_bytes(self._steer, tm.stamp_ns))
        self._pub_wheels.publish(command_bytes(omega, tm.stamp_ns))


def main(args: list[str] | None = None) -> int:
    """``ros2 run slipctl wheel_command_mux``."""
    return run_nodes([WheelCommandMuxNode], args)
