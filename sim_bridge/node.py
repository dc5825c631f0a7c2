"""``sim_bridge``: the simulated rover behind the ros2_control driver interface.

A thin rclpy shell over :class:`sim_bridge.world.SimWorld`.  Each control period
(``physics_rate / control_rate`` physics steps, default 10 x 1 ms) it publishes
``/clock``, the sim-only truth under ``/sim/`` (``publish_truth``), ``/joint_states``,
``/imu/data`` and, last, ``/odom`` (:class:`sim_bridge.publishers.StatePublishers`);
then it waits for commands (``mode = lockstep``, the default: until the period's
answer or ``lockstep_timeout`` of wall time; ``realtime``: paced at ``control_rate *
rate_factor`` Hz of wall time), applies them and steps the physics.  The answer, the
wait and the hold of a wheel command (``command_timeout`` of simulated time) are the
rules of :mod:`sim_bridge.lockstep`; parameters: :mod:`sim_bridge.params`.

Commands: ``/wheel_velocity_controller/commands`` [rad/s] and
``/steering_position_controller/commands`` [rad] (std_msgs/Float64MultiArray, in the
order of ``wheel_joints`` / ``steering_joints``), saturated to the joints' limits; a
command of the wrong length or with a non-finite value is refused and logged
(throttled).  A rover file's rover has its URDF offered on ``/robot_description``.
The bridge is the clock: ``use_sim_time`` must stay false.  See docs/sim_bridge.md.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from typing import Any

from rcl_interfaces.msg import SetParametersResult
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray, String

from sim_bridge import messages as conv
from sim_bridge.lockstep import DriverCommands, Pacer, wait_for_answer
from sim_bridge.params import ROVER_SPEC, bridge_config, param_specs
from sim_bridge.publishers import StatePublishers
from sim_bridge.rover import sim_rover
from sim_bridge.state import SimState
from sim_bridge.urdf import link_name
from sim_bridge.world import SimWorld
from slipctl.core.rover.params import ParameterError
from slipctl.ros.convert import WATCHDOG, decode_command
from slipctl.ros.entry import run_nodes
from slipctl.ros.logs import ProblemLog
from slipctl.ros.paramspec import NodeParameterError, declare_parameters
from slipctl.ros.rover_source import ROBOT_DESCRIPTION, description_qos

WHEEL_TOPIC = "/wheel_velocity_controller/commands"
STEER_TOPIC = "/steering_position_controller/commands"
_SIM_TIME = ("parameter 'use_sim_time' = True is not allowed: the bridge publishes /clock "
             "and must run on wall time (use_sim_time false)")


class SimBridgeNode(Node):
    """The simulator as a ROS driver; it drives its own loop (:meth:`run`).  ``kwargs``
    go to ``rclpy.node.Node``.  Raises NodeParameterError for a parameter outside its
    allowed set, rates that are not whole multiples, joint names that are not the
    rover's, or ``use_sim_time`` true."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("sim_bridge", **kwargs)
        self._world: SimWorld | None = None
        if self.get_parameter("use_sim_time").value:
            raise NodeParameterError(f"sim_bridge: {_SIM_TIME}")
        path = declare_parameters(self, [ROVER_SPEC])["rover"]
        try:
            rest = [s for s in param_specs(sim_rover(path)) if s.name != ROVER_SPEC.name]
        except ParameterError as exc:
            raise NodeParameterError(f"sim_bridge: parameter 'rover' = {path!r}: {exc}"
                                     ) from exc
        self._p = p = {"rover": path, **declare_parameters(self, rest,
                                                           on_change=self._on_change)}
        self._log = ProblemLog(self)
        self.add_on_set_parameters_callback(self._refuse_sim_time)
        config, rover, self._n_steps = bridge_config(p)
        self._period = 1.0 / p["control_rate"]
        try:
            self._world = SimWorld(config)
        except ParameterError as exc:
            raise NodeParameterError(f"sim_bridge: {exc}") from exc
        seed = int(p["seed"])
        self._noise = conv.OdomNoise(p["odom_noise_linear"], p["odom_noise_angular"],
                                     max(seed, 0))
        self._mode = p["mode"].lower()
        self._cmd = DriverCommands(rover.n_wheels, len(rover.steering_joints),
                                   rover.omega_max, rover.steering_limit,
                                   float(p["command_timeout"]), WATCHDOG, decode_command)
        self._timeouts = self._periods = 0
        self._pacer = Pacer()
        self._last_state: SimState | None = None
        self._topics = StatePublishers(self, [link_name(j) for j in rover.wheel_joints])
        if path:   # its URDF, as a robot_state_publisher offers it (docs/rovers.md)
            self.create_publisher(String, ROBOT_DESCRIPTION, description_qos()).publish(
                String(data=rover.urdf))
        # raw: tag and values are read off the bytes (slipctl.ros.cdr)
        self.create_subscription(Float64MultiArray, WHEEL_TOPIC, self._on_wheels, 10,
                                 raw=True)
        self.create_subscription(Float64MultiArray, STEER_TOPIC, self._on_steering, 10,
                                 raw=True)
        self.get_logger().info(
            f"terrain {p['terrain']}, {p['contact']} contact, {p['physics_rate']:g} Hz physics, "
            f"{p['control_rate']:g} Hz control, mode {self._mode}, t_max {p['t_max']:g} N*m")

    def _refuse_sim_time(self, params: list[Parameter]) -> SetParametersResult:
        bad = any(prm.name == "use_sim_time" and prm.value for prm in params)
        return SetParametersResult(successful=not bad, reason=_SIM_TIME if bad else "")

    def _on_change(self, changed: dict[str, Any]) -> None:
        self._p.update(changed)
        if {"odom_noise_linear", "odom_noise_angular"} & changed.keys():
            self._noise.set_levels(self._p["odom_noise_linear"], self._p["odom_noise_angular"])
        if "command_timeout" in changed:
            self._cmd.hold.timeout = float(changed["command_timeout"])
        self._mode = str(self._p["mode"]).lower()
        if {"mode", "rate_factor"} & changed.keys():
            self._pacer.reset()

    @property
    def world(self) -> SimWorld:
        """The simulated world (read it; do not step it yourself)."""
        if self._world is None:
            raise RuntimeError("sim_bridge: the world is closed")
        return self._world

    sim_time = property(lambda self: self.world.time, doc="Simulation time [s].")
    control_period = property(lambda self: self._period, doc="Control period [s of sim "
                              "time].")
    last_state = property(lambda self: self._last_state, doc="The state published by the "
                          "last :meth:`step_period` (None before the first).")
    wheel_targets = property(lambda self: self._cmd.applied, doc="Wheel velocity "
                             "targets applied in the last period [rad/s].")

    @property
    def counters(self) -> dict[str, int]:
        """``periods`` stepped, valid ``wheel_commands``, ``rejected`` commands, ``late``
        ones (for another period) and ``lockstep_timeouts``."""
        return {"periods": self._periods, "wheel_commands": self._cmd.hold.count,
                "rejected": self._cmd.rejected, "late": self._cmd.answer.late,
                "lockstep_timeouts": self._timeouts}

    def _on_wheels(self, msg: Float64MultiArray | bytes) -> None:
        self._log.report(self._cmd.wheels(msg, self.sim_time))

    def _on_steering(self, msg: Float64MultiArray | bytes) -> None:
        self._log.report(self._cmd.steer(msg))

    def _apply_commands(self) -> None:
        # the world re-validates and re-sends a target to pybullet: only on a change
        wheels, steer, why = self._cmd.changes(self.world.time)
        if why:
            self.get_logger().warn(why)
        if wheels is not None:
            self.world.set_wheel_velocity_targets(wheels)
        if steer is not None:
            self.world.set_steering_targets(steer)

    def publish_state(self, state: SimState) -> None:
        """Publish one period's topics for ``state`` (:class:`StatePublishers`)."""
        reading = self._noise.reading(state, self._period) if self._noise.active else None
        self._topics.publish(state, reading, truth=bool(self._p["publish_truth"]))

    def _executor(self, executor: Executor | None) -> Executor:
        ex = executor or self.executor
        if ex is None:
            raise RuntimeError("sim_bridge: step_period needs an executor holding the node")
        return ex

    def _wait_lockstep(self, executor: Executor) -> None:
        timeout = float(self._p["lockstep_timeout"])
        if not wait_for_answer(lambda: self._cmd.answer.answered,
                               lambda t: executor.spin_once(timeout_sec=t), timeout):
            self._timeouts += 1
            self._log.warn("lockstep-timeout", f"lockstep: no wheel command within "
                           f"{timeout:g} s (wall) at sim time {self.sim_time:.3f} s; "
                           "stepping on with the held command")

    def _pace_realtime(self, executor: Executor) -> None:
        deadline, behind = self._pacer.next(self._period / float(self._p["rate_factor"]),
                                            time.monotonic())
        if behind:
            self._log.warn("realtime", "realtime: behind the wall clock; resynchronised")
        while (remaining := deadline - time.monotonic()) > 0.0:
            executor.spin_once(timeout_sec=remaining)

    def step_period(self, executor: Executor | None = None) -> SimState:
        """One control period: publish the state, wait for (lockstep) or pace (realtime)
        the commands while spinning ``executor`` (default: the node's), apply them and
        step the physics.  Returns the state published (sim time before the step)."""
        ex = self._executor(executor)
        state = self._last_state = self.world.state()
        self._cmd.answer.open(conv.sim_stamp_ns(state.time))
        self.publish_state(state)
        (self._wait_lockstep if self._mode == "lockstep" else self._pace_realtime)(ex)
        self._apply_commands()
        self.world.step(self._n_steps)
        self._periods += 1
        return state

    def run(self, executor: Executor | None = None, duration: float | None = None) -> int:
        """Step periods until ``duration`` [s of sim time] has passed (None: the
        ``duration`` parameter; 0: forever) or the context shuts down; the number of
        periods stepped."""
        ex = self._executor(executor)
        limit = float(self._p["duration"] if duration is None else duration)
        start_sim, start_wall, start_periods = self.sim_time, time.monotonic(), self._periods
        try:
            while self.context.ok() and not (
                    limit > 0.0 and self.sim_time - start_sim >= limit - 1e-9):
                self.step_period(ex)
        finally:
            wall, sim = time.monotonic() - start_wall, self.sim_time - start_sim
            if self.context.ok():
                self.get_logger().info(
                    f"{sim:.2f} s simulated in {wall:.2f} s of wall time (real-time factor "
                    f"{sim / max(wall, 1e-9):.1f}x), {self._timeouts} lockstep timeouts, "
                    f"{self._cmd.rejected} rejected commands")
        return self._periods - start_periods

    def destroy_node(self) -> None:
        """Close the world, then destroy the node."""
        if self._world is not None:
            self._world.close()
            self._world = None
        super().destroy_node()


def main(args: Sequence[str] | None = None) -> int:
    """``ros2 run slipctl sim_bridge [--ros-args ...]``: run until Ctrl-C or ``duration``;
    0 on a normal end, 2 on a parameter error (one line, no traceback)."""
    def drive(executor: Executor, nodes: list[Node]) -> None:
        assert isinstance(nodes[0], SimBridgeNode)
        nodes[0].run(executor)

    return run_nodes([SimBridgeNode], args, spin=drive)


if __name__ == "__main__":
    sys.exit(main())
