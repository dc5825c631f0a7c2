"""A synthetic run with the simulator's topic set, for tests and benchmarks.

The values are chosen so the metrics have closed forms: the body moves at a
constant ``v`` [m/s] (``x = v t``), every wheel turns at ``omega_i`` [rad/s]
with effort ``tau_i(t) = tau0_i + k t`` [N*m], so the effective work over
``[t0, t1]`` is ``sum_i omega_i (tau0_i (t1 - t0) + k (t1^2 - t0^2) / 2)`` [J]
and ``/sim/effective_work`` carries that integral from 0.  Slips are constants.

Building messages needs the ROS message packages (not rclpy itself).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

from slipctl.core import stamps

WHEELS = ("wheel_1_joint", "wheel_2_joint", "wheel_3_joint", "wheel_4_joint")
STEERING = ("steering_1_joint", "steering_2_joint", "steering_3_joint", "steering_4_joint")
JOINTS = (*WHEELS, *STEERING, "rocker_left_joint", "rocker_right_joint")


@dataclass(frozen=True)
class SynthTopic:
    """One topic of the set: name, type (``pkg/msg/Type``), rate [Hz]."""

    topic: str
    type_name: str
    rate_hz: float


def topic_set(clock_hz: float = 1000.0, control_hz: float = 100.0,
              estimator: bool = False) -> list[SynthTopic]:
    """The simulator's full topic set (plus ``/slip_estimator/slip`` if ``estimator``)."""
    out = [SynthTopic("/clock", "rosgraph_msgs/msg/Clock", clock_hz)]
    c = control_hz
    out += [SynthTopic("/joint_states", "sensor_msgs/msg/JointState", c),
            SynthTopic("/odom", "nav_msgs/msg/Odometry", c),
            SynthTopic("/imu/data", "sensor_msgs/msg/Imu", c),
            SynthTopic("/sim/slip", "std_msgs/msg/Float64MultiArray", c),
            SynthTopic("/sim/effective_work", "std_msgs/msg/Float64", c)]
    out += [SynthTopic(f"/sim/wheel_wrench/wheel_{i}", "geometry_msgs/msg/WrenchStamped", c)
            for i in range(1, 5)]
    out += [SynthTopic("/wheel_velocity_controller/commands",
                       "std_msgs/msg/Float64MultiArray", c),
            SynthTopic("/steering_position_controller/commands",
                       "std_msgs/msg/Float64MultiArray", c),
            SynthTopic("/cmd_vel", "geometry_msgs/msg/Twist", c)]
    if estimator:
        out.append(SynthTopic("/slip_estimator/slip", "std_msgs/msg/Float64MultiArray", c))
    return out


@dataclass(frozen=True)
class SynthRun:
    """Closed-form run parameters (SI units)."""

    v: float = 0.05                                         # body speed [m/s]
    omega: tuple[float, ...] = (0.30, 0.31, 0.32, 0.33)     # wheel rates [rad/s]
    tau0: tuple[float, ...] = (5.0, 6.0, 7.0, 8.0)          # efforts at t=0 [N*m]
    k: float = 0.1                                          # effort slope [N*m/s]
    slip: tuple[float, ...] = (0.10, 0.20, 0.15, 0.25)      # true slips [-]
    est_slip: tuple[float, ...] = (0.11, 0.19, 0.16, 0.24)  # estimated slips [-]
    t_start: float = 0.0                                    # sim time of the first sample [s]
    extra: dict[str, Any] = field(default_factory=dict)

    def work(self, t0: float, t1: float) -> float:
        """Effective work over [t0, t1] [J] (closed form, see the module docstring)."""
        return sum(w * (tz * (t1 - t0) + self.k * (t1 * t1 - t0 * t0) / 2.0)
                   for w, tz in zip(self.omega, self.tau0, strict=True))

    def message(self, topic: str, t: float) -> Any:
        """The message of ``topic`` at sim time ``t`` [s]."""
        from builtin_interfaces.msg import Time
        from geometry_msgs.msg import Twist, WrenchStamped
        from nav_msgs.msg import Odometry
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import Imu, JointState
        from std_msgs.msg import Float64, Float64MultiArray

        sec, nanosec = stamps.from_seconds(t)
        stamp = Time(sec=sec, nanosec=nanosec)
        if topic == "/clock":
            return Clock(clock=stamp)
        if topic == "/joint_states":
            m = JointState()
            m.header.stamp = stamp
            m.name = list(JOINTS)
            m.position = [w * t for w in self.omega] + [0.0] * 6
            m.velocity = list(self.omega) + [0.0] * 6
            m.effort = [tz + self.k * t for tz in self.tau0] + [0.0] * 6
            return m
        if topic == "/odom":
            o = Odometry()
            o.header.stamp = stamp
            o.header.frame_id = "odom"
            o.child_frame_id = "base_link"
            o.pose.pose.position.x = self.v * t
            o.pose.pose.orientation.w = 1.0
            o.twist.twist.linear.x = self.v
            return o
        if topic == "/imu/data":
            i = Imu()
            i.header.stamp = stamp
            i.header.frame_id = "imu_link"
            i.orientation.w = 1.0
            i.linear_acceleration.z = 3.711
            return i
        if topic == "/sim/slip":
            return Float64MultiArray(data=list(self.slip))
        if topic == "/slip_estimator/slip":
            return Float64MultiArray(data=list(self.est_slip))
        if topic == "/sim/effective_work":
            return Float64(data=self.work(self.t_start, t))
        if topic.startswith("/sim/wheel_wrench/wheel_"):
            w = WrenchStamped()
            w.header.stamp = stamp
            w.header.frame_id = topic.rsplit("/", 1)[1]
            w.wrench.force.z = 120.0
            w.wrench.torque.y = self.tau0[int(topic[-1]) - 1] + self.k * t
            return w
        if topic == "/wheel_velocity_controller/commands":
            return Float64MultiArray(data=list(self.omega))
        if topic == "/steering_position_controller/commands":
            return Float64MultiArray(data=[0.0] * 4)
        if topic == "/cmd_vel":
            tw = Twist()
            tw.linear.x = self.v
            return tw
        raise KeyError(f"no synthetic message for topic {topic!r}")


