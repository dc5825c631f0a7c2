"""Property test: random finite and non-finite values, shapes and stamps on every
controller input topic never crash a node nor reach the driver as an unsafe command."""

from __future__ import annotations

import math
from typing import Any

import hypothesis.strategies as st
from geometry_msgs.msg import Twist, TwistStamped
from hypothesis import HealthCheck, given, settings
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from slipctl.nodes.controller import CONTROLLER_NODES
from slipctl.ros import topics
from slipctl.ros.convert import time_from_ns
from slipctl.ros.entry import make_executor
from test.faults.rig import OMEGA_MAX, ROVER, STEERING_LIMIT
from test.rosutil import Collector, ros_context, spin_for, spin_until

JOINTS = [*ROVER.wheel_joints, *ROVER.steering_joints, *ROVER.roles.passive_joints, "other_joint"]
#: Any float, with the edge values weighted in; and a plausible one.
ANY = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                st.sampled_from([0.0, -0.0, 1e300, -1e300, 1e-300, math.nan, math.inf]))
SANE = st.floats(-1.0, 1.0)
VALUE = st.one_of(ANY, SANE, SANE)
ARRAY = st.lists(VALUE, max_size=24)
#: Stamp offsets from now [s]: on time, late, early, far off, before the epoch.
OFFSET = st.one_of(st.just(0.0), st.floats(-5.0, 5.0), st.sampled_from([86_400.0, -1e9]))

FINITE = st.one_of(SANE, st.sampled_from([1e300, -1e300, 2.0 ** 31, 1e9, -1.0, 0.5]))
#: Wheel targets: any array, or one of the right length with odd content where the
#: codec keeps its flag and stamp.
STRUCTURED = st.tuples(st.lists(SANE, min_size=17, max_size=17),
                       st.lists(FINITE, min_size=3, max_size=3)).map(lambda t: [*t[0], *t[1]])
TARGETS = st.one_of(ARRAY, st.lists(VALUE, min_size=20, max_size=20), STRUCTURED, STRUCTURED)


@st.composite
def joint_payload(draw: st.DrawFn) -> tuple[list[str], list[float], list[float], list[float]]:
    """Names with arrays mostly of their length (sometimes empty or not)."""
    names = draw(st.lists(st.sampled_from(JOINTS), max_size=12))
    n = len(names)
    sized = st.one_of(st.lists(VALUE, min_size=n, max_size=n), st.just([]), ARRAY)
    return names, draw(sized), draw(sized), draw(sized)


EVENT = st.one_of(
    st.tuples(st.just("odom"), st.lists(VALUE, min_size=13, max_size=13), OFFSET),
    st.tuples(st.just("joints"), joint_payload(), OFFSET),
    st.tuples(st.just("cmd"), st.lists(VALUE, min_size=2, max_size=2), OFFSET),
    st.tuples(st.just("cmd_c"), st.lists(VALUE, min_size=2, max_size=2), OFFSET),
    st.tuples(st.just("targets"), TARGETS, OFFSET),
    st.tuples(st.just("slip"), st.lists(VALUE, max_size=6), OFFSET),
    st.tuples(st.just("beta"), st.lists(VALUE, max_size=6), OFFSET),
)


def _stamp(now_ns: int, offset: float) -> Any:
    return time_from_ns(max(0, min(now_ns + int(offset * 1e9), 2 ** 62)) % (2 ** 31 * 10**9))


def _message(kind: str, payload: Any, offset: float, now_ns: int) -> Any:
    if kind == "odom":
        o = Odometry()
        o.header.stamp = _stamp(now_ns, offset)
        p, q = o.pose.pose.position, o.pose.pose.orientation
        v, w = o.twist.twist.linear, o.twist.twist.angular
        p.x, p.y, p.z, q.x, q.y, q.z, q.w, v.x, v.y, v.z, w.x, w.y, w.z = payload
        return o
    if kind == "joints":
        names, pos, vel, eff = payload
        j = JointState()
        j.header.stamp = _stamp(now_ns, offset)
        j.name, j.position, j.velocity, j.effort = list(names), pos, vel, eff
        return j
    if kind == "cmd":
        t = Twist()
        t.linear.x, t.angular.z = payload
        return t
    if kind == "cmd_c":
        ts = TwistStamped()
        ts.header.stamp = _stamp(now_ns, offset)
        ts.twist.linear.x, ts.twist.angular.z = payload
        return ts
    return Float64MultiArray(data=payload)


