"""Driving and tuning through the Foxglove bridge: a WebSocket client sets the
controller's parameters (accepted and refused by the nodes' own validation) and
publishes /cmd_vel (the simulated rover moves; silence or a disconnect zeroes v_d).
Without allow_control nothing a client publishes reaches the graph."""

from __future__ import annotations

import struct
import time
from collections.abc import Iterator
from typing import Any

import pytest
from geometry_msgs.msg import Twist
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message

from sim_bridge.node import SimBridgeNode
from slipctl.foxglove.bridge import FoxgloveBridge
from slipctl.foxglove.control import TWIST
from slipctl.nodes.controller import CONTROLLER_NODES
from slipctl.ros.entry import make_executor
from test.rosutil import Collector, ros_context
from test.wsclient import FoxgloveTestClient, wait_for

INPUT_TIMEOUT = 0.25        # [s] the bridge's silence limit (and the controller's default)
SEND_PERIOD = 0.05          # [s] the client's command period (20 Hz)
PERIOD = 0.01               # [s] the sim's control period


def _twist(vx: float) -> bytes:
    msg = Twist()
    msg.linear.x = vx
    return bytes(serialize_message(msg))


@pytest.fixture(scope="module")
def graph() -> Iterator[dict[str, Any]]:
    with ros_context() as ctx:
        sim = SimBridgeNode(context=ctx, parameter_overrides=[
            Parameter("terrain", value="flat"), Parameter("mode", value="lockstep")])
        ctrl = [cls(context=ctx, parameter_overrides=[Parameter("use_sim_time", value=True)])
                for cls in CONTROLLER_NODES]
        fox = FoxgloveBridge(context=ctx, parameter_overrides=[
            Parameter("port", value=0), Parameter("derive", value=False),
            Parameter("discovery_period", value=0.2), Parameter("allow_control", value=True),
            Parameter("input_timeout", value=INPUT_TIMEOUT)])
        probe = Node("probe", context=ctx)
        cmds = Collector(probe, Twist, "/cmd_vel")
        nodes = [sim, *ctrl, fox, probe]
        ex = make_executor("events", context=ctx)
        for n in nodes:
            ex.add_node(n)

        def spin(seconds: float = 0.02) -> None:
            """Step the sim for ``seconds`` of wall time, paced at real time (lockstep:
            each period waits for the controller's answer; the rest of the period
            spins, so the bridge's timers run on a loaded machine too)."""
            now = time.monotonic()
            deadline, next_wall = now + seconds, now
            while time.monotonic() < deadline:
                sim.step_period(ex)
                next_wall += PERIOD
                ex.spin_once(timeout_sec=0.0)
                while (rest := next_wall - time.monotonic()) > 0.0:
                    ex.spin_once(timeout_sec=rest)
                next_wall = max(next_wall, time.monotonic() - 0.05)   # behind: resync

        def run_sim(seconds: float, wall_limit: float = 30.0) -> None:
            """Step the sim for ``seconds`` of simulated time (a loaded machine may
            not keep real time)."""
            end, deadline = sim.sim_time + seconds, time.monotonic() + wall_limit
            while sim.sim_time < end and time.monotonic() < deadline:
                sim.step_period(ex)

        def loaded() -> bool:
            return {"/wheel_command_mux.method", "/velocity_compensator.kp"} <= {
                p.name for p in fox.params.get([])} if fox.params is not None else False

        assert wait_for(loaded, 20.0, spin), "the bridge never loaded the nodes' parameters"
        yield {"sim": sim, "ctrl": {n.get_name(): n for n in ctrl}, "bridge": fox,
               "cmds": cmds, "spin": spin, "run_sim": run_sim, "ex": ex}
        ex.shutdown()
        for n in reversed(nodes):
            n.destroy_node()


def _client(g: dict[str, Any]) -> FoxgloveTestClient:
    client = FoxgloveTestClient(g["bridge"].port)
    assert wait_for(lambda: client.rx.server_info is not None, 10.0, g["spin"])
    return client


def test_capabilities_advertised(graph: dict[str, Any]) -> None:
    client = _client(graph)
    try:
        caps = client.rx.server_info["capabilities"]
        assert {"parameters", "parametersSubscribe", "clientPublish", "time"} <= set(caps)
    finally:
        client.close()


