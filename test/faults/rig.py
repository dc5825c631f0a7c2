"""A stand-in for a real rover driver (not the sim bridge) and the controller under test.

:class:`FakeRover` publishes what a hand-written ros2_control driver of another
rover might: joint states split over two messages (wheels; steering + rockers +
joints the controller does not know), joints in another order, 50 Hz joint states,
20 Hz odometry stamped ``latency`` seconds behind the encoders, an IMU only if asked,
no ``/clock`` unless asked.  It closes the loop with a plain kinematic model: the
body speed follows ``(1 - slip) * r_s * mean(omega)`` of the wheel commands it
received with a first-order lag ``tau`` (the wheels turn at the command).
Each outgoing message passes through ``tamper`` hooks, so a test can corrupt any
field of any message.  Every wheel command received is recorded with its steady
receive time and tag.

:class:`Controller` runs the four controller nodes and a constant ``/cmd_vel``
source on one executor with the rover, the way ``ros2 run slipctl controller``
would beside a driver.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray

from slipctl.core.rover.driven import steering_limits
from slipctl.core.rover.rover_file import default_rover
from slipctl.core.rover.top_speed import wheel_speed_limit
from slipctl.nodes.controller import CONTROLLER_NODES
from slipctl.ros import topics
from slipctl.ros.convert import command_tag, time_from_ns
from slipctl.ros.entry import make_executor
from slipctl.ros.freshness import clock_qos

ROVER = default_rover()
R_S = ROVER.wheel.r_s
#: El-Dorado II's wheel speed limit [rad/s] (its URDF's, the mux's omega_max).
OMEGA_MAX = wheel_speed_limit(ROVER)
#: El-Dorado II's steering limit [rad] (its URDF's steering travel).
STEERING_LIMIT = min(steering_limits(ROVER))
#: The rover's joints in the driver's own order, with two the controller never uses.
DRIVER_WHEELS = [ROVER.wheel_joints[i] for i in (2, 0, 3, 1)]
DRIVER_OTHERS = [*reversed(ROVER.steering_joints), "mast_pan_joint",
                 *ROVER.roles.passive_joints, "arm_joint"]

Tamper = Callable[[Any], Any | None]
#: Proportional gain of the rig's compensator (k_d = 0).
KP = 2.0


@dataclass
class Received:
    """A wheel command as the driver got it."""

    t: float                 # steady receive time [s]
    data: list[float]
    tag: int | None


@dataclass
class FakeRover:
    """The stand-in driver (see the module docstring); call :meth:`attach` to start."""

    node: Node
    odom_rate: float = 20.0
    joint_rate: float = 50.0
    latency: float = 0.05
    slip: float = 0.1
    tau: float = 0.2
    split: bool = True
    imu: bool = False
    sim_clock: bool = False          # publish /clock (then stamps are its sim time)
    tamper: dict[str, Tamper] = field(default_factory=dict)
    commands: list[Received] = field(default_factory=list)
    alive: bool = True
    clock_frozen: bool = False
    #: simulated time stands still: /clock repeats its last value and the sensors keep
    #: coming stamped with it (a paused simulator that still publishes)
    time_still: bool = False

    def attach(self) -> FakeRover:
        n = self.node
        self._pub_js = n.create_publisher(JointState, topics.JOINT_STATES, 10)
        self._pub_odom = n.create_publisher(Odometry, topics.ODOM, 10)
        self._pub_imu = n.create_publisher(Imu, topics.IMU, 10)
        # a simulator's /clock with a DDS liveliness lease, as the sim bridge offers it
        self._pub_clock = n.create_publisher(Clock, topics.CLOCK, clock_qos())
        n.create_subscription(Float64MultiArray, topics.WHEEL_COMMANDS, self._on_cmd, 10)
        self.x = 0.0
        self.v = 0.0
        self.omega = np.zeros(4)
        self._past: list[tuple[int, float, float]] = []     # (stamp ns, x, v)
        self._t0 = time.monotonic()
        self.sim_time_ns = 0
        self.sim_offset = 0.0
        self._last_step = time.monotonic()
        n.create_timer(1.0 / self.joint_rate, self._joints)
        n.create_timer(1.0 / self.odom_rate, self._odom)
        n.create_timer(0.01, self._step)
        return self

    # ------------------------------------------------------------------ model
    def _step(self) -> None:
        now = time.monotonic()
        dt, self._last_step = now - self._last_step, now
        if not self.alive:
            return
        target = (1.0 - self.slip) * R_S * float(np.mean(self.omega))
        self.v += (target - self.v) * (1.0 - math.exp(-dt / self.tau))
        self.x += self.v * dt
        self._past.append((self._stamp_ns(), self.x, self.v))
        del self._past[:-100]
        if self.sim_clock:
            # sensors keep their own time base; a frozen /clock just stops being sent
            if not self.time_still:
                self.sim_time_ns += round(dt * 1e9)
            if not self.clock_frozen:
                self._send("clock", self._pub_clock,
                           Clock(clock=time_from_ns(self.sim_time_ns)))

    @property
    def speed(self) -> float:
        """Body speed the model moves at [m/s]."""
        return self.v

    @property
    def settled_speed(self) -> float:
        """Median body speed [m/s] over the last 100 model steps (about 1 s): robust to
        one late period on a loaded machine, as the tests' settled slips are."""
        return float(np.median([v for _, _, v in self._past])) if self._past else self.v

    def _stamp_ns(self, lag: float = 0.0) -> int:
        if self.sim_clock:
            return max(self.sim_time_ns - round(lag * 1e9), 0)
        return self.node.get_clock().now().nanoseconds - round(lag * 1e9)

    def _send(self, key: str, pub: Any, msg: Any) -> None:
        hook = self.tamper.get(key)
        if hook is not None:
            msg = hook(msg)
        if msg is not None:
            pub.publish(msg)

    def _joints(self) -> None:
        if not self.alive:
            return
        stamp = time_from_ns(self._stamp_ns())
        w = {n: float(self.omega[i]) for i, n in enumerate(ROVER.wheel_joints)}
        wheels = JointState()
        wheels.header.stamp = stamp
        wheels.name = list(DRIVER_WHEELS)
        wheels.position = [0.0] * 4
        wheels.velocity = [w[n] for n in DRIVER_WHEELS]
        wheels.effort = [0.5] * 4
        others = JointState()
        others.header.stamp = stamp
        others.name = list(DRIVER_OTHERS)
        others.position = [0.0] * len(DRIVER_OTHERS)
        others.velocity = [0.0] * len(DRIVER_OTHERS)
        if self.split:
            self._send("joints", self._pub_js, wheels)
            self._send("joints_other", self._pub_js, others)
        else:
            both = JointState()
            both.header.stamp = stamp
            both.name = wheels.name + others.name
            both.position = list(wheels.position) + list(others.position)
            both.velocity = list(wheels.velocity) + list(others.velocity)
            self._send("joints", self._pub_js, both)

    def _odom(self) -> None:
        if not self.alive:
            return
        stamp = self._stamp_ns(self.latency)
        # the pose and twist of the stamp's instant (the camera frame's time)
        _, x, v = min(self._past, key=lambda e: abs(e[0] - stamp), default=(0, 0.0, 0.0))
        o = Odometry()
        o.header.stamp = time_from_ns(stamp)
        o.header.frame_id, o.child_frame_id = "odom", "base_link"
        o.pose.pose.position.x = x
        o.pose.pose.orientation.w = 1.0
        o.twist.twist.linear.x = v
        self._send("odom", self._pub_odom, o)
        if self.imu:
            m = Imu()
            m.header.stamp = o.header.stamp
            m.orientation.w = 1.0
            self._send("imu", self._pub_imu, m)

    def _on_cmd(self, msg: Float64MultiArray) -> None:
        data = [float(v) for v in msg.data]
        self.commands.append(Received(time.monotonic(), data, command_tag(msg)))
        if len(data) == 4 and all(math.isfinite(v) for v in data):
            self.omega = np.asarray(data)

    def kill(self) -> None:
        """Die as a killed process would: nothing more published, the publishers gone
        (so their DDS liveliness is lost)."""
        self.alive = False
        for pub in (self._pub_js, self._pub_odom, self._pub_imu, self._pub_clock):
            self.node.destroy_publisher(pub)

    def commands_after(self, t: float) -> list[Received]:
        """Commands received after steady time ``t``."""
        return [c for c in self.commands if c.t > t]


