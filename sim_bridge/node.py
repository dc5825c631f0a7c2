"""``sim_bridge``: the simulated El-Dorado II behind the ros2_control driver interface.

A thin rclpy shell over :class:`sim_bridge.world.SimWorld`.  Each control period
(``physics_rate / control_rate`` physics steps, default 10 x 1 ms) it publishes,
in this order, ``/clock``, the sim-only truth under ``/sim/`` (parameter
``publish_truth``), ``/joint_states``, ``/imu/data`` and, last, ``/odom`` (the
controller chain runs on ``/odom``); then it waits for commands and steps the
physics:

* ``mode = lockstep`` (default): spins its executor until a wheel command
  arrives that was received after this period's publish, or ``lockstep_timeout``
  seconds of wall time pass (then it steps on with the held command and warns,
  throttled).  Runs through the whole ROS graph are deterministic and as fast
  as the machine allows.
* ``mode = realtime``: paces the periods at ``control_rate * rate_factor`` Hz of
  wall time, spinning for commands in between.

Commands: ``/wheel_velocity_controller/commands`` [rad/s] and
``/steering_position_controller/commands`` [rad] (std_msgs/Float64MultiArray, in
the order of the ``wheel_joints`` / ``steering_joints`` parameters).  A wheel
command of the wrong length or with a non-finite value is refused and logged
(throttled); the last valid wheel command holds until
``input_timeout`` of simulation time has passed since it arrived, then the wheel
targets are 0.  The last valid steering command holds.  A rover file's rover
(``rover``) has its URDF offered on ``/robot_description`` (transient local).

The answer to a lockstep period is the first wheel command received after the
period's publish that is tagged with the period's stamp, or carries no tag (a
foreign controller), or was refused (the safe command, the held one subject to
``input_timeout``, applies): the bridge steps on at once.  A command tagged for
another period (late) is ignored; a watchdog stop
(:data:`slipctl.ros.convert.WATCHDOG`) is applied but is not an answer
(:func:`slipctl.ros.convert.decode_command`).

The bridge is the clock: ``use_sim_time`` must stay false.  See docs/sim_bridge.md.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future
from std_msgs.msg import Float64MultiArray, String

from sim_bridge import messages as conv
from sim_bridge.config import CONTACT_MODES, SimConfig
from sim_bridge.publishers import StatePublishers
from sim_bridge.rover import SimRover, sim_rover
from sim_bridge.state import SimState
from sim_bridge.urdf import link_name
from sim_bridge.world import SimWorld
from slipctl.core.control.modes import command_vector
from slipctl.core.errors import DomainError
from slipctl.core.rover.params import ParameterError
from slipctl.ros.convert import WATCHDOG, decode_command
from slipctl.ros.entry import run_nodes
from slipctl.ros.logs import ProblemLog
from slipctl.ros.paramspec import NodeParameterError, ParamSpec, declare_parameters
from slipctl.ros.rover_source import ROBOT_DESCRIPTION, description_qos

WHEEL_TOPIC = "/wheel_velocity_controller/commands"
STEER_TOPIC = "/steering_position_controller/commands"
MODES = ("lockstep", "realtime")
DRAIN_SPINS = 100       # callbacks taken at a lockstep deadline before it counts


#: The rover the bridge plays: a rover file, or El-Dorado II's preset.
ROVER_SPEC = ParamSpec("rover", "", "rover file to simulate (docs/rovers.md; the shipped "
                       "ones are in config/rovers/); empty: the El-Dorado II preset "
                       "(config/eldorado2.yaml)", read_only=True)


def _joint_spec(name: str, joints: tuple[str, ...], doc: str) -> ParamSpec:
    return ParamSpec(name, list(joints), doc, min_len=len(joints), max_len=len(joints),
                     read_only=True, unique=True)


def param_specs(rover: SimRover | None = None) -> list[ParamSpec]:
    """The bridge's ROS parameters (defaults from ``rover``, default El-Dorado II, and
    the terrain presets)."""
    rover = rover or sim_rover("")
    joints = [_joint_spec("wheel_joints", rover.wheel_joints,
                          "wheel joint names, command order; must be the rover's")]
    if rover.steering_joints:
        joints.append(_joint_spec("steering_joints", rover.steering_joints,
                                  "steering joint names, command order; must be the "
                                  "rover's"))
    return [
        ROVER_SPEC,
        ParamSpec("terrain", "flat", "terrain preset of config/terrains.yaml, optionally "
                  "with family parameters: bumped_unsymmetrical?h_scale=2&grade_deg=5 "
                  "(sim_bridge/terrain_family.py)", read_only=True),
        ParamSpec("seed", -1, "random seed: random terrains and the odometry noise; "
                  "-1: the terrain preset's seed, noise seed 0", lo=-1, hi=2 ** 31 - 1,
                  read_only=True),
        ParamSpec("contact", "terramechanics", "wheel-soil contact: terramechanics, or "
                  "rigid (bare pybullet contact, for comparisons)", choices=CONTACT_MODES,
                  read_only=True),
        ParamSpec("physics_rate", 1000.0, "physics step rate [Hz]; a whole multiple of "
                  "control_rate", lo=100.0, hi=10000.0, read_only=True),
        ParamSpec("control_rate", 100.0, "publish / command period rate [Hz]", lo=1.0,
                  hi=1000.0, read_only=True),
        ParamSpec("t_max", rover.t_max, "wheel motor torque limit T_max [N*m] (Eq. 11)",
                  lo=0.01, hi=1000.0, read_only=True),
        ParamSpec("odom_noise_linear", 0.0, "std of the Gaussian noise on the /odom linear "
                  "velocity, per axis [m/s]; the position drifts by its integral", lo=0.0,
                  hi=1.0),
        ParamSpec("odom_noise_angular", 0.0, "std of the Gaussian noise on the /odom angular "
                  "velocity, per axis [rad/s]", lo=0.0, hi=1.0),
        ParamSpec("start_x", 0.0, "start position of base_link, x [m]", lo=-50.0, hi=50.0,
                  read_only=True),
        ParamSpec("start_y", 0.0, "start position of base_link, y [m]", lo=-50.0, hi=50.0,
                  read_only=True),
        ParamSpec("start_yaw", 0.0, "start heading [rad]", lo=-math.pi, hi=math.pi,
                  read_only=True),
        ParamSpec("mode", "lockstep", "lockstep: wait for each period's wheel command; "
                  "realtime: wall-clock pacing", choices=MODES),
        ParamSpec("rate_factor", 1.0, "realtime mode: wall-clock speed-up [-]", lo=0.01,
                  hi=100.0),
        ParamSpec("lockstep_timeout", 1.0, "lockstep mode: longest wait for a wheel command "
                  "[s of wall time], then step on with the held command", lo=0.001,
                  hi=60.0),
        ParamSpec("input_timeout", 0.5, "the wheels stop when the last valid wheel command "
                  "is older than this [s of simulated time]", lo=0.001, hi=3600.0),
        ParamSpec("publish_truth", True, "publish the sim-only truth topics under /sim/"),
        ParamSpec("duration", 0.0, "run() stops after this much simulated time [s]; "
                  "0: until shut down", lo=0.0, hi=1e7),
        *joints,
    ]


class SimBridgeNode(Node):
    """The simulator as a ROS driver; it drives its own loop (:meth:`run`).

    Parameters
    ----------
    kwargs : passed to ``rclpy.node.Node`` (``context``, ``parameter_overrides``...).

    Raises
    ------
    NodeParameterError
        A parameter is outside its allowed set, the rates are not whole
        multiples, the joint names are not the rover's, or ``use_sim_time`` is
        true.
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("sim_bridge", **kwargs)
        self._world: SimWorld | None = None
        if self.get_parameter("use_sim_time").value:
            raise NodeParameterError(
                "sim_bridge: parameter 'use_sim_time' = True is not allowed: the bridge "
                "publishes /clock and must run on wall time (use_sim_time false)")
        path = declare_parameters(self, [ROVER_SPEC])["rover"]
        try:
            rover0 = sim_rover(path)
        except ParameterError as exc:
            raise NodeParameterError(f"sim_bridge: parameter 'rover' = {path!r}: {exc}"
                                     ) from exc
        rest = [s for s in param_specs(rover0) if s.name != ROVER_SPEC.name]
        self._p = {"rover": path, **declare_parameters(self, rest,
                                                       on_change=self._on_change)}
        self._log = ProblemLog(self)
        self.add_on_set_parameters_callback(self._refuse_sim_time)
        p = self._p
        ratio = p["physics_rate"] / p["control_rate"]
        if abs(ratio - round(ratio)) > 1e-9:
            raise NodeParameterError(
                f"sim_bridge: physics_rate = {p['physics_rate']!r} Hz is not a whole multiple "
                f"of control_rate = {p['control_rate']!r} Hz")
        self._n_steps = round(ratio)
        self._period = 1.0 / p["control_rate"]
        rover = sim_rover(path, t_max=float(p["t_max"]))
        for key, names in (("wheel_joints", rover.wheel_joints),
                           ("steering_joints", rover.steering_joints)):
            if key in p and list(p[key]) != list(names):
                raise NodeParameterError(
                    f"sim_bridge: parameter '{key}' = {list(p[key])!r} is not allowed: must "
                    f"be the simulated rover's joints {list(names)!r} (in that order)")
        seed = int(p["seed"])
        try:
            self._world = SimWorld(SimConfig(
                terrain=p["terrain"], seed=None if seed < 0 else seed, rover=rover,
                dt=1.0 / p["physics_rate"], contact=p["contact"], start_x=p["start_x"],
                start_y=p["start_y"], start_yaw=p["start_yaw"]))
        except ParameterError as exc:
            raise NodeParameterError(f"sim_bridge: {exc}") from exc
        self._noise = conv.OdomNoise(p["odom_noise_linear"], p["odom_noise_angular"],
                                     max(seed, 0))
        self._mode = p["mode"].lower()

        # command state
        n_w, n_s = self._world.n_wheels, self._world.n_steering
        self._wheel_cmd = np.zeros(n_w)
        self._steer_cmd = np.zeros(n_s)
        self._applied = np.zeros(n_w)        # what the world holds (it starts at zero)
        self._applied_steer = np.zeros(n_s)
        self._wheel_rx_time: float | None = None    # sim time of the last valid command
        self._wheel_count = 0
        self._rejected = 0
        self._late = 0
        self._answered = True                # the current period's answer has come
        self._answer = Future()              # ... as a future the lockstep wait spins on
        self._answer.set_result(True)
        self._period_stamp: int | None = None  # stamp [ns] of the period being answered
        self._timeouts = 0
        self._stopped = True
        self._periods = 0
        self._next_wall: float | None = None
        self._last_state: SimState | None = None

        self._topics = StatePublishers(self, [link_name(j) for j in rover.wheel_joints])
        if path:   # its URDF, as a robot_state_publisher offers it (docs/rovers.md)
            self._description = self.create_publisher(String, ROBOT_DESCRIPTION,
                                                      description_qos())
            self._description.publish(String(data=rover.urdf))

        # raw: tag and values are read off the bytes (slipctl.ros.cdr)
        self.create_subscription(Float64MultiArray, WHEEL_TOPIC, self._on_wheels, 10,
                                 raw=True)
        self.create_subscription(Float64MultiArray, STEER_TOPIC, self._on_steering, 10,
                                 raw=True)
        self.get_logger().info(
            f"terrain {p['terrain']}, {p['contact']} contact, {p['physics_rate']:g} Hz physics, "
            f"{p['control_rate']:g} Hz control, mode {self._mode}, t_max {p['t_max']:g} N*m")

    # ----------------------------------------------------------------- parameters
    def _refuse_sim_time(self, params: list[Parameter]) -> SetParametersResult:
        for prm in params:
            if prm.name == "use_sim_time" and prm.value:
                return SetParametersResult(
                    successful=False,
                    reason="parameter 'use_sim_time' = True is not allowed: the bridge "
                           "publishes /clock and must run on wall time (use_sim_time false)")
        return SetParametersResult(successful=True)

    def _on_change(self, changed: dict[str, Any]) -> None:
        self._p.update(changed)
        if {"odom_noise_linear", "odom_noise_angular"} & changed.keys():
            self._noise.set_levels(self._p["odom_noise_linear"], self._p["odom_noise_angular"])
        if "mode" in changed:
            self._mode = str(changed["mode"]).lower()
            self._next_wall = None
        if "rate_factor" in changed:
            self._next_wall = None

    # ----------------------------------------------------------------- properties
    @property
    def world(self) -> SimWorld:
        """The simulated world (read it; do not step it yourself)."""
        if self._world is None:
            raise RuntimeError("sim_bridge: the world is closed")
        return self._world

    @property
    def sim_time(self) -> float:
        """Simulation time [s]."""
        return self.world.time

    @property
    def control_period(self) -> float:
        """Control period [s of sim time]."""
        return self._period

    @property
    def last_state(self) -> SimState | None:
        """The state published by the last :meth:`step_period` (None before the first)."""
        return self._last_state

    @property
    def counters(self) -> dict[str, int]:
        """``periods`` stepped, valid ``wheel_commands`` received, ``rejected`` commands,
        ``lockstep_timeouts``."""
        return {"periods": self._periods, "wheel_commands": self._wheel_count,
                "rejected": self._rejected, "late": self._late,
                "lockstep_timeouts": self._timeouts}

    @property
    def wheel_targets(self) -> np.ndarray:
        """Wheel velocity targets applied in the last period [rad/s], wheel_joints order."""
        return self._applied.copy()

    # ----------------------------------------------------------------- commands
    def _on_wheels(self, msg: Float64MultiArray | bytes) -> None:
        try:
            tag, values = decode_command(msg)
        except DomainError as exc:             # unreadable: refused, and so an answer
            self._rejected += 1
            self._answer_period()
            self._log.warn("refused-wheels", f"wheel command refused: {exc}; holding the "
                           "last valid command until it times out")
            return
        if tag is not None and tag not in (WATCHDOG, self._period_stamp):
            self._late += 1                  # the answer to another period: not ours
            self._log.warn("late", f"wheel command for another period (stamp {tag} ns, "
                           f"now {self._period_stamp} ns) ignored")
            return
        if tag != WATCHDOG:
            self._answer_period()             # refused or not, it answers the period
        try:
            cmd = command_vector(values, self.world.n_wheels, "wheel velocity command",
                                 float(self.world.rover.omega_max))
        except DomainError as exc:
            # the safe command: the last valid one until it is input_timeout old, then 0
            self._rejected += 1
            self._log.warn("refused-wheels", f"wheel command refused: {exc}; holding the "
                           "last valid command until it times out")
            return
        self._wheel_cmd = cmd
        self._wheel_rx_time = self.sim_time
        self._wheel_count += 1

    def _answer_period(self) -> None:
        self._answered = True
        if not self._answer.done():
            self._answer.set_result(True)

    def _on_steering(self, msg: Float64MultiArray | bytes) -> None:
        try:
            self._steer_cmd = command_vector(decode_command(msg)[1], self.world.n_steering,
                                             "steering command",
                                             float(self.world.rover.steering_limit))
        except DomainError as exc:
            self._rejected += 1
            self._log.warn("refused-steering", f"steering command refused: {exc}; holding "
                           f"{self._steer_cmd.tolist()!r}")

    def _apply_commands(self) -> None:
        world = self.world
        rx = self._wheel_rx_time
        fresh = rx is not None and world.time - rx <= self._p["input_timeout"] + 1e-12
        if fresh:
            omega = self._wheel_cmd
            self._stopped = False
        else:
            omega = np.zeros(self.world.n_wheels)
            if not self._stopped:
                age = world.time - rx if rx is not None else float("inf")
                self.get_logger().warn(
                    f"wheels stopped: last valid wheel command {age:.3f} s old "
                    f"(input_timeout {self._p['input_timeout']:g} s)")
            self._stopped = True
        # the world re-validates and re-sends a target to pybullet: only on a change
        if not np.array_equal(omega, self._applied):
            world.set_wheel_velocity_targets(omega)
            self._applied = np.array(omega, dtype=float)
        if not np.array_equal(self._steer_cmd, self._applied_steer):
            world.set_steering_targets(self._steer_cmd)
            self._applied_steer = np.array(self._steer_cmd, dtype=float)

    # ----------------------------------------------------------------- publishing
    def publish_state(self, state: SimState) -> None:
        """Publish one period's topics for ``state`` (:class:`StatePublishers`)."""
        noise = self._noise
        reading = noise.reading(state, self._period) if noise.active else None
        self._topics.publish(state, reading, truth=bool(self._p["publish_truth"]))

    # ----------------------------------------------------------------- the loop
    def _executor(self, executor: Executor | None) -> Executor:
        ex = executor or self.executor
        if ex is None:
            raise RuntimeError("sim_bridge: step_period needs an executor holding the node")
        return ex

    def _wait_lockstep(self, executor: Executor) -> None:
        timeout = float(self._p["lockstep_timeout"])
        deadline = time.monotonic() + timeout
        while not self._answered:
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                # the process may have stalled with the answer queued: take what is
                # queued before calling it a timeout
                for _ in range(DRAIN_SPINS):
                    executor.spin_once(timeout_sec=0.0)
                    if self._answered:
                        return
                self._timeouts += 1
                self._log.warn("lockstep-timeout",
                               f"lockstep: no wheel command within {timeout:g} s (wall) at "
                               f"sim time {self.sim_time:.3f} s; stepping on with the held "
                               "command")
                return
            # the executor takes the period's callbacks in one call until the answer
            # (a spin_once per callback costs ~4 us more each)
            executor.spin_until_future_complete(self._answer, timeout_sec=remaining)

    def _pace_realtime(self, executor: Executor) -> None:
        wall = self._period / float(self._p["rate_factor"])
        now = time.monotonic()
        if self._next_wall is None or self._next_wall < now - wall:
            if self._next_wall is not None:
                self._log.warn("realtime", "realtime: behind the wall clock; resynchronised")
            self._next_wall = now
        self._next_wall += wall
        while (remaining := self._next_wall - time.monotonic()) > 0.0:
            executor.spin_once(timeout_sec=remaining)

    def step_period(self, executor: Executor | None = None) -> SimState:
        """One control period: publish the current state, wait for (lockstep) or pace
        (realtime) the commands while spinning ``executor`` (default: the executor
        the node was added to), apply them and step the physics.

        Returns the state that was published (sim time before the step).
        """
        ex = self._executor(executor)
        state = self.world.state()
        self._last_state = state
        self._period_stamp = conv.sim_stamp_ns(state.time)
        self._answered = False
        self._answer = Future()
        self.publish_state(state)
        if self._mode == "lockstep":
            self._wait_lockstep(ex)
        else:
            self._pace_realtime(ex)
        self._apply_commands()
        self.world.step(self._n_steps)
        self._periods += 1
        return state

    def run(self, executor: Executor | None = None, duration: float | None = None) -> int:
        """Step periods until ``duration`` [s of sim time] has passed (None: the
        ``duration`` parameter; 0: forever) or the context shuts down.

        Returns the number of periods stepped.
        """
        ex = self._executor(executor)
        limit = float(self._p["duration"] if duration is None else duration)
        start_sim, start_wall, start_periods = self.sim_time, time.monotonic(), self._periods
        try:
            while self.context.ok():
                if limit > 0.0 and self.sim_time - start_sim >= limit - 1e-9:
                    break
                self.step_period(ex)
        finally:
            wall = time.monotonic() - start_wall
            sim = self.sim_time - start_sim
            if self.context.ok():
                self.get_logger().info(
                    f"{sim:.2f} s simulated in {wall:.2f} s of wall time "
                    f"(real-time factor {sim / max(wall, 1e-9):.1f}x), "
                    f"{self._timeouts} lockstep timeouts, {self._rejected} rejected commands")
        return self._periods - start_periods

    # ----------------------------------------------------------------- lifetime
    def destroy_node(self) -> None:
        """Close the world, then destroy the node."""
        if self._world is not None:
            self._world.close()
            self._world = None
        super().destroy_node()


def main(args: Sequence[str] | None = None) -> int:
    """``ros2 run slipctl sim_bridge [--ros-args ...]``: run until Ctrl-C or ``duration``.

    Returns 0 on a normal end, 2 on a parameter error (one line, no traceback).
    """
    def drive(executor: Executor, nodes: list[Node]) -> None:
        bridge = nodes[0]
        assert isinstance(bridge, SimBridgeNode)
        bridge.run(executor)

    return run_nodes([SimBridgeNode], args, spin=drive)


if __name__ == "__main__":
    sys.exit(main())