def test_parameters_listed_set_and_refused(graph: dict[str, Any]) -> None:
    mux = graph["ctrl"]["wheel_command_mux"]
    spin = graph["spin"]
    client = _client(graph)
    try:
        client.request({"op": "subscribeParameterUpdates",
                        "parameterNames": ["/wheel_command_mux.omega_max"]})
        listed = client.call({"op": "getParameters", "parameterNames": []}, spin)
        names = {p["name"] for p in listed["parameters"]}
        assert {"/wheel_command_mux.method", "/velocity_compensator.kp",
                "/slip_estimator.filter_time_constant",
                "/inverse_kinematics.steering_limit"} <= names
        kp = next(p for p in listed["parameters"] if p["name"] == "/velocity_compensator.kp")
        assert kp["type"] == "float64" and kp["value"] == pytest.approx(10.0)

        # accepted: the node takes it, the answer carries it
        ans = client.call({"op": "setParameters", "parameters": [
            {"name": "/wheel_command_mux.method", "value": "M2"}]}, spin)
        assert ans["parameters"] == [{"name": "/wheel_command_mux.method", "value": "M2"}]
        assert mux.get_parameter("method").value == "M2"
        # a whole number for a double parameter (JSON cannot tell 12.0 from 12)
        ans = client.call({"op": "setParameters", "parameters": [
            {"name": "/velocity_compensator.kp", "value": 12}]}, spin)
        assert ans["parameters"][0]["value"] == pytest.approx(12.0)
        assert graph["ctrl"]["velocity_compensator"].get_parameter("kp").value == 12.0

        # refused by the node's own validation: the old value stays, the reason is told
        n_status = len(client.rx.statuses)
        ans = client.call({"op": "setParameters", "parameters": [
            {"name": "/wheel_command_mux.method", "value": "M9"}]}, spin)
        assert ans["parameters"] == [{"name": "/wheel_command_mux.method", "value": "M2"}]
        assert mux.get_parameter("method").value == "M2"
        assert wait_for(lambda: len(client.rx.statuses) > n_status, 5.0, spin)
        msg = client.rx.statuses[-1]["message"]
        assert "M9" in msg and "method" in msg and "M1" in msg and "SLIP_FF" in msg, msg
        assert client.rx.statuses[-1]["level"] == 2          # error
        ans = client.call({"op": "setParameters", "parameters": [
            {"name": "/velocity_compensator.kp", "value": -1.0}]}, spin)
        assert ans["parameters"][0]["value"] == pytest.approx(12.0)
        client.request({"op": "setParameters", "parameters": [
            {"name": "/nobody.x", "value": 1}], "id": "nobody"})
        assert wait_for(lambda: "/nobody.x" in client.rx.statuses[-1]["message"], 5.0, spin)

        # a change made elsewhere reaches the subscribed client
        n_pushed = len(client.rx.pushed)
        mux.set_parameters([Parameter("omega_max", value=2.5)])
        assert wait_for(lambda: any(p["name"] == "/wheel_command_mux.omega_max"
                                    and p["value"] == pytest.approx(2.5)
                                    for d in client.rx.pushed[n_pushed:]
                                    for p in d["parameters"]), 5.0, spin)
    finally:
        client.close()
        mux.set_parameters([Parameter("method", value="M3"),
                            Parameter("omega_max", value=3.0)])
        graph["ctrl"]["velocity_compensator"].set_parameters([Parameter("kp", value=10.0)])


def _drive(client: FoxgloveTestClient, channel: int, vx: float, seconds: float,
           spin: Any) -> float:
    """Send v_d = ``vx`` every SEND_PERIOD for ``seconds``; returns the last send time."""
    end = time.monotonic() + seconds
    last = time.monotonic()
    while time.monotonic() < end:
        client.publish(channel, _twist(vx))
        last = time.monotonic()
        spin(SEND_PERIOD)
    return last


def _first_zero_after(cmds: Collector, t: float) -> float | None:
    return next((tm for tm, m in zip(cmds.times, cmds.msgs, strict=True)
                 if tm > t and m.linear.x == 0.0), None)


