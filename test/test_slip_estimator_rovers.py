"""The live slip estimator on any rover of a rover file (-p rover:=FILE): its estimate
against the simulator's true slip, for the shipped six-wheel rocker-bogie and the
skid-steer (issue: any rover from its URDF; real recordings, the rover file live)."""

from __future__ import annotations

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray

from sim_bridge.node import WHEEL_TOPIC, SimBridgeNode
from slipctl.nodes.slip_estimator import SlipEstimatorNode
from slipctl.ros import topics
from slipctl.ros.convert import encode_command
from slipctl.ros.paramspec import NodeParameterError


@pytest.mark.slow
@pytest.mark.parametrize("rover", ["rocker_bogie6", "skid4"])
def test_estimated_slip_follows_the_true_slip(rover: str) -> None:
    c = Context()
    rclpy.init(context=c)
    try:
        bridge = SimBridgeNode(context=c, parameter_overrides=[
            Parameter("rover", value=rover), Parameter("mode", value="lockstep")])
        est = SlipEstimatorNode(context=c, parameter_overrides=[
            Parameter("rover", value=rover), Parameter("use_sim_time", value=True)])
        probe = rclpy.create_node("probe", context=c)
        slips: list[list[float]] = []
        truth: list[list[float]] = []
        probe.create_subscription(Float64MultiArray, topics.SLIP,
                                  lambda m: slips.append(list(m.data)), 100)
        probe.create_subscription(Float64MultiArray, "/sim/slip",
                                  lambda m: truth.append(list(m.data)), 100)
        cmd = probe.create_publisher(Float64MultiArray, WHEEL_TOPIC, 10)
        ex = SingleThreadedExecutor(context=c)
        for n in (bridge, est, probe):
            ex.add_node(n)
        sim = bridge.world.rover
        omega = 0.15 / sim.wheel.r                     # 0.15 m/s at no slip
        for _ in range(400):                           # 4 s simulated, in lockstep
            cmd.publish(encode_command([omega] * sim.n_wheels))   # the period's answer
            bridge.step_period(ex)
            for _ in range(30):                        # deliver the period's messages
                ex.spin_once(timeout_sec=0.0)
        ex.shutdown()
        for n in (probe, est, bridge):
            n.destroy_node()
    finally:
        rclpy.shutdown(context=c)
    assert len(slips) > 100 and len(slips[-1]) == sim.n_wheels
    # the last second: driving on flat ground at a steady slip (Eq. 3 with the rover
    # file's shearing radius against the simulator's own contact slip), per wheel
    # within 0.02
    est_s = np.median(np.array(slips[-100:]), axis=0)
    true_s = np.median(np.array(truth[-100:]), axis=0)
    assert np.all(true_s > 0.01)
    assert est_s == pytest.approx(true_s, abs=0.02)


def test_a_rover_file_that_does_not_load_is_refused_naming_it(tmp_path) -> None:
    c = Context()
    rclpy.init(context=c)
    try:
        with pytest.raises(NodeParameterError, match="parameter 'rover'"):
            SlipEstimatorNode(context=c, parameter_overrides=[
                Parameter("rover", value=str(tmp_path / "missing.yaml"))])
    finally:
        rclpy.shutdown(context=c)
