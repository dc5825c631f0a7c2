"""The whole controller graph on any rover (issue: any rover from its URDF, items 3-4).

The four controller nodes and the simulated driver in lockstep, in one process, for
the shipped six-wheel rocker-bogie (four steered corners) and the four-wheel skid-steer:
the rover given to every node (``-p rover:=NAME``) or, to the controller, only by the
driver's ``/robot_description``; straight runs and turns on flat ground; and a rover
file whose joints differ from the driver's, which must never drive.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from sim_bridge.node import SimBridgeNode
from slipctl.core.control.modes import TargetSet
from slipctl.core.control.pid import curvature_yaw_rate
from slipctl.core.inputs.joints import joint_mismatch
from slipctl.core.rover.driven import DrivenRover
from slipctl.core.rover.locate import rover_file_path
from slipctl.core.rover.rover_file import load_rover_file
from slipctl.nodes.controller import CONTROLLER_NODES
from slipctl.nodes.inverse_kinematics import InverseKinematicsNode
from slipctl.nodes.wheel_command_mux import WheelCommandMuxNode
from slipctl.ros import topics
from slipctl.ros.convert import decode_targets, encode_targets, make_twist_stamped
from slipctl.ros.entry import local_graph, make_executor

SIM_TIME = [Parameter("use_sim_time", value=True)]


@dataclass
class Graph:
    """The simulated rover, the controller and a probe that drives and records it."""

    bridge: SimBridgeNode
    ex: Any
    wheels: list[list[float]] = field(default_factory=list)
    steering: list[list[float]] = field(default_factory=list)
    yaw_rates: list[float] = field(default_factory=list)
    speeds: list[float] = field(default_factory=list)


@contextmanager
def graph(rover: str, *, by_description: bool, v: float, yaw_rate: float,
          ik: tuple[Parameter, ...] = (), comp: tuple[Parameter, ...] = (),
          mux: tuple[Parameter, ...] = ()) -> Iterator[Graph]:
    with local_graph() as (c, ex, nodes):
        bridge = SimBridgeNode(context=c, parameter_overrides=[
            Parameter("rover", value=rover), Parameter("mode", value="lockstep"),
            Parameter("lockstep_timeout", value=10.0)])
        nodes.append(bridge)
        mine = [] if by_description else [Parameter("rover", value=rover)]
        for cls in CONTROLLER_NODES:
            extra = [Parameter("trigger", value="cmd_vel"), *comp] if cls.__name__.startswith(
                "Velocity") else []
            own = [] if cls.__name__.startswith("Velocity") else mine
            if cls.__name__.startswith("Inverse"):
                own = [*own, *ik]
            if cls.__name__.startswith("WheelCommand"):
                own = [*own, *mux]
            nodes.append(cls(context=c, parameter_overrides=[*SIM_TIME, *own, *extra]))
        probe = Node("probe", context=c)
        nodes.append(probe)
        g = Graph(bridge, ex)
        cmd = probe.create_publisher(Twist, topics.CMD_VEL, 10)
        twist = Twist()
        twist.linear.x, twist.angular.z = v, yaw_rate

        def on_odom(msg: Odometry) -> None:          # a path follower's command a period
            cmd.publish(twist)
            g.yaw_rates.append(msg.twist.twist.angular.z)
            g.speeds.append(msg.twist.twist.linear.x)

        probe.create_subscription(Odometry, topics.ODOM, on_odom, 10)
        probe.create_subscription(Float64MultiArray, topics.WHEEL_COMMANDS,
                                  lambda m: g.wheels.append(list(m.data)), 100)
        probe.create_subscription(Float64MultiArray, topics.STEERING_COMMANDS,
                                  lambda m: g.steering.append(list(m.data)), 100)
        for n in nodes:
            ex.add_node(n)
        # discovery and, by /robot_description, every controller node on the rover (a
        # cold machine's discovery can take seconds): at most 20 s
        controllers = nodes[1:-1]
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.01)
            if all(getattr(n, "_rover", None) or getattr(n, "_driven", None)
                   for n in controllers if not n.get_name().startswith("velocity")):
                break
        for _ in range(20):
            ex.spin_once(timeout_sec=0.01)
        # before the description the mux held the preset's four wheels at zero: what it
        # commands from here on is what the tests look at
        g.wheels.clear()
        g.steering.clear()
        yield g


def run(g: Graph, seconds: float) -> None:
    for _ in range(round(seconds / g.bridge.control_period)):
        g.bridge.step_period(g.ex)


@pytest.mark.parametrize(("rover", "by_description"), [
    ("rocker_bogie6", False), ("rocker_bogie6", True), ("skid4", False), ("skid4", True)])
@pytest.mark.slow
def test_the_controller_drives_any_rover_straight(rover: str, by_description: bool) -> None:
    v_d = 0.1
    with graph(rover, by_description=by_description, v=v_d, yaw_rate=0.0) as g:
        run(g, 5.0)
        n_w, n_s = g.bridge.world.n_wheels, g.bridge.world.n_steering
    # every wheel command has one value per wheel of this rover, every steering
    # command one per steered wheel; a skid-steer gets none
    assert g.wheels and {len(w) for w in g.wheels} == {n_w}
    assert {len(s) for s in g.steering} <= {n_s}
    if n_s == 0:
        assert g.steering == []
    else:
        # straight on flat ground: every steering angle near 0
        assert np.max(np.abs(g.steering[-50:])) < 0.05
    # M3 (the default) holds the body speed: the last 2 s within 5 % of v_d (the PID
    # compensates the slip on flat ground; odometry here is noise-free)
    speed = float(np.mean(g.speeds[-200:]))
    assert speed == pytest.approx(v_d, rel=0.05)


@pytest.mark.slow
@pytest.mark.parametrize("rover", ["rocker_bogie6", "skid4"])
def test_the_controller_turns_any_rover(rover: str) -> None:
    v_d, yaw_d = 0.1, 0.2            # a 0.5 m radius turn to the left
    # keep_curvature: the compensated command keeps the radius (the yaw rate scaled by
    # v_c / v_d as the speed is); without it the slip makes the turn ~20 % wider
    with graph(rover, by_description=False, v=v_d, yaw_rate=yaw_d,
               comp=(Parameter("keep_curvature", value=True),)) as g:
        run(g, 6.0)
        n_s = g.bridge.world.n_steering
        left = [i for i, p in enumerate(g.bridge.world.rover.wheel_offsets) if p[1] > 0]
    w = np.array(g.wheels[-100:])
    right = [i for i in range(w.shape[1]) if i not in left]
    # a left turn: the outer (right) wheels turn faster than the inner (left) ones; for
    # the skid-steer that difference is all the turning there is (no steering command)
    assert np.mean(w[:, right]) > np.mean(w[:, left]) * 1.2
    if n_s == 0:
        assert g.steering == []
    yaw = float(np.mean(g.yaw_rates[-200:]))
    # the steered rocker-bogie follows Eq. 18's geometry: the yaw rate within 5 %
    # (measured 0.196 rad/s).  The skid-steer turns by skidding, which the rigid-body
    # Eq. 14 does not model: on this soil it turns the right way at about a third of
    # the rate (measured 0.07 rad/s; docs/rovers.md, "Skid-steer turning")
    if n_s:
        assert yaw == pytest.approx(yaw_d, rel=0.05)
    else:
        assert 0.2 * yaw_d < yaw < yaw_d


#: skid4's effective track by curvature, from ``slipctl rover calibrate`` of a
#: closed-loop run of the simulated skid4 (M3 at 0.1 m/s, the yaw command held 5 s at
#: each of 0.1, 0.2, 0.4, 0.5, 0.6, 0.8 rad/s; docs/rovers.md, "Skid-steer turning").
SKID4_TRACKS = ("{0.3743: 1.5453, 0.6036: 1.9545, 0.8004: 3.1031, 0.8504: 3.7534, "
                "0.8876: 4.443, 0.942: 5.9416}")


@pytest.mark.slow
def test_a_calibrated_skid_steer_turns_at_the_commanded_rate(tmp_path: Path) -> None:
    src = rover_file_path("skid4")
    (tmp_path / "skid4.urdf").write_text((src.parent / "skid4.urdf").read_text())
    path = tmp_path / "skid4_calibrated.yaml"
    path.write_text(src.read_text() + f"  effective_track_by_curvature: {SKID4_TRACKS}\n")
    v_d, yaw_d = 0.1, 0.06            # 0.6 1/m: the table's 1.9545 m, a gain of 3.42
    with graph(str(path), by_description=False, v=v_d, yaw_rate=yaw_d) as g:
        run(g, 6.0)
    yaw, speed = float(np.mean(g.yaw_rates[-200:])), float(np.mean(g.speeds[-200:]))
    # the yaw rate within 5 % (measured 0.0591 rad/s; the plain Eq. 14 gives 0.0236),
    # and M3 holds the speed within 5 % (measured 0.0967 m/s)
    assert yaw == pytest.approx(yaw_d, rel=0.05)
    assert speed == pytest.approx(v_d, rel=0.05)


@pytest.mark.slow
def test_keep_curvature_holds_a_saturated_skid_steer_on_its_turn() -> None:
    # M2 (the wheels are Eq. 14's for the command) at 0.2 m/s, 0.4 rad/s: the wheels
    # ask 0.2 -+ 0.4 * 0.2854 m/s, 0.497 and 1.820 rad/s (r_s 0.1726 m), a ratio of
    # 3.66; omega_max 1.2 rad/s saturates the outer ones
    def turn(**mux: object) -> tuple[float, np.ndarray]:
        params = tuple(Parameter(k, value=v) for k, v in {"method": "M2", **mux}.items())
        with graph("skid4", by_description=False, v=0.2, yaw_rate=0.4, mux=params) as g:
            run(g, 4.0)
        # the body's curvature |yaw / v| over the last 2 s, and the wheel commands
        kappa = float(np.mean(g.yaw_rates[-200:]) / np.mean(g.speeds[-200:]))
        return kappa, np.mean(np.array(g.wheels[-100:]), axis=0)

    free, w_free = turn()
    kept, w_kept = turn(omega_max=1.2, keep_curvature=True)
    clipped, w_clipped = turn(omega_max=1.2, keep_curvature=False)
    ratio = (0.2 + 0.4 * 0.2854) / (0.2 - 0.4 * 0.2854)
    assert np.max(w_free) / np.min(w_free) == pytest.approx(ratio, rel=0.01)
    # kept: every wheel scaled by 1.2 / 1.82, the ratio the same, and the body on the
    # same curvature, only slower (measured 0.745 and 0.745 1/m)
    assert np.max(w_kept) == pytest.approx(1.2, rel=1e-6)
    assert np.max(w_kept) / np.min(w_kept) == pytest.approx(ratio, rel=0.01)
    assert kept == pytest.approx(free, rel=0.05)
    # clipped per wheel: the outer wheels lose 0.62 rad/s, the inner ones nothing, a
    # ratio of 2.41: the turn widens (measured 0.583 1/m, 22 % less)
    assert np.max(w_clipped) / np.min(w_clipped) == pytest.approx(1.2 / 0.497, rel=0.02)
    assert clipped < 0.9 * free


def test_joint_mismatch_names_missing_and_unexpected_joints() -> None:
    text = joint_mismatch(("wheel_fl_joint", "rocker_l_joint"),
                          ("wheel_fl_joint", "wheel_1_joint", "arm_joint"), ("arm_joint",))
    # rocker_l_joint is missing; wheel_1_joint is unexpected; arm_joint is the rover's own
    assert text == "missing joints ['rocker_l_joint'], unexpected joints ['wheel_1_joint']"
    assert joint_mismatch(("a",), ("a", "b")) == ""


def test_a_rover_file_that_does_not_fit_the_driver_never_drives() -> None:
    # the six-wheel rover file given to an inverse kinematics that receives El-Dorado
    # II's joint states: every target message is marked not ok (the mux then stops)
    c = Context()
    rclpy.init(context=c)
    try:
        ik = InverseKinematicsNode(context=c, parameter_overrides=[
            Parameter("rover", value="rocker_bogie6")])
        probe = Node("probe", context=c)
        targets: list[Any] = []
        probe.create_subscription(Float64MultiArray, topics.WHEEL_TARGETS,
                                  lambda m: targets.append(decode_targets(m, 6, 4)), 10)
        js = probe.create_publisher(JointState, topics.JOINT_STATES, 10)
        odom = probe.create_publisher(Odometry, topics.ODOM, 10)
        comp = probe.create_publisher(type(make_twist_stamped(0.1, 0.0, 0)),
                                      topics.CMD_VEL_COMPENSATED, 10)
        ex = make_executor("events", context=c)
        ex.add_node(ik)
        ex.add_node(probe)
        names = ["rocker_left_joint", "rocker_right_joint", *[f"steering_{i}_joint"
                                                              for i in range(1, 5)],
                 *[f"wheel_{i}_joint" for i in range(1, 5)]]
        for _ in range(20):
            now = ik.get_clock().now()
            stamp_ns = now.nanoseconds
            m = JointState(name=names, position=[0.0] * 10, velocity=[0.0] * 10)
            m.header.stamp = now.to_msg()
            js.publish(m)
            o = Odometry()
            o.header.stamp = now.to_msg()
            o.pose.pose.orientation.w = 1.0
            odom.publish(o)
            for _ in range(5):
                ex.spin_once(timeout_sec=0.005)
            comp.publish(make_twist_stamped(0.1, 0.0, stamp_ns))
            for _ in range(5):
                ex.spin_once(timeout_sec=0.005)
        ex.shutdown()
        reason = ik._targets(stamp_ns, 0.1, 0.0)[1]
        probe.destroy_node()
        ik.destroy_node()
    finally:
        rclpy.shutdown(context=c)
    assert len(targets) >= 10 and not any(t.ok for t in targets)
    assert "do not fit rover" in reason and "'rocker_l_joint'" in reason
    assert "'wheel_1_joint'" in reason


def test_curvature_yaw_rate_keeps_the_radius() -> None:
    # radius v_d / yaw_d = 0.5 m; at v_c = 0.12 m/s the same radius needs 0.24 rad/s
    assert curvature_yaw_rate(0.2, 0.1, 0.12) == pytest.approx(0.24)
    assert curvature_yaw_rate(0.3, 0.0, 0.05) == 0.3          # turning in place: kept


def test_a_skid_steer_effective_track_scales_the_yaw_rate(tmp_path: Path) -> None:
    src = rover_file_path("skid4")
    (tmp_path / "skid4.urdf").write_text((src.parent / "skid4.urdf").read_text())
    # the track is 0.5708 m (config/rovers/skid4.yaml): an effective track of twice it
    (tmp_path / "r.yaml").write_text(src.read_text() + "  effective_track: 1.1416\n")
    rover = DrivenRover.from_model(load_rover_file(tmp_path / "r.yaml"))
    assert rover.yaw_gain == pytest.approx(2.0, rel=1e-3)
    assert DrivenRover.from_model(load_rover_file(src)).yaw_gain == 1.0
    # a steered rover ignores it: its steering, not scrubbing, turns it
    assert DrivenRover.from_model(load_rover_file(rover_file_path("rocker_bogie6"))
                                  ).yaw_gain == 1.0


def test_m1_of_a_skid_steer_follows_the_yaw_command() -> None:
    # skid4 (y = +-0.2854 m, r_s 0.1726 m) under M1, /cmd_vel 0.2 m/s and 0.2 rad/s:
    # left (0.2 - 0.2 * 0.2854) / 0.1726 = 0.828, right 1.490 rad/s; the IK's targets
    # (here all 0.2 m/s) do not enter M1
    with local_graph() as (c, ex, nodes):
        mux = WheelCommandMuxNode(context=c, parameter_overrides=[
            Parameter("rover", value="skid4"), Parameter("method", value="M1"),
            Parameter("alpha_max", value=10000.0), Parameter("input_timeout", value=2.0)])
        probe = Node("probe", context=c)
        nodes += [mux, probe]
        got: list[list[float]] = []
        probe.create_subscription(Float64MultiArray, topics.WHEEL_COMMANDS,
                                  lambda m: got.append(list(m.data)), 10)
        cmd = probe.create_publisher(Twist, topics.CMD_VEL, 10)
        targets = probe.create_publisher(Float64MultiArray, topics.WHEEL_TARGETS, 10)
        for n in nodes:
            ex.add_node(n)
        t = TargetSet(v_nominal=np.full(4, 0.2), v_compensated=np.full(4, 0.2),
                      delta_nominal=np.zeros(0), delta_compensated=np.zeros(0), v_d=0.2)
        twist = Twist()
        twist.linear.x, twist.angular.z = 0.2, 0.2
        for _ in range(10):
            cmd.publish(twist)
            for _ in range(3):
                ex.spin_once(timeout_sec=0.005)
            targets.publish(encode_targets(t, probe.get_clock().now().nanoseconds,
                                           n_wheels=4, n_steering=0))
            for _ in range(3):
                ex.spin_once(timeout_sec=0.005)
    np.testing.assert_allclose(got[-1], [0.828, 0.828, 1.490, 1.490], atol=2e-3)