@pytest.mark.slow
def test_cmd_vel_drives_the_rover_and_silence_or_disconnect_stops_it(
        graph: dict[str, Any]) -> None:
    sim, spin, cmds = graph["sim"], graph["spin"], graph["cmds"]
    client = _client(graph)
    client.advertise(1, "/cmd_vel", TWIST)
    spin(0.3)
    x0, t0 = float(sim.world.state().position[0]), sim.sim_time
    _drive(client, 1, 0.2, 3.0, spin)
    dx, dt = float(sim.world.state().position[0]) - x0, sim.sim_time - t0
    # v_d = 0.2 m/s for dt of simulated time (under 3 s when the machine cannot keep
    # real time), less the ramp of the acceleration limit and the slip: over half of it
    assert dt > 0.5 and dx > 0.5 * 0.2 * (dt - 0.3), (dx, dt)
    assert sum(1 for m in cmds.msgs if m.linear.x == pytest.approx(0.2)) > 30

    # silence: one zero, input_timeout after the last command (the bridge's watchdog
    # looks every watchdog period; 0.05 s more for delivery on a loaded machine)
    period = graph["bridge"].watchdog_period
    last = _drive(client, 1, 0.2, 0.5, spin)
    spin(INPUT_TIMEOUT + period + 0.3)
    t_zero = _first_zero_after(cmds, last)
    assert t_zero is not None
    print(f"silence: zero {t_zero - last:.3f} s after the last command "
          f"(input_timeout {INPUT_TIMEOUT} s, watchdog period {period} s)")
    assert INPUT_TIMEOUT - 0.01 <= t_zero - last <= INPUT_TIMEOUT + period + 0.05, \
        t_zero - last

    # disconnect: zero at once (at the latest after input_timeout + one period)
    last = _drive(client, 1, 0.2, 0.5, spin)
    client.close()
    closed = time.monotonic()
    spin(INPUT_TIMEOUT + period + 0.3)
    t_zero = _first_zero_after(cmds, last)
    assert t_zero is not None and t_zero - closed <= INPUT_TIMEOUT + period + 0.05
    print(f"disconnect: zero {t_zero - closed:.3f} s after the client closed")
    assert cmds.msgs[-1].linear.x == 0.0
    graph["run_sim"](1.5)
    # v_d = 0: the wheels ramp down at alpha_max (10 rad/s^2: 0.2 s) and the rover stops
    assert abs(float(sim.world.state().linear_velocity[0])) < 0.03


def test_other_topics_are_refused_with_a_status(graph: dict[str, Any]) -> None:
    spin, fox = graph["spin"], graph["bridge"]
    client = _client(graph)
    try:
        client.advertise(3, "/wheel_velocity_controller/commands", "std_msgs/msg/Float64MultiArray")
        assert wait_for(lambda: any("/wheel_velocity_controller/commands" in s["message"]
                                    for s in client.rx.statuses), 5.0, spin)
        client.publish(3, struct.pack("<I", 0) * 4)
        spin(0.3)
        # the bridge's own publishers, not the graph's: a bridge of an earlier test in
        # this process may still be known to discovery under the same node name
        assert "/wheel_velocity_controller/commands" not in {
            p.topic_name for p in fox.publishers}
    finally:
        client.close()


def test_without_allow_control_nothing_reaches_the_graph() -> None:
    with ros_context() as ctx:
        fox = FoxgloveBridge(context=ctx, parameter_overrides=[
            Parameter("port", value=0), Parameter("derive", value=False)])
        probe = Node("probe", context=ctx)
        cmds = Collector(probe, Twist, "/cmd_vel")
        ex = make_executor("events", context=ctx)
        ex.add_node(fox)
        ex.add_node(probe)

        def spin() -> None:
            ex.spin_once(timeout_sec=0.01)

        client = FoxgloveTestClient(fox.port)
        try:
            assert wait_for(lambda: client.rx.server_info is not None, 10.0, spin)
            assert "clientPublish" not in client.rx.server_info["capabilities"]
            client.advertise(1, "/cmd_vel", TWIST)
            for _ in range(10):
                client.publish(1, _twist(0.3))
            assert wait_for(lambda: any("clientPublish" in s["message"]
                                        for s in client.rx.statuses), 5.0, spin)
            wait_for(lambda: False, 0.5, spin)
            assert cmds.msgs == []
            # the bridge made no publisher of its own (the graph count could still
            # include an earlier test's teleop bridge that discovery has not dropped)
            assert "/cmd_vel" not in {p.topic_name for p in fox.publishers}
        finally:
            client.close()
            ex.shutdown()
            fox.destroy_node()
            probe.destroy_node()
