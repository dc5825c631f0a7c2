"""``sim_bridge``: the simulated rover behind the ros2_control driver interface.

A thin rclpy shell over :class:`sim_bridge.world.SimWorld`.  Each control period
(``physics_rate / control_rate`` physics steps) it publishes ``/clock``, the truth under
``/sim/``, ``/joint_states``, ``/imu/data`` and, last, ``/odom``
(:class:`sim_bridge.publishers.StatePublishers`), waits for the commands (``lockstep``:
for the period's answer or ``lockstep_timeout`` of wall time; ``realtime``: paced at
``control_rate * rate_factor`` Hz), applies them and steps the physics.  The answer,
the wait, the command checks and the hold (``command_timeout`` of simulated time) are
:mod:`sim_bridge.lockstep`; the parameters :mod:`sim_bridge.params`.  Commands on
``/wheel_velocity_controller/commands`` [rad/s] and
``/steering_position_controller/commands`` [rad], in ``wheel_joints`` /
``steering_joints`` order.  The bridge is the clock (``use_sim_time`` false); a rover
file's URDF is offered on ``/robot_description``.  See docs/sim_bridge.md.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

from rclpy.executors import Executor
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, String

from sim_bridge import messages as conv
from sim_bridge.lockstep import DriverCommands, PeriodWait, run_summary
from sim_bridge.params import bridge_config, declare_bridge_parameters
from sim_bridge.publishers import StatePublishers
from sim_bridge.state import SimState
from sim_bridge.world import SimWorld
from slipctl.core.errors import Problem
from slipctl.core.validation import ParameterError
from slipctl.ros.convert import WATCHDOG, decode_command
from slipctl.ros.entry import run_nodes
from slipctl.ros.logs import ProblemLog
from slipctl.ros.paramspec import NodeParameterError
from slipctl.ros.rover_source import ROBOT_DESCRIPTION, description_qos

WHEEL_TOPIC = "/wheel_velocity_controller/commands"
STEER_TOPIC = "/steering_position_controller/commands"


class SimBridgeNode(Node):
    """The simulator as a ROS driver, driving its own loop (:meth:`run`); ``kwargs`` go to
    ``rclpy.node.Node``; NodeParameterError for parameters :mod:`sim_bridge.params` refuses."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("sim_bridge", **kwargs)
        self._world: SimWorld | None = None
        self._params = p = declare_bridge_parameters(self, self._on_change)
        self._log = ProblemLog(self)
        config, rover, self._n_steps = bridge_config(p)
        self._period = 1.0 / p["control_rate"]
        try:
            self._world = SimWorld(config)
        except ParameterError as exc:
            raise NodeParameterError(f"sim_bridge: {exc}") from exc
        self._noise = conv.OdomNoise(p["odom_noise_linear"], p["odom_noise_angular"],
                                     max(int(p["seed"]), 0))
        self._cmd = DriverCommands(rover.n_wheels, len(rover.steering_joints),
                                   rover.omega_max, rover.steering_limit,
                                   float(p["command_timeout"]), WATCHDOG, decode_command,
                                   lambda: self.world.time)
        self._wait = PeriodWait(self._cmd.answer, p["mode"], float(p["lockstep_timeout"]),
                                float(p["rate_factor"]))
        self._periods = 0
        self._last_state: SimState | None = None
        self._topics = StatePublishers(self, list(rover.wheel_links))
        if p["rover"]:   # its URDF, as a robot_state_publisher offers it (docs/rovers.md)
            self.create_publisher(String, ROBOT_DESCRIPTION, description_qos()).publish(
                String(data=rover.urdf))
        # raw: tag and values read off the bytes; a refused command's reason is logged
        for topic, take in ((WHEEL_TOPIC, self._cmd.wheels), (STEER_TOPIC, self._cmd.steer)):
            self.create_subscription(Float64MultiArray, topic, self._logged(take), 10,
                                     raw=True)
        self.get_logger().info(
            f"terrain {p['terrain']}, {p['contact']} contact, {p['physics_rate']:g} Hz physics, "
            f"{p['control_rate']:g} Hz control, mode {self._wait.mode}, t_max {p['t_max']:g} N*m")

    def _on_change(self, changed: dict[str, Any]) -> None:
        self._params.update(changed)
        if {"odom_noise_linear", "odom_noise_angular"} & changed.keys():
            self._noise.set_levels(self._params["odom_noise_linear"],
                                   self._params["odom_noise_angular"])

        if "command_timeout" in changed:
            self._cmd.hold.timeout = float(changed["command_timeout"])
        self._wait.configure(self._params["mode"], float(self._params["lockstep_timeout"]),
                             float(self._params["rate_factor"]))

    @property
    def world(self) -> SimWorld:
        """The simulated world (read it; do not step it yourself)."""
        if self._world is None:
            raise RuntimeError("sim_bridge: the world is closed")
        return self._world

    sim_time = property(lambda self: self.world.time, doc="Simulation time [s].")
    control_period = property(lambda self: self._period, doc="Control period [s sim].")
    last_state = property(lambda self: self._last_state, doc="The last state published.")
    wheel_targets = property(lambda self: self._cmd.applied, doc="Wheel targets [rad/s].")

    @property
    def counters(self) -> dict[str, int]:
        """Periods, lockstep timeouts and commands (:meth:`DriverCommands.counters`)."""
        return self._cmd.counters(periods=self._periods, lockstep_timeouts=self._wait.timeouts)

    def _logged(self, take: Callable[[Any], Problem | None]) -> Callable[[Any], None]:
        def callback(msg: Any) -> None:
            self._log.report(take(msg))
        return callback

    def _apply_commands(self) -> None:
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
        self._topics.publish(state, reading, truth=bool(self._params["publish_truth"]))

    def _executor(self, executor: Executor | None) -> Executor:
        if (ex := executor or self.executor) is None:
            raise RuntimeError("sim_bridge: step_period needs an executor holding the node")
        return ex

    def step_period(self, executor: Executor | None = None) -> SimState:
        """One control period: publish the state, wait for (lockstep) or pace (realtime)
        the commands while spinning ``executor`` (default: the node's), apply them and
        step the physics.  Returns the state published (sim time before the step)."""
        ex = self._executor(executor)
        state = self._last_state = self.world.state()
        self._cmd.answer.open(conv.sim_stamp_ns(state.time))
        self.publish_state(state)
        self._log.report(self._wait.wait(self._period, lambda t: ex.spin_once(timeout_sec=t),
                                         state.time))
        self._apply_commands()
        self.world.step(self._n_steps)
        self._periods += 1
        return state

    def run(self, executor: Executor | None = None, duration: float | None = None) -> int:
        """Step periods for ``duration`` [s of sim time] (None: the parameter; 0: forever)
        or until the context shuts down; the number of periods stepped."""
        ex = self._executor(executor)
        limit = float(self._params["duration"] if duration is None else duration)
        start_sim, start_wall, start_periods = self.sim_time, time.monotonic(), self._periods
        try:
            while self.context.ok() and not (
                    limit > 0.0 and self.sim_time - start_sim >= limit - 1e-9):
                self.step_period(ex)
        finally:
            wall, sim = time.monotonic() - start_wall, self.sim_time - start_sim
            if self.context.ok():
                self.get_logger().info(run_summary(sim, wall, self._wait.timeouts,
                                                   self._cmd.rejected))
        return self._periods - start_periods

    def destroy_node(self) -> None:
        """Close the world, then destroy the node."""
        if self._world is not None:
            self._world.close()
            self._world = None
        super().destroy_node()


def main(args: Sequence[str] | None = None) -> int:
    """``ros2 run slipctl sim_bridge``: 0 at the end, 2 on a parameter error (one line)."""
    def drive(executor: Executor, nodes: list[Node]) -> None:
        assert isinstance(nodes[0], SimBridgeNode)
        nodes[0].run(executor)

    return run_nodes([SimBridgeNode], args, spin=drive)


if __name__ == "__main__":      # benchmarks/bench_sim_node.py runs the bridge this way
    raise SystemExit(main())
