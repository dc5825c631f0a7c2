"""``wheel_command_mux``: the command law in force (M1, M2, M3, Eq. 12) to the driver.

Per ``/inverse_kinematics/wheel_targets``: the law of ``method`` (switchable at run
time; :func:`slipctl.core.control.modes.command`) and the command path
(:class:`slipctl.core.control.command_path.CommandPath`), published tagged with the
targets' odometry stamp; or a stop when the one stop rule says so (``stop_reasons`` of
:mod:`slipctl.core.control.stop`, facts from :class:`slipctl.ros.freshness.StopFacts`; a
commanded standstill winds down), asked again by a steady-clock watchdog and on a zero
/cmd_vel (the newest, taken every 10 ms).  Any rover: its wheels, r_s and joint limits.
See docs/safety.md.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from geometry_msgs.msg import Twist
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool

from slipctl.core.control import modes
from slipctl.core.control.command_path import CommandPath
from slipctl.core.control.modes import Mode, RateLimits, SlipLimits
from slipctl.core.control.stop import COMMANDED, asks_standstill, decelerates
from slipctl.core.errors import DomainError
from slipctl.core.inputs.plausibility import InputLimits
from slipctl.core.rover.driven import DrivenRover, steering_limits, wheel_speed_limit
from slipctl.core.rover.limits import DEFAULT_WHEEL_ACCELERATION
from slipctl.core.rover.rover_file import default_rover
from slipctl.ros import topics
from slipctl.ros.convert import WATCHDOG, command_bytes, targets_message, twist_values, vector
from slipctl.ros.entry import run_nodes
from slipctl.ros.freshness import StopFacts
from slipctl.ros.logs import ProblemLog, StopLog
from slipctl.ros.managed import ManagedNode
from slipctl.ros.paramspec import ParamSpec, declare_parameters
from slipctl.ros.rover_params import steering_limit_spec, wheel_ramp_specs
from slipctl.ros.rover_source import rover_spec
from slipctl.ros.timeouts import clock_lease_spec, input_timeout_spec, restart_gap_spec

#: /cmd_vel is read for a stop only: any finite command within the largest bounds.
_ANY_COMMAND = InputLimits(max_body_speed=100.0, max_body_rate=100.0)


def param_specs() -> list[ParamSpec]:
    """The node's parameters (limits from the default rover)."""
    rover = default_rover()
    return [
        rover_spec(),
        ParamSpec("method", "M3", modes.METHOD_HELP, choices=modes.METHODS),
        ParamSpec.from_field(RateLimits, "omega_max", default=wheel_speed_limit(rover)),
        ParamSpec.from_field(RateLimits, "alpha_max", default=DEFAULT_WHEEL_ACCELERATION),
        steering_limit_spec(min(steering_limits(rover))),
        *wheel_ramp_specs(),
        ParamSpec.from_field(SlipLimits, "s_min", "slip_min"),
        ParamSpec.from_field(SlipLimits, "s_max", "slip_max"),
        input_timeout_spec(what="wheel targets (and, for SLIP_FF, slip estimates)"),
        restart_gap_spec("the wheel ramps (the acceleration limit, from standstill)"),
        clock_lease_spec(),
        ParamSpec("watchdog_period", 0.05, "how often the watchdog looks [s] (steady "
                  "clock)", lo=0.001, hi=10.0, read_only=True),
    ]


