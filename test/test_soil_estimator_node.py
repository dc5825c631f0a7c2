"""The soil_estimator node (slipctl.nodes.soil_estimator): its outputs from a driver's
odometry and joint states, and its idling in the controller."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from slipctl.core.rover.rover_file import default_rover
from slipctl.core.soil.live import LiveSoilEstimator, rover_loads, traction_reserve
from slipctl.core.terramechanics.wheel import WheelSoilModel
from slipctl.nodes.soil_estimator import OptionalSoilEstimator, SoilEstimatorNode
from slipctl.ros.diagnostics import DIAGNOSTICS
from test.rosutil import Collector, make_executor, ros_context, spin_for

ROVER = default_rover()
V, SLIP = 0.05, 0.9             # body speed [m/s], every wheel's slip [-]
OMEGA = V / (ROVER.wheel.r_s * (1.0 - SLIP))     # Eq. 3: s = 1 - v / (r_s omega)
KT, GEAR = 0.02, 25.0           # motor torque constant [N*m/A], motor revs per wheel rev


@pytest.mark.slow
def test_a_wheel_near_its_pull_peak_warns_and_one_slip_is_not_identifiable() -> None:
    joints = tuple(ROVER.wheel_joints)
    names = [*joints, *ROVER.steering_joints, *ROVER.roles.passive_joints]
    # level ground: each wheel's load from the planar model at slope 0, its torque the
    # rover file's soil at slip 0.9 (M_R, Eq. 2)
    est = LiveSoilEstimator(ROVER.wheel, ROVER.soil, rover_loads(ROVER), joints)
    W = est.wheel_loads(0.0, [SLIP] * 4, ROVER.soil)
    torque = np.asarray(WheelSoilModel(ROVER.wheel, ROVER.soil).solve_load(
        W, np.full(4, SLIP)).M_R, float)
    expected = traction_reserve(ROVER.wheel, ROVER.soil, [SLIP] * 4, W)
    with ros_context() as ctx:
        # the driver sends motor currents and motor speeds: current = torque / (KT GEAR)
        # (0.5 N*m per A), motor speed = GEAR x wheel speed
        node = SoilEstimatorNode(context=ctx, parameter_overrides=[
            Parameter("min_instants", value=5), Parameter("sample_period", value=0.0),
            Parameter("effort_unit", value="A"), Parameter("torque_constant", value=KT),
            Parameter("gear_ratio", value=GEAR)])
        idle = OptionalSoilEstimator(context=ctx)
        drv = Node("driver", context=ctx)
        odom = drv.create_publisher(Odometry, "/odom", 10)
        js = drv.create_publisher(JointState, "/joint_states", 10)
        soil = Collector(drv, String, "/soil_estimator/soil")
        reserve = Collector(drv, Float64MultiArray, "/soil_estimator/traction_reserve")
        diag = Collector(drv, DiagnosticArray, DIAGNOSTICS)
        ex = make_executor(ctx, node, idle, drv)
        try:
            end = time.monotonic() + 4.5
            while time.monotonic() < end:       # 50 Hz for 4.5 s: three ticks or more
                stamp = drv.get_clock().now().to_msg()
                o = Odometry()
                o.header.stamp = stamp
                o.pose.pose.orientation.w = 1.0
                o.twist.twist.linear.x = V
                odom.publish(o)
                j = JointState()
                j.header.stamp = stamp
                j.name = names
                j.position = [0.0] * len(names)
                j.velocity = [OMEGA * GEAR] * 4 + [0.0] * (len(names) - 4)
                j.effort = [*(torque / (KT * GEAR)).tolist(), *[0.0] * (len(names) - 4)]
                js.publish(j)
                spin_for(ex, 0.02, step=0.005)
            assert soil.msgs and reserve.msgs
            last = json.loads(soil.msgs[-1].data)
            # one slip (every wheel at 0.9): under the 3 distinct slips: no value
            assert last["status"] == "not identifiable yet"
            assert all(p["value"] is None for p in last["parameters"].values())
            # the currents scaled back are the prior soil's own torques: the prior fits
            # them (measured 1e-16); read as N*m they would be twice the torque, a
            # misfit of 100 %
            assert last["torque_rms_relative"] < 0.01
            assert last["distance_m"] == pytest.approx(V * 4.5, rel=0.25)
            # the filtered slip has reached 0.9 (tau 0.1 s): the reserve the core gives
            # there, 1 - F_DP(0.9)/F_DP(0.95) ~ 0.03, under warn_reserve 0.2
            got = np.asarray(reserve.msgs[-1].data, float)
            assert got == pytest.approx(expected, abs=0.02)
            statuses = {s.name: s for m in diag.msgs for s in m.status}
            traction = statuses["soil_estimator: traction"]
            assert traction.level == DiagnosticStatus.WARN
            assert "near immobilisation" in traction.message
            assert statuses["soil_estimator: soil"].message.startswith("not identifiable")
            # the controller's copy idles: no subscriptions, no outputs
            assert not list(idle.subscriptions)
        finally:
            ex.shutdown()
            for n in (node, idle, drv):
                n.destroy_node()
