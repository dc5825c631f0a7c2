"""One closed-loop run through the whole ROS graph, recorded to a bag.

In one process, on one EventsExecutor and a private ROS domain: the sim bridge
(lockstep), the four controller nodes (or, for the Fig. 7 runs, a fixed-ratio
wheel commander), the path follower and the recorder, all joined by real ROS
topics (Fast DDS), for El-Dorado II or the rover file of the run (its ``rover``).
Every node parameter comes from the params files of config/ plus the run's own
(:mod:`slipctl.experiments.engine.graph_params`).  The bridge drives the loop: each
control period it publishes the driver topics and waits for the wheel command the
graph computes from them.  The paper's metrics are then computed from the bag alone
(:func:`slipctl.bag.analysis.inspect.summary`), as they would be for a bag
from hardware; the simulator's truth (slip, wheel limits) is tracked beside it.
"""

from __future__ import annotations

import os
import socket
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.logging import LoggingSeverity, get_logger_level, set_logger_level
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray

from slipctl.core.errors import DomainError
from slipctl.experiments.engine.graph_params import NodeParams, graph_parameters, node_overrides
from slipctl.experiments.engine.result import RunMetrics, RunResult
from slipctl.experiments.engine.schedule import ScheduleCommander, SpeedSchedule
from slipctl.experiments.engine.spec import RunSpec
from slipctl.ros import topics
from slipctl.ros.convert import array_message, float_array
from slipctl.ros.entry import make_executor, settled_heap
from slipctl.ros.sim_clock import share_sim_clock

#: A wheel counts as at its limit from this share of omega_max or t_max.
LIMIT_SHARE = 0.98
GRAPH_NODES = ("sim_bridge", "recorder", "slip_estimator", "velocity_compensator",
               "inverse_kinematics", "wheel_command_mux", "path_follower", "ratio_commander",
               "slip_tracker", "speed_schedule")


class RunError(DomainError):
    """A run could not be set up: a refused parameter, an unknown override or soil."""


class RatioCommander(Node):
    """Fig. 7 runs: fixed wheel speeds, front = ratio x rear.

    ``front`` flags the front wheels in command order (default El-Dorado II's: wheels
    1 and 4 in front, 2 and 3 behind); ``n_steering`` zero steering angles go with each
    command (none for a rover without steering).  One command per /odom, so the
    lockstep bridge steps right away.  The slower group turns at ``omega_base``
    [rad/s], as in the paper's Table 2 where one pair stays at 200 RPM while the other
    speeds up.
    """

    def __init__(self, ratio: float, omega_base: float,
                 front: tuple[bool, ...] = (True, False, False, True), n_steering: int = 4,
                 **kwargs: Any) -> None:
        super().__init__("ratio_commander", **kwargs)
        fast = omega_base * max(ratio, 1.0)
        slow = omega_base / min(ratio, 1.0)
        self._cmd = float_array([fast if f else slow for f in front])
        self._zero = float_array([0.0] * n_steering) if n_steering else None
        self._pub = self.create_publisher(Float64MultiArray, "/wheel_velocity_controller/"
                                          "commands", 10)
        self._pub_steer = self.create_publisher(Float64MultiArray,
                                                "/steering_position_controller/commands", 10)
        self.create_subscription(Odometry, "/odom", self._on_odom, 10)

    def _on_odom(self, _msg: Odometry) -> None:
        if self._zero is not None:
            self._pub_steer.publish(self._zero)
        self._pub.publish(self._cmd)


def _ratio_layout(rover: str | None) -> dict[str, Any]:
    """The RatioCommander's ``front`` and ``n_steering`` for the run's rover: the
    wheels ahead of the wheels' mean x (base frame, zero joints) are the front ones."""
    if rover is None:
        return {}
    from slipctl.experiments.engine.rover import rover_model

    m = rover_model(rover)
    x = np.asarray(m.positions, dtype=float)[:, 0]
    return {"front": tuple(bool(v > x.mean()) for v in x),
            "n_steering": len(m.steering_joints)}