class CmdSource:
    """Publishes a constant ``/cmd_vel`` at 20 Hz (a stand-in for Nav2)."""

    def __init__(self, node: Node, v: float = 0.2, yaw_rate: float = 0.0) -> None:
        self.v, self.yaw_rate = v, yaw_rate
        self.tamper: Tamper | None = None
        self.sent: list[tuple[float, float, float]] = []     # (steady time [s], v, yaw rate)
        self._pub = node.create_publisher(Twist, topics.CMD_VEL, 10)
        node.create_timer(0.05, self._tick)

    def _tick(self) -> None:
        t = Twist()
        t.linear.x, t.angular.z = self.v, self.yaw_rate
        if self.tamper is not None:
            t = self.tamper(t)
        if t is not None:
            self._pub.publish(t)
            self.sent.append((time.monotonic(), float(t.linear.x), float(t.angular.z)))


@dataclass
class Controller:
    """The controller nodes, a /cmd_vel source and a fake rover on one executor."""

    ex: Executor
    nodes: list[Node]
    rover: FakeRover
    cmd: CmdSource

    def node(self, name: str) -> Node:
        """The controller node called ``name``."""
        return next(n for n in self.nodes if n.get_name() == name)

    def spin(self, seconds: float) -> None:
        """Spin for ``seconds`` of wall time (exceptions from callbacks propagate)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.01)


@contextmanager
def controller(ctx: Context, *, sim_time: bool = False,
               params: dict[str, list[Parameter]] | None = None,
               **rover_kw: Any) -> Iterator[Controller]:
    """The rig, with per-node parameter overrides ``params`` (node name -> list).

    The compensator runs with ``kp = 2, kd = 0`` (:data:`KP`): the paper's gains
    (tuned for 100 Hz odometry without latency) oscillate on 20 Hz odometry that
    lags 50 ms, which would blur what these tests look at; a real rover retunes them.
    """
    params = {"velocity_compensator": [Parameter("kp", value=KP), Parameter("kd", value=0.0)],
              **(params or {})}
    base = [Parameter("use_sim_time", value=sim_time)]
    nodes = [cls(context=ctx, parameter_overrides=base + params.get(cls_name(cls), []))
             for cls in CONTROLLER_NODES]
    driver = Node("fake_rover", context=ctx)
    rover = FakeRover(driver, sim_clock=sim_time, **rover_kw).attach()
    cmd = CmdSource(driver)
    ex = make_executor("events", context=ctx)
    for n in (*nodes, driver):
        ex.add_node(n)
    rig = Controller(ex, nodes, rover, cmd)
    try:
        yield rig
    finally:
        ex.shutdown()
        for n in (*nodes, driver):
            n.destroy_node()


def cls_name(cls: type) -> str:
    """The ROS node name of a controller node class."""
    return {"SlipEstimatorNode": "slip_estimator",
            "InverseKinematicsNode": "inverse_kinematics",
            "VelocityCompensatorNode": "velocity_compensator",
            "WheelCommandMuxNode": "wheel_command_mux"}[cls.__name__]


def assert_commands_safe(cmds: list[Received], omega_max: float = OMEGA_MAX) -> None:
    """Every command has 4 finite entries within the wheel speed limit."""
    for c in cmds:
        assert len(c.data) == 4, c
        assert all(math.isfinite(v) and abs(v) <= omega_max + 1e-9 for v in c.data), c
