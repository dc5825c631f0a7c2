"""The simulator plays any rover of a rover file: the shipped ones, through the world and
the bridge node (issue: any rover from its URDF)."""

from __future__ import annotations

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from sim_bridge.config import SimConfig
from sim_bridge.node import SimBridgeNode
from sim_bridge.rover import sim_rover
from sim_bridge.world import SimWorld
from slipctl.core.rover.rover_file import load_rover_file
from slipctl.core.validation import ParameterError
from slipctl.paths import config_dir
from slipctl.ros.paramspec import NodeParameterError

ROVERS = ("eldorado2", "rocker_bogie6", "skid4")


@pytest.mark.parametrize("name", ROVERS)
def test_each_shipped_rover_drives_straight_on_flat_ground(name: str) -> None:
    rover = sim_rover(name)
    model = load_rover_file(config_dir() / "rovers" / f"{name}.yaml")
    assert rover.wheel_joints == model.wheel_joints
    assert rover.mass == pytest.approx(model.mass)
    v = 0.15                                            # m/s
    with SimWorld(SimConfig(terrain="flat", rover=rover)) as w:
        w.step(300)                                     # settle
        w.set_wheel_velocity_targets(np.full(rover.n_wheels, v / rover.wheel.r))
        w.step(2500)
        s = w.state()
    # every wheel in contact and slipping alike, driving (0 < s < 0.5), the body
    # moving straight at r_s omega (1 - s) (Eq. 3, r_s the shearing radius) within 5 %
    # (flat ground: the slip is uniform)
    slip = s.wheels.slip
    assert slip.shape == (rover.n_wheels,)
    assert np.all((slip > 0.0) & (slip < 0.5)) and np.ptp(slip) < 0.02
    omega = v / rover.wheel.r
    assert s.linear_velocity_body[0] == pytest.approx(
        rover.wheel.r_s * omega * (1 - slip.mean()), rel=0.05)
    assert abs(s.linear_velocity_body[1]) < 0.005 and abs(s.position[1]) < 0.01
    # /joint_states order: passive, held, steering, wheels; passive joints free near 0
    assert s.joint_names == rover.joint_names
    for j in rover.passive_joints:
        assert abs(s.joint(j)[0]) < 0.05


def test_a_skid_steer_rover_turns_by_its_wheel_speeds_alone() -> None:
    rover = sim_rover("skid4")
    assert rover.steering_joints == ()
    om = 0.15 / rover.wheel.r
    left = rover.wheel_offsets[:, 1] > 0               # y > 0: left side
    with SimWorld(SimConfig(terrain="flat", rover=rover)) as w:
        w.step(300)
        w.set_steering_targets([])                      # no steering: an empty command
        w.set_wheel_velocity_targets(np.where(left, 0.5 * om, 1.5 * om))
        w.step(2000)
        s = w.state()
    # right side faster: the rover yaws to the left (positive yaw rate about z up)
    assert s.angular_velocity[2] > 0.05


def test_a_broken_rover_file_is_refused_naming_it(tmp_path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("rover:\n  name: x\n  urdf: missing.urdf\n  wheel: ElDoradoII\n"
                   "  soil: hit_lss1_ding2015\n")
    with pytest.raises(ParameterError, match=r"bad\.yaml"):
        sim_rover(str(bad))


def test_the_bridge_node_plays_the_six_wheel_rover() -> None:
    from std_msgs.msg import Float64MultiArray

    from sim_bridge.node import WHEEL_TOPIC
    from slipctl.ros.convert import encode_command

    c = Context()
    rclpy.init(context=c)
    try:
        bridge = SimBridgeNode(context=c, parameter_overrides=[
            Parameter("rover", value="rocker_bogie6"),
            Parameter("mode", value="lockstep"), Parameter("lockstep_timeout", value=0.05)])
        probe = rclpy.create_node("probe", context=c)
        got: list[JointState] = []
        probe.create_subscription(JointState, "/joint_states", got.append, 10)
        cmd = probe.create_publisher(Float64MultiArray, WHEEL_TOPIC, 10)
        ex = SingleThreadedExecutor(context=c)
        ex.add_node(bridge)
        ex.add_node(probe)
        rover = bridge.world.rover
        assert bridge.get_parameter("wheel_joints").value == list(rover.wheel_joints)
        assert len(rover.wheel_joints) == 6 and len(rover.steering_joints) == 4
        for _ in range(100):                  # discovery, then the first states
            bridge.step_period(ex)
            for _ in range(10):
                ex.spin_once(timeout_sec=0.0)
            if got and cmd.get_subscription_count():
                break
        assert got and list(got[-1].name) == list(rover.joint_names)
        for _ in range(300):                  # El-Dorado's length: refused (bounded wait)
            cmd.publish(encode_command([1.0] * 4))
            bridge.step_period(ex)        # lockstep: a refused command answers the period
            if bridge.counters["rejected"]:
                break
        assert bridge.counters["rejected"] >= 1
        assert bridge.wheel_targets.tolist() == [0.0] * 6
        for _ in range(300):                  # the rover's six: taken
            cmd.publish(encode_command([2.0] * 6))
            bridge.step_period(ex)
            if bridge.wheel_targets.tolist() == [2.0] * 6:
                break
        assert bridge.wheel_targets.tolist() == [2.0] * 6
        ex.shutdown()
        probe.destroy_node()
        bridge.destroy_node()
    finally:
        rclpy.shutdown(context=c)


def test_the_bridge_refuses_a_rover_file_that_does_not_load(tmp_path) -> None:
    c = Context()
    rclpy.init(context=c)
    try:
        with pytest.raises(NodeParameterError, match="parameter 'rover'"):
            SimBridgeNode(context=c, parameter_overrides=[
                Parameter("rover", value=str(tmp_path / "nope.yaml"))])
    finally:
        rclpy.shutdown(context=c)