def _controller_nodes(spec: RunSpec, params: NodeParams, ctx: Context,
                      schedule: SpeedSchedule | None = None) -> list[Node]:
    from slipctl.nodes.inverse_kinematics import InverseKinematicsNode
    from slipctl.nodes.path_follower import PathFollowerNode
    from slipctl.nodes.slip_estimator import SlipEstimatorNode
    from slipctl.nodes.velocity_compensator import VelocityCompensatorNode
    from slipctl.nodes.wheel_command_mux import WheelCommandMuxNode

    if spec.method == "RATIO":
        return [RatioCommander(spec.ratio, spec.omega_base, **_ratio_layout(spec.rover),
                               context=ctx,
                               parameter_overrides=node_overrides(params, "ratio_commander"))]
    nodes: list[Node] = [
        cls(context=ctx, parameter_overrides=node_overrides(params, name))
        for name, cls in (("slip_estimator", SlipEstimatorNode),
                          ("velocity_compensator", VelocityCompensatorNode),
                          ("inverse_kinematics", InverseKinematicsNode),
                          ("wheel_command_mux", WheelCommandMuxNode))]
    if schedule is not None:
        nodes.append(ScheduleCommander(schedule, context=ctx, parameter_overrides=[
            Parameter("use_sim_time", value=True)]))
    else:
        nodes.append(PathFollowerNode(context=ctx, parameter_overrides=node_overrides(
            params, "path_follower")))
    return nodes


class _Tracker(Node):
    """The simulator's truth inside the metric window: slip, estimate error, limits."""

    def __init__(self, window: tuple[float, float], omega_max: float, t_max: float,
                 truth: Callable[[], Any], **kwargs: Any) -> None:
        super().__init__("slip_tracker", **kwargs)
        self._truth = truth                # the state the bridge published last
        self.errors: list[float] = []
        self.window = window
        self.limits = (LIMIT_SHARE * omega_max, LIMIT_SHARE * t_max)
        self.x = 0.0
        self.slip_sum, self.periods, self.at_omega, self.at_torque = 0.0, 0, 0, 0
        # the true slip straight from the bridge's state, not through /sim/slip
        self.create_subscription(Float64MultiArray, "/slip_estimator/slip", self._on_est,
                                 10, raw=True)

    def inside(self) -> bool:
        """The body is inside the metric window."""
        return self.window[0] <= self.x <= self.window[1]

    def _on_est(self, msg: bytes) -> None:
        state = self._truth()
        if state is not None and self.inside():
            try:
                estimate = array_message(msg)[1]
            except DomainError:
                return
            self.errors.extend(abs(a - b) for a, b in zip(estimate, state.wheels.slip,
                                                          strict=False))

    def period(self, omega: np.ndarray, torque: np.ndarray, slip: np.ndarray) -> None:
        """Count one control period (wheel speeds [rad/s], motor torques [N*m], true
        slips [-])."""
        if not self.inside():
            return
        self.slip_sum += float(np.mean(slip))
        self.periods += 1
        self.at_omega += bool(np.any(np.abs(omega) >= self.limits[0]))
        self.at_torque += bool(np.any(np.abs(torque) >= self.limits[1]))

    def measured(self) -> dict[str, Any]:
        """The tracked metrics (None when the window was never entered)."""
        n = self.periods
        return {"slip_mae": (sum(self.errors) / len(self.errors)) if self.errors else None,
                "true_slip_mean": self.slip_sum / n if n else None,
                "omega_limit_fraction": self.at_omega / n if n else None,
                "torque_limit_fraction": self.at_torque / n if n else None}


@dataclass
class _Loop:
    """What the stepping loop ended with."""

    status: str = "time_limit"
    x: float = 0.0
    sim_time: float = 0.0
    timeouts: int = 0
    periods: int = 0


@contextmanager
def _node_logging(verbose: bool) -> Iterator[None]:
    """INFO lines of the graph's nodes (recorder subscriptions...) only when verbose.

    Logger levels are global to the process: the previous ones come back afterwards,
    so other nodes of the process log as before."""
    before = {name: get_logger_level(name) for name in GRAPH_NODES}
    level = LoggingSeverity.INFO if verbose else LoggingSeverity.WARN
    for name in GRAPH_NODES:
        set_logger_level(name, level)
    try:
        yield
    finally:
        for name, old in before.items():
            set_logger_level(name, old)


