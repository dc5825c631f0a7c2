"""The Foxglove bridge during an in-process closed-loop run: a WebSocket client sees
every topic with its full definition, and /odom and the transforms match the sim."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pybullet as pb
import pytest
import websockets.sync.client as wsync
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from std_msgs.msg import String
from websockets.typing import Subprotocol

from sim_bridge.node import SimBridgeNode
from slipctl.bag.decoding import msgdefs
from slipctl.experiments.engine.runner import RatioCommander
from slipctl.foxglove import derived as dv
from slipctl.foxglove import tfmsg
from slipctl.foxglove.bridge import FoxgloveBridge
from slipctl.foxglove.frames import by_child, compose
from slipctl.nodes.slip_estimator import SlipEstimatorNode
from slipctl.ros.entry import make_executor
from test.rosutil import ros_context
from test.support.tf import decode_tf
from test.wsclient import SUBPROTOCOL, FoxgloveTestClient, wait_for

TERRAIN = "bumped_unsymmetrical"
PERIODS = 250            # 2.5 s of simulated time
WATCH = ("/odom", "/joint_states", dv.TF_TOPIC, dv.TF_STATIC_TOPIC, dv.DESCRIPTION_TOPIC,
         dv.TERRAIN_TOPIC, dv.MARKERS_TOPIC)


@pytest.fixture(scope="module")
def session() -> Iterator[dict[str, Any]]:
    with ros_context() as ctx:
        sim = SimBridgeNode(context=ctx, parameter_overrides=[
            Parameter("terrain", value=TERRAIN), Parameter("mode", value="lockstep")])
        nodes = [sim, RatioCommander(1.0, 2.0, context=ctx),
                 SlipEstimatorNode(context=ctx, parameter_overrides=[
                     Parameter("use_sim_time", value=True)])]
        fox = FoxgloveBridge(context=ctx, parameter_overrides=[
            Parameter("port", value=0), Parameter("derived_rate", value=0.0),
            Parameter("discovery_period", value=0.2)])
        nodes.append(fox)
        ex = make_executor("events", context=ctx)
        for n in nodes:
            ex.add_node(n)
        client = FoxgloveTestClient(fox.port)
        client.subscribe(*WATCH)

        def spin() -> None:
            ex.spin_once(timeout_sec=0.02)

        # discovery, the terrain question to sim_bridge, the client's subscriptions
        ready = wait_for(lambda: client.subscribed() >= set(WATCH)
                         and set(WATCH) <= fox.server.subscribed(), 20.0, spin)
        wait_for(lambda: False, 0.5, spin)      # ROS subscriptions matched
        truth: dict[int, dict[str, Any]] = {}
        cid, body = sim.world.client_id, sim.world.body_id
        wheels = [sim.world.joint_index(j) for j in fox.derived.frames.wheel_joints]
        for _ in range(PERIODS):
            st = sim.world.state()
            links = pb.getLinkStates(body, wheels, physicsClientId=cid)
            truth[round(st.time * 1e9)] = {
                "position": st.position.copy(), "orientation": st.orientation.copy(),
                "wheels": np.array([lk[4] for lk in links])}
            sim.step_period(ex)
        wait_for(lambda: False, 0.5, spin)      # the last messages reach the client
        client.close()
        yield {"ready": ready, "client": client, "truth": truth, "bridge": fox}
        ex.shutdown()
        for n in reversed(nodes):
            n.destroy_node()


def test_client_connected_and_subscribed(session: dict[str, Any]) -> None:
    assert session["client"].error is None, session["client"].error
    assert session["ready"], [(d["op"], d.get("message"), [
        (c["id"], c["topic"]) for c in d.get("channels", [])], d.get("channelIds"))
        for d in session["client"].log]
    info = session["client"].rx.server_info
    assert info is not None and "time" in info["capabilities"]


def test_every_topic_is_advertised_with_its_full_definition(session: dict[str, Any]) -> None:
    channels = session["client"].rx.channels
    for topic in ("/odom", "/joint_states", "/imu/data", "/clock", "/wheel_velocity_controller"
                  "/commands", "/slip_estimator/slip", "/sim/wheel_wrench/wheel_1"):
        assert topic in channels, sorted(channels)
    odom = channels["/odom"]
    assert (odom["encoding"], odom["schemaName"], odom["schemaEncoding"]) == (
        "cdr", "nav_msgs/msg/Odometry", "ros2msg")
    assert odom["schema"] == msgdefs.full_definition("nav_msgs/msg/Odometry")
    assert channels[dv.TF_TOPIC]["schema"] == tfmsg.definition()
    for topic, type_name in dv.TYPES.items():
        assert channels[topic]["schemaName"] == type_name


def test_odom_bytes_decode_with_rclpy_and_match_the_sim(session: dict[str, Any]) -> None:
    msgs = session["client"].rx.messages["/odom"]
    truth = session["truth"]
    assert len(msgs) > 0.9 * PERIODS          # raw forwarding drops (almost) nothing
    matched = 0
    for log_time, data in msgs:
        m = deserialize_message(data, Odometry)
        stamp = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
        # messages carry /clock time: the log time is the period's sim time
        assert log_time == stamp
        t = truth.get(stamp)
        if t is None:
            continue
        matched += 1
        p = m.pose.pose.position
        # no odometry noise: the published pose is the simulator's (float64 copies)
        assert np.allclose([p.x, p.y, p.z], t["position"], atol=1e-9)
    assert matched > 0.9 * len(msgs)


def test_transforms_match_the_sim(session: dict[str, Any]) -> None:
    msgs = session["client"].rx.messages[dv.TF_TOPIC]
    truth = session["truth"]
    assert len(msgs) > 0.5 * PERIODS
    links = session["bridge"].derived.frames.wheel_links
    worst = 0.0
    for _, data in msgs:
        tfs = decode_tf(data)
        base = next(t for t in tfs if t.child == "base_link")
        t = truth.get(base.stamp_ns)
        if t is None:
            continue
        assert np.allclose(base.translation, t["position"], atol=1e-9)
        for i, link in enumerate(links):
            p, _ = compose(by_child(tfs, link))
            worst = max(worst, float(np.abs(p - t["wheels"][i]).max()))
    # the kinematic chain against pybullet's own wheel link positions: the joints of
    # the simulated rover are stiff constraints, so they agree to well below 1 mm
    print(f"bridge /tf vs pybullet wheel links: worst {worst:.2e} m")
    assert worst < 1e-3, worst


def test_latched_channels_arrive(session: dict[str, Any]) -> None:
    rx = session["client"].rx.messages
    urdf = deserialize_message(rx[dv.DESCRIPTION_TOPIC][0][1], String).data
    assert "<robot" in urdf and "wheel_4_joint" in urdf
    static = decode_tf(rx[dv.TF_STATIC_TOPIC][0][1])
    assert [(t.parent, t.child) for t in static] == [("odom", "terrain")]
    assert rx[dv.TERRAIN_TOPIC] and rx[dv.MARKERS_TOPIC]


def test_only_the_sdk_subprotocol_is_accepted(session: dict[str, Any]) -> None:
    # Foxglove Studio <= 1.87 and Lichtblick <= 1.21 offer only foxglove.websocket.v1
    # (refused); Lichtblick >= 1.22.1 offers both (accepted), see docs/foxglove.md
    port = session["bridge"].port
    with pytest.raises(Exception, match="400"):
        wsync.connect(f"ws://127.0.0.1:{port}",
                      subprotocols=[Subprotocol("foxglove.websocket.v1")]).close()
    with wsync.connect(f"ws://127.0.0.1:{port}", subprotocols=[
            Subprotocol("foxglove.websocket.v1"), Subprotocol(SUBPROTOCOL)]) as ws:
        assert ws.subprotocol == SUBPROTOCOL