def _valid(now_ns: int) -> list[tuple[str, Any]]:
    """One period of plausible driver data, so the nodes also compute real commands."""
    o = Odometry()
    o.header.stamp = time_from_ns(now_ns)
    o.pose.pose.orientation.w = 1.0
    o.twist.twist.linear.x = 0.15
    j = JointState()
    j.header.stamp = time_from_ns(now_ns)
    j.name = JOINTS[:10]
    j.position = [0.0] * 10
    j.velocity = [1.8] * 4 + [0.0] * 6
    t = Twist()
    t.linear.x = 0.2
    return [("joints", j), ("odom", o), ("cmd", t)]


def test_random_input_never_crashes_nor_commands_unsafely() -> None:
    with ros_context() as ctx:
        # the inverse kinematics with compensate_slip_angle on, so that it reads (and
        # is fed random) slip angles too
        extra = {"InverseKinematicsNode": [Parameter("compensate_slip_angle", value=True)]}
        nodes = [cls(context=ctx, parameter_overrides=[
            Parameter("use_sim_time", value=False), *extra.get(cls.__name__, [])])
            for cls in CONTROLLER_NODES]
        probe = Node("fuzzer", context=ctx)
        types = {"odom": (Odometry, topics.ODOM), "joints": (JointState, topics.JOINT_STATES),
                 "cmd": (Twist, topics.CMD_VEL),
                 "cmd_c": (TwistStamped, topics.CMD_VEL_COMPENSATED),
                 "targets": (Float64MultiArray, topics.WHEEL_TARGETS),
                 "slip": (Float64MultiArray, topics.SLIP),
                 "beta": (Float64MultiArray, topics.SLIP_ANGLE)}
        pubs = {k: probe.create_publisher(t, name, 100) for k, (t, name) in types.items()}
        wheels = Collector(probe, Float64MultiArray, topics.WHEEL_COMMANDS, depth=1000)
        steer = Collector(probe, Float64MultiArray, topics.STEERING_COMMANDS, depth=1000)
        ex = make_executor("events", context=ctx)
        for n in (*nodes, probe):
            ex.add_node(n)
        assert spin_until(ex, lambda: all(p.get_subscription_count() > 0
                                          for p in pubs.values()), timeout=10.0)
        sent = [0]

        @settings(max_examples=60, deadline=None, database=None,
                  suppress_health_check=list(HealthCheck))
        @given(events=st.lists(EVENT, min_size=4, max_size=12))
        def feed(events: list[tuple[str, Any, float]]) -> None:
            now = probe.get_clock().now().nanoseconds
            for kind, msg in _valid(now):
                pubs[kind].publish(msg)
            for kind, payload, offset in events:
                pubs[kind].publish(_message(kind, payload, offset, now))
                sent[0] += 1
            spin_for(ex, 0.03)      # an exception in any node callback fails here

        feed()
        spin_for(ex, 0.3)
        ex.shutdown()
        for n in (*nodes, probe):
            n.destroy_node()
    assert sent[0] >= 200, sent
    assert wheels.msgs, "the controller answered nothing"
    for m in wheels.msgs:
        assert len(m.data) == 4
        assert all(math.isfinite(v) and abs(v) <= OMEGA_MAX + 1e-9 for v in m.data), m
    for m in steer.msgs:
        assert len(m.data) == 4
        assert all(math.isfinite(v) and abs(v) <= STEERING_LIMIT + 1e-9
                   for v in m.data), m