def run_closed_loop(spec: RunSpec, *, progress: Callable[[str], None] | None = None,
                    progress_every: float = 2.0, verbose: bool = False,
                    schedule: SpeedSchedule | None = None) -> RunResult:
    """Run ``spec`` to its end and return the result with metrics from its bag.

    ``schedule``: v_d steps over time (:class:`SpeedSchedule`) from a
    :class:`ScheduleCommander` in place of the path follower (``spec.v_d`` is then only
    checked against the rover's top speed: give the schedule's largest).

    Raises RunError when a node refuses its parameters, an override names no
    parameter of its node, the soil is unknown, the rover file is bad or v_d is above
    the rover's top speed (before anything starts).
    """
    from slipctl.core.rover.rover_file import RoverFileError
    from slipctl.core.rover.top_speed import SpeedError
    from slipctl.core.validation import ParameterError
    from slipctl.experiments.engine.rover import refuse_unreachable
    from slipctl.experiments.engine.soil import run_config
    from slipctl.ros.paramspec import NodeParameterError

    bag = Path(spec.bag) if spec.bag else Path(
        os.environ.get("TMPDIR", "/tmp")) / f"slipctl_{os.getpid()}_{spec.label}.mcap"
    bag.parent.mkdir(parents=True, exist_ok=True)
    if bag.exists():
        bag.unlink()
    t_wall0 = time.monotonic()
    try:
        if spec.method != "RATIO":                 # a v_d the rover cannot reach
            refuse_unreachable([(spec.v_d, spec.rover)])
        with _node_logging(verbose), run_config(spec.soil, spec.rover) as (config, rover):
            params = graph_parameters(spec, config, rover)
            loop, tracker = _run_graph(spec, params, bag, progress, progress_every, t_wall0,
                                       schedule)
    except (NodeParameterError, ParameterError, RoverFileError, SpeedError) as exc:
        raise RunError(str(exc)) from exc
    wall_time = time.monotonic() - t_wall0
    metrics, error = _metrics(bag, spec, tracker)
    result = RunResult(spec=spec, status=loop.status, error=error, metrics=metrics,
                       sim_time=loop.sim_time, wall_time=wall_time, final_x=loop.x,
                       bag=str(bag) if spec.bag else None, host=socket.gethostname(),
                       lockstep_timeouts=loop.timeouts, periods=loop.periods)
    if progress is not None:
        progress(f"[{spec.label}] {loop.status}: x = {loop.x:.2f} m at sim t = "
                 f"{loop.sim_time:.1f} s ({result.real_time_factor:.1f}x real time)")
    if not spec.bag:
        bag.unlink(missing_ok=True)
    return result


def _metrics(bag: Path, spec: RunSpec, tracker: _Tracker) -> tuple[RunMetrics, str | None]:
    from slipctl.bag.analysis.inspect import summary
    from slipctl.bag.container.reader import BagReader
    from slipctl.core.errors import DomainError
    from slipctl.experiments.engine.rover import bag_inputs

    tracked = tracker.measured()
    try:
        with BagReader(bag) as reader:
            return RunMetrics.from_summary(
                summary(reader, spec.x_from, spec.x_to, inputs=bag_inputs(spec.rover)),
                **tracked), None
    except (DomainError, OSError) as exc:
        return RunMetrics(**tracked), f"no metrics from the bag: {exc}"


def _run_graph(spec: RunSpec, params: NodeParams, bag: Path,
               progress: Callable[[str], None] | None, progress_every: float,
               t_wall0: float, schedule: SpeedSchedule | None = None
               ) -> tuple[_Loop, _Tracker]:
    """Build the graph in a fresh context on ``spec.domain_id``, step it to the end."""
    from sim_bridge.node import SimBridgeNode
    from slipctl.nodes.recorder import Recorder

    ctx = Context()
    rclpy.init(context=ctx, domain_id=spec.domain_id)
    nodes: list[Node] = []
    ex = make_executor("events", context=ctx)
    loop = _Loop(x=spec.start_x)
    try:
        bridge = SimBridgeNode(context=ctx,
                               parameter_overrides=node_overrides(params, "sim_bridge"))
        nodes.append(bridge)
        recorder = Recorder(context=ctx, parameter_overrides=[
            *node_overrides(params, "recorder"), Parameter("output", value=str(bag))])
        nodes.append(recorder)
        nodes.extend(_controller_nodes(spec, params, ctx, schedule))
        _check_overrides(spec, nodes)
        mux = params.get("wheel_command_mux", {})
        tracker = _Tracker((spec.x_from, spec.x_to),
                           float(mux.get("omega_max", bridge.world.rover.omega_max)),
                           float(bridge.get_parameter("t_max").value),
                           truth=lambda: bridge.last_state, context=ctx)
        nodes.append(tracker)
        share_sim_clock(nodes)             # one /clock delivery a period, not seven
        for n in nodes:
            ex.add_node(n)
        _settle(ex, bridge, recorder)
        wheels = [bridge.world.state().joint_names.index(j)
                  for j in bridge.world.rover.wheel_joints]
        with settled_heap():          # no full collection of the graph mid-run
            _step(spec, bridge, ex, tracker, wheels, loop,
                  _ProgressLines(spec, progress, progress_every, t_wall0))
        loop.sim_time = float(bridge.sim_time)
        loop.timeouts = int(bridge.counters.get("lockstep_timeouts", 0))
        loop.periods = int(bridge.counters.get("periods", 0))
    finally:
        for n in reversed(nodes):
            ex.remove_node(n)
            n.destroy_node()          # the recorder closes its bag here
        ex.shutdown()
        rclpy.shutdown(context=ctx)
    return loop, tracker