def schedule(topics: list[SynthTopic], duration: float, t_start: float = 0.0
             ) -> Iterator[tuple[float, SynthTopic]]:
    """(sim time [s], topic) of every message of a run of ``duration`` [s], time-ordered.

    Each topic publishes at ``t_start + n / rate`` for n = 0, 1, ... while < duration.
    """
    events: list[tuple[float, int, SynthTopic]] = []
    for order, tp in enumerate(topics):
        n = round(duration * tp.rate_hz)
        events.extend((t_start + i / tp.rate_hz, order, tp) for i in range(n))
    events.sort(key=lambda e: (e[0], e[1]))
    for t, _, tp in events:
        yield t, tp


def write_bag(path: str, duration: float = 2.0, run: SynthRun | None = None,
              topics: list[SynthTopic] | None = None, real_time_factor: float = 1.0,
              t0_ns: int = 1_700_000_000_000_000_000, **writer_kw: Any) -> dict[str, int]:
    """Write a synthetic run to ``path`` with our writer; returns the per-topic counts.

    Log times: ``t0_ns + t / real_time_factor`` (a lockstep sim runs faster than real
    time: factor > 1).
    """
    from rclpy.serialization import serialize_message

    from slipctl.bag.container.writer import BagWriter, QosProfile

    run = run or SynthRun()
    topics = topics if topics is not None else topic_set()
    with BagWriter(path, **writer_kw) as w:
        for tp in topics:
            w.add_topic(tp.topic, tp.type_name, [QosProfile()])
        for t, tp in schedule(topics, duration, run.t_start):
            lt = t0_ns + round((t - run.t_start) / real_time_factor * 1e9)
            w.write(tp.topic, serialize_message(run.message(tp.topic, t)), lt)
        return w.counts()


def publish(duration: float = 3.0, clock_hz: float = 1000.0, control_hz: float = 100.0,
            depth: int = 10, wait_for: int = 1, timeout: float = 30.0,
            estimator: bool = False, wait_topics: list[str] | None = None) -> dict[str, int]:
    """Publish the synthetic topic set in real time (a stand-in for the simulator).

    Waits until every topic (or each of ``wait_topics``) has ``wait_for``
    subscriptions (at most ``timeout`` [s]),
    publishes for ``duration`` [s] of sim time = wall time, and returns the counts
    published per topic (also printed as JSON on stdout).  Needs rclpy.
    """
    import json
    import sys
    import time

    import rclpy
    from rclpy.qos import QoSProfile
    from rclpy.serialization import serialize_message

    from slipctl.ros.msgtypes import message_class

    topics = topic_set(clock_hz, control_hz, estimator)
    run = SynthRun()
    rclpy.init()
    node = rclpy.create_node("synthetic_sim")
    pubs = {tp.topic: node.create_publisher(message_class(tp.type_name), tp.topic,
                                            QoSProfile(depth=depth)) for tp in topics}
    end = time.monotonic() + timeout
    waited = [pubs[t] for t in wait_topics] if wait_topics else list(pubs.values())
    while time.monotonic() < end and any(p.get_subscription_count() < wait_for
                                         for p in waited):
        time.sleep(0.05)
    time.sleep(0.3)  # let the subscriptions' readers match
    counts = dict.fromkeys(pubs, 0)
    plan = [(t, tp.topic, serialize_message(run.message(tp.topic, t)))
            for t, tp in schedule(topics, duration)]
    start = time.monotonic()
    for t, topic, data in plan:
        delay = start + t - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        pubs[topic].publish(data)
        counts[topic] += 1
    time.sleep(0.5)
    node.destroy_node()
    rclpy.shutdown()
    json.dump(counts, sys.stdout)
    sys.stdout.write("\n")
    sys.stdout.flush()
    return counts
