"""/diagnostics from the controller nodes (slipctl.ros.node_health over core.health):
the inputs' freshness, the stop reasons, saturation, the slip estimate's trust and
torque, the rover and the clock; levels with what to do; never a non-finite number; at
1 Hz and on change, not at the tick rate; a subscriber that stops reading does not hold
up the control path."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool

from slipctl.core.control.command_path import CommandPath
from slipctl.core.control.modes import RateLimits
from slipctl.core.health import Level
from slipctl.nodes.slip_estimator import SlipEstimatorNode
from slipctl.nodes.wheel_command_mux import WheelCommandMuxNode
from slipctl.ros.diagnostics import DIAGNOSTICS
from slipctl.ros.managed import SUCCESS
from test.rosutil import make_executor, ros_context, spin_for, spin_until
from test.test_controller_nodes import ROVER, TARGETS, Driver, MuxRig


@pytest.fixture
def ctx() -> Iterator[Context]:
    with ros_context() as c:
        yield c


class Diagnostics:
    """Every /diagnostics array the probe hears."""

    def __init__(self, probe: Node) -> None:
        self.arrays: list[DiagnosticArray] = []
        probe.create_subscription(DiagnosticArray, DIAGNOSTICS, self.arrays.append, 100)

    def latest(self, name: str) -> DiagnosticStatus | None:
        got = [s for a in self.arrays for s in a.status if s.name == name]
        return got[-1] if got else None

    def level(self, name: str) -> bytes | None:
        s = self.latest(name)
        return None if s is None else s.level


def test_the_mux_says_its_stop_and_its_inputs(ctx: Context) -> None:
    rig = MuxRig(ctx, "M2", alpha_max=10000.0, input_timeout=0.3)
    diag = Diagnostics(rig.probe)
    stops = "wheel_command_mux: stop reasons"
    targets = "wheel_command_mux: input /inverse_kinematics/wheel_targets"
    rig.step(TARGETS, n=40)                        # 40 periods, ~1 s: commanding
    assert spin_until(rig.ex, lambda: diag.level(stops) == DiagnosticStatus.OK)
    assert diag.level(targets) == DiagnosticStatus.OK
    # the targets stop: past the 0.3 s timeout the wheels stop, an ERROR that says why
    assert spin_until(rig.ex, lambda: diag.level(stops) == DiagnosticStatus.ERROR,
                      timeout=10.0)
    stop = diag.latest(stops)
    assert stop is not None and "wheels stopped" in stop.message and "targets" in stop.message
    assert "input statuses" in stop.message                     # what to do
    assert spin_until(rig.ex, lambda: diag.level(targets) == DiagnosticStatus.ERROR)
    fresh = diag.latest(targets)
    assert fresh is not None and "check its publisher" in fresh.message
    # /cmd_vel: the mux runs on without it, so a WARN, not an ERROR
    assert diag.level("wheel_command_mux: input /cmd_vel") in (DiagnosticStatus.OK,
                                                                DiagnosticStatus.WARN)
    # an e-stop is the operator's: a WARN saying how to drive again
    client = rig.probe.create_client(SetBool, "/wheel_command_mux/estop")
    assert client.wait_for_service(timeout_sec=5.0)
    fut = client.call_async(SetBool.Request(data=True))
    assert spin_until(rig.ex, fut.done)
    rig.step(TARGETS, n=5)
    assert spin_until(rig.ex, lambda: diag.level(stops) == DiagnosticStatus.WARN,
                      timeout=10.0)
    estop = diag.latest(stops)
    assert estop is not None and "release the e-stop" in estop.message


def test_speed_saturation_names_the_limit(ctx: Context) -> None:
    # M2 asks TARGETS' nominal speeds 0.08-0.12 m/s, v / r_s per wheel; omega_max at
    # 0.11 m/s / r_s sits below wheel 2's 0.12 m/s / r_s in every run: 100 % of the runs
    omega_max = 0.11 / ROVER.wheel.r_s
    rig = MuxRig(ctx, "M2", alpha_max=10000.0, omega_max=omega_max, input_timeout=2.0)
    diag = Diagnostics(rig.probe)
    name = "wheel_command_mux: saturation speed"

    def saturated() -> bool:
        s = diag.latest(name)
        return s is not None and s.level == DiagnosticStatus.WARN
    for _ in range(100):
        rig.step(TARGETS, n=1)
        if saturated():
            break
    s = diag.latest(name)
    assert s is not None and s.level == DiagnosticStatus.WARN
    assert "omega_max" in s.message and "100 %" in s.message
    assert dict((k.key, k.value) for k in s.values)["share"] == "1"
    assert diag.level("wheel_command_mux: saturation steering") == DiagnosticStatus.OK


def test_command_path_counts_its_saturation() -> None:
    path = CommandPath(2, 2, RateLimits(omega_max=1.0, alpha_max=100.0), 0.5, 1.0)
    for i in range(4):            # 2 of 4 runs above omega_max, 1 of 4 above 0.5 rad
        speed = 2.0 if i < 2 else 0.5
        steer = 0.6 if i == 0 else 0.1
        path.run([speed, speed], [steer, steer], stamp=0.01 * i)
    got = {c: (level, values) for c, level, _, values in path.health_statuses()}
    assert got["saturation speed"][0] is Level.WARN
    assert got["saturation speed"][1]["share"] == pytest.approx(0.5)
    assert got["saturation steering"][1]["share"] == pytest.approx(0.25)
    # the counts restart: a period without runs is no saturation
    got = {c: (level, values) for c, level, _, values in path.health_statuses()}
    assert got["saturation speed"][0] is Level.OK and got["saturation speed"][1]["runs"] == 0


def _values(s: DiagnosticStatus) -> dict[str, str]:
    return {k.key: k.value for k in s.values}


def test_the_estimator_says_its_trust_torque_and_no_number_is_non_finite(ctx: Context
                                                                           ) -> None:
    est = SlipEstimatorNode(context=ctx)
    probe = Node("probe", context=ctx)
    diag = Diagnostics(probe)
    driver = Driver(probe)
    nan_joints = probe.create_publisher(JointState, "/joint_states", 10)
    ex = make_executor(ctx, est, probe)
    trust = "slip_estimator: slip estimate"
    torque = "slip_estimator: saturation torque"
    for _ in range(80):
        driver.publish_state()
        spin_for(ex, 0.02, step=0.005)
    assert spin_until(ex, lambda: diag.latest(trust) is not None, timeout=10.0)
    s = diag.latest(trust)
    assert s is not None and s.level == DiagnosticStatus.OK
    assert int(_values(s)["estimates"]) > 0
    t = diag.latest(torque)
    # efforts 0 N m against El-Dorado II's wheel limit: 0 % of it
    assert t is not None and t.level == DiagnosticStatus.OK
    assert float(_values(t)["share_of_limit"]) == 0.0
    # the driver's efforts go non-finite: said, and never as a number
    n = len(diag.arrays)
    for _ in range(80):
        driver.publish_state()
        j = JointState()
        j.header.stamp = driver.stamp
        j.name = list(ROVER.wheel_joints)
        j.position, j.velocity = [0.0] * 4, [0.5] * 4
        j.effort = [math.nan] * 4
        nan_joints.publish(j)
        spin_for(ex, 0.02, step=0.005)
    assert spin_until(ex, lambda: len(diag.arrays) > n + 1, timeout=10.0)
    t = diag.latest(torque)
    assert t is not None and "no joint efforts" in t.message
    assert _values(t)["share_of_limit"] == "not finite"
    for array in diag.arrays:
        for status in array.status:
            for text in [status.message, *(k.value for k in status.values)]:
                for word in text.replace("(", " ").replace(")", " ").split():
                    try:
                        x = float(word)
                    except ValueError:
                        continue
                    assert math.isfinite(x), f"{status.name}: {text!r}"


def test_published_once_a_second_and_on_change_not_at_the_tick_rate(ctx: Context) -> None:
    rig = MuxRig(ctx, "M2", alpha_max=10000.0, input_timeout=2.0)
    diag = Diagnostics(rig.probe)
    rig.step(TARGETS, n=20)
    n0 = len([a for a in diag.arrays if a.status[0].name.startswith("wheel_command_mux")])
    rig.step(TARGETS, n=100)                    # >= 2.5 s of steady commanding
    mine = [a for a in diag.arrays if a.status[0].name.startswith("wheel_command_mux")]
    # steady: one array a second (a 10 Hz tick would give >= 25); on change at most
    # every 0.1 s, and nothing changes here but the ages, which wait for the period
    assert 1 <= len(mine) - n0 <= 6
    assert all(len(a.status) >= 8 for a in mine[n0:])   # every concern in each


def test_a_subscriber_that_stops_reading_does_not_hold_up_the_mux(ctx: Context) -> None:
    rig = MuxRig(ctx, "M2", alpha_max=10000.0, input_timeout=2.0)
    # a reliable subscriber that never takes a message (its node is never spun)
    with ros_context() as other:
        stalled = Node("stalled", context=other)
        stalled.create_subscription(DiagnosticArray, DIAGNOSTICS, lambda _m: None,
                                    QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))
        assert spin_until(rig.ex, lambda: rig.mux.count_subscribers(DIAGNOSTICS) >= 1,
                          timeout=10.0)
        # the diagnostics publisher keeps the last few only: it never waits for a reader
        pub = rig.mux.diagnostics._pub
        assert pub.qos_profile.history is HistoryPolicy.KEEP_LAST
        assert pub.qos_profile.depth <= 10
        rig.mux.diagnostics.board.period = 0.05        # publish at every tick meanwhile
        for _ in range(3000):                          # and a burst: it returns
            pub.publish(DiagnosticArray())
        n = 60
        before = len(rig.wheels.msgs)
        rig.step(TARGETS, n=n)
        # every targets message answered by a wheel command (and the watchdog's none:
        # fresh targets), so nothing was lost to the stalled reader
        assert len(rig.wheels.msgs) - before >= n
        np.testing.assert_allclose(rig.wheels.msgs[-1].data,
                                   [v / ROVER.wheel.r_s for v in TARGETS[0:4]])
        stalled.destroy_node()


def test_cleanup_drops_the_node_s_concerns_but_its_lifecycle(ctx: Context) -> None:
    from rclpy.parameter import Parameter

    mux = WheelCommandMuxNode(context=ctx, parameter_overrides=[
        Parameter("managed", value=True)])
    probe = Node("probe", context=ctx)
    ex = make_executor(ctx, mux, probe)
    assert mux.trigger_configure() is SUCCESS
    spin_for(ex, 1.5)
    names = {s.name for s in mux.diagnostics.board.statuses()}
    assert "wheel_command_mux: rover" in names and "wheel_command_mux: clock" in names
    assert mux.trigger_cleanup() is SUCCESS
    assert {s.name for s in mux.diagnostics.board.statuses()} == {
        "wheel_command_mux: lifecycle"}