#: Longest wait [s] for the graph's endpoints to match before the first period.
SETTLE_TIMEOUT = 5.0


def _settle(ex: Any, bridge: Any, recorder: Any) -> None:
    """Spin until discovery has matched the graph: every topic the recorder records is
    subscribed, and the driver and command topics have their controller subscribers,
    so the first period is recorded and answered (a fixed 1 s wait cost every run 1 s).

    The counts stop changing once the in-process endpoints have all met; the wait
    ends when they have been steady for 0.1 s (at most :data:`SETTLE_TIMEOUT`).
    """
    def counts() -> tuple[int, ...]:
        recorder.discover()
        return tuple(bridge.count_subscribers(t) for t in (
            topics.ODOM, topics.JOINT_STATES, topics.CLOCK)) + tuple(
            bridge.count_publishers(t) for t in (topics.WHEEL_COMMANDS,
                                                 topics.STEERING_COMMANDS)) + (
            len(recorder.recording()),)

    deadline = time.monotonic() + SETTLE_TIMEOUT
    last, since = counts(), time.monotonic()
    while time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.01)
        now = counts()
        if now != last:
            last, since = now, time.monotonic()
        elif time.monotonic() - since >= 0.1 and all(last[:5]):
            return


class _ProgressLines:
    """The stepping loop's progress: one line through ``say`` every ``every`` [s of wall
    time] at most (``say`` None: none), with the real-time factor since ``t_wall0`` [s]."""

    def __init__(self, spec: RunSpec, say: Callable[[str], None] | None, every: float,
                 t_wall0: float) -> None:
        self._label, self._x_end = spec.label, spec.x_end
        self._say, self._every, self._t_wall0 = say, every, t_wall0
        self._last = time.monotonic()

    def period(self, x: float, sim_time: float) -> None:
        """A period stepped: the body at ``x`` [m] at ``sim_time`` [s]."""
        if self._say is None or time.monotonic() - self._last < self._every:
            return
        self._last = time.monotonic()
        wall = self._last - self._t_wall0
        self._say(f"[{self._label}] x = {x:5.2f} m of {self._x_end:g}, sim t = "
                  f"{sim_time:5.1f} s, {sim_time / max(wall, 1e-9):4.1f}x real time")


def _step(spec: RunSpec, bridge: Any, ex: Any, tracker: _Tracker, wheels: list[int],
          loop: _Loop, progress: _ProgressLines) -> None:
    best_x, best_t = spec.start_x, 0.0
    while True:
        st = bridge.step_period(ex)
        loop.x = float(st.position[0])
        tracker.x = loop.x
        tracker.period(st.joint_velocity[wheels], st.joint_effort[wheels], st.wheels.slip)
        if loop.x >= spec.x_end:
            loop.status = "ok"
            return
        if loop.x > best_x + 0.01:
            best_x, best_t = loop.x, st.time
        if st.time - best_t > 10.0:
            loop.status = "stuck"
            return
        if st.time >= spec.t_limit:
            return
        progress.period(loop.x, st.time)


def _check_overrides(spec: RunSpec, nodes: list[Node]) -> None:
    """Refuse an override that names no node of the graph or no parameter of its node."""
    by_name = {n.get_name(): n for n in nodes}
    for key, _ in spec.overrides:
        node, param = key.split(".")
        if node not in by_name:
            raise RunError(f"override {key!r}: the graph has no node {node!r} (nodes: "
                           f"{', '.join(sorted(by_name))})")
        if not by_name[node].has_parameter(param):
            raise RunError(f"override {key!r}: node {node!r} has no parameter {param!r}")


def stderr_progress(line: str) -> None:
    """Progress printer for the command line."""
    print(line, file=sys.stderr, flush=True)