class WheelCommandMuxNode(ManagedNode):
    """Thin shell over :mod:`slipctl.core.control.modes` and its command path (managed)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("wheel_command_mux", **kwargs)

    def configure(self) -> None:
        self._params = declare_parameters(self, param_specs(), on_change=self._on_change)
        self._mode = Mode.parse(self._params["method"])
        self._slip_limits = SlipLimits(self._params["slip_min"], self._params["slip_max"])
        # a new rover only with the wheels at zero (ros.rover_source): the next output
        # is the watchdog's stop or the new rover's path, ramping from zero
        self._configure(self.rover_in_force(str(self._params["rover"]), self._configure,
                                            lambda: self._rover, warm_up=False))
        self._log, self._stops = ProblemLog(self), StopLog(self)
        self._facts = StopFacts(self, float(self._params["clock_lease_max"]))
        self._cmd = (0.0, 0.0)                     # the latest /cmd_vel (v [m/s], yaw rate)
        self._pub_wheels, self._pub_steer = (self.create_publisher(Float64MultiArray, t, 10) for t
                                             in (topics.WHEEL_COMMANDS, topics.STEERING_COMMANDS))
        # commands published as their bytes (slipctl.ros.cdr); raw: arrays read off the bytes
        for topic, take in ((topics.WHEEL_TARGETS, self._on_targets), (topics.SLIP, self._on_slip)):
            self.create_subscription(Float64MultiArray, topic, take, 10, raw=True,   # the IK's
                                     values=take == self._on_targets)   # values in process
        self.create_intake(Twist, topics.CMD_VEL, self._on_cmd_vel, every=0.01,  # kept by its timer
                           max_age=lambda: self._params["input_timeout"])
        self.create_service(SetBool, "~/estop", self._on_estop)
        self.create_steady_timer(self._params["watchdog_period"], self._watchdog)

    def deactivate(self) -> None:                 # zero wheel speeds, then silence
        self._stop("deactivated", WATCHDOG, commanded=True)

    def _configure(self, rover: DrivenRover) -> None:
        """Command ``rover``: its counts, r_s and joint limits, every per-wheel state zeroed."""
        self._rover, p = rover, self._params
        self._n_wheels, self._n_steering = rover.n_wheels, rover.n_steering
        self._r_s, self._slip = rover.r_s, np.zeros(self._n_wheels)
        self._path = CommandPath.for_rover(rover, p)

    def _on_change(self, changed: dict[str, Any]) -> None:
        new = {**self._params, **changed}
        mode = Mode.parse(new["method"])                 # raise before changing anything
        slip_limits = SlipLimits(new["slip_min"], new["slip_max"])
        self._path.set_limits(new["omega_max"], new["alpha_max"], new["steering_limit"],
                              new["keep_curvature"], new["stop_deceleration"])
        self._params, self._slip_limits = new, slip_limits
        self._path.restart_gap = float(new["restart_gap"])
        if mode is not self._mode:
            self._mode = mode
            self.get_logger().info(f"method is now {mode.name}")

    def _on_slip(self, msg: Float64MultiArray | bytes) -> None:
        try:
            slips = vector(msg, self._n_wheels, "estimated slips")
            self._slip = modes.command_vector(slips, self._n_wheels, "estimated slips",
                                              limit=1.0)
        except DomainError as exc:
            self._log.warn("slip", f"slip estimate dropped: {exc}")
            return
        self._facts.fresh["slip"].mark()

    def _on_cmd_vel(self, msg: Twist | bytes) -> None:
        try:
            v_d, yaw_rate = twist_values(msg, _ANY_COMMAND)
        except DomainError:
            return                    # refused and logged by the nodes that steer by it
        self._facts.standstill = asks_standstill(v_d, yaw_rate)
        self._cmd = (v_d, yaw_rate)                # a skid-steer's M1 steers by it
        self._facts.fresh["cmd_vel"].mark()
        if self._facts.standstill:
            self._watchdog()

    def _on_estop(self, request: SetBool.Request, response: SetBool.Response
                  ) -> SetBool.Response:
        self._facts.estop = bool(request.data)
        if self._facts.estop:
            self._stop("e-stop", tag=WATCHDOG, commanded=True)
        response.success, response.message = True, ("e-stop engaged" if self._facts.estop
                                                     else "e-stop released")
        self.get_logger().warning(response.message)
        return response

    def _faults(self, no_targets: str = "") -> tuple[str, ...]:
        """Why the law must not run now (empty: it may), by the stop rule."""
        needs = ("targets", "slip") if self._mode is Mode.SLIP_FF else ("targets",)
        return self._facts.faults(float(self._params["input_timeout"]), needs, no_targets)

    def _stop(self, why: str, tag: int, commanded: bool = False) -> None:
        self._pub_wheels.publish(command_bytes(self._path.stop(), tag))
        self._stops.stop(why, commanded)

    def _watchdog(self) -> None:
        self._stop_if(self._faults(), tag=WATCHDOG)

    def _stop_if(self, faults: tuple[str, ...], tag: int) -> bool:   # whether it stopped
        stamp = None if tag == WATCHDOG else tag * 1e-9   # a commanded standstill winds down
        omega = self._path.wind_down(*self._facts.clocks(), stamp) if decelerates(faults) else None
        if omega is not None:
            self._pub_wheels.publish(command_bytes(omega, tag))
        elif faults:
            self._stop("; ".join(faults), tag, commanded=set(faults) <= set(COMMANDED))
        return bool(faults)

    def _on_targets(self, msg: Float64MultiArray | bytes | tuple[Any, int]) -> None:
        try:
            tm = targets_message(msg, self._n_wheels, self._n_steering)
        except DomainError as exc:
            self._log.warn("targets", f"wheel targets dropped: {exc}")
            return
        self._facts.fresh["targets"].mark()
        self._facts.targets_stamp = tm.stamp_ns * 1e-9
        no_targets = "the inverse kinematics has no targets" if tm.targets is None else ""
        if self._stop_if(self._faults(no_targets), tag=tm.stamp_ns) or tm.targets is None:
            return                                   # an answer: the driver steps on
        lateral = self._rover.side_lateral_at(*self._cmd)
        yaw = (self._cmd[1] if lateral is not None and not self._facts.fresh["cmd_vel"].stale(
            float(self._params["input_timeout"])) else 0.0)
        try:
            target, delta = modes.command(self._mode, tm.targets, r_s=self._r_s, slips=self._slip,
                                          limits=self._slip_limits,
                                          turn=modes.M1Turn(yaw, lateral, self._rover.spin))
        except DomainError as exc:
            self._stop(f"no command: {exc}", tag=tm.stamp_ns)
            return
        out = self._path.run(target, delta, self._facts.targets_stamp)
        for problem in out.problems:
            self._log.report(problem)
        self._stops.stopped = False
        if self._n_steering:                            # a skid-steer has no steering
            self._pub_steer.publish(command_bytes(out.steer, tm.stamp_ns))
        self._pub_wheels.publish(command_bytes(out.omega, tm.stamp_ns))


def main(args: list[str] | None = None) -> int:
    """``ros2 run slipctl wheel_command_mux``."""
    return run_nodes([WheelCommandMuxNode], args)
