"""The sim bridge's topics for one control period (no pybullet: records in, messages out).

In publishing order: ``/clock``, the sim-only truth under ``/sim/`` (only the topics
somebody subscribes to), ``/joint_states``, ``/imu/data`` and, last, ``/odom`` (the
controller chain runs on ``/odom``).  One reusable message object per topic:
``publish`` serializes at call time, so refilling it next period is safe.
"""

from __future__ import annotations

from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64, Float64MultiArray

from sim_bridge import messages as conv
from sim_bridge.state import SimState
from slipctl.ros import topics
from slipctl.ros.freshness import clock_qos

TRUTH_ARRAYS = ("slip", "slip_angle", "sinkage", "soil_region")
TRUTH_RECHECK = 10      # periods between look-ups of who subscribes to the truth topics


class StatePublishers:
    """Publishers of the driver topics and the truth of one simulated rover.

    Parameters
    ----------
    node : the bridge node that owns the publishers.
    wheel_links : frame id of each wheel's link (the wrench messages' frames).
    """

    def __init__(self, node: Node, wheel_links: list[str]) -> None:
        # liveliness asserted by DDS with a short lease: the controller's watchdog
        # tells a stalled simulator (alive) from a killed one (slipctl.ros.freshness)
        self._clock = node.create_publisher(Clock, topics.CLOCK, clock_qos())
        self._truth = {name: node.create_publisher(Float64MultiArray, f"/sim/{name}", 10)
                       for name in TRUTH_ARRAYS}
        self._normals = node.create_publisher(Float64MultiArray, "/sim/contact_normals", 10)
        self._wheel_links = wheel_links
        n = len(wheel_links)
        self._wrench = [node.create_publisher(WrenchStamped, f"/sim/wheel_wrench/wheel_{i}",
                                              10) for i in range(1, n + 1)]
        self._work = node.create_publisher(Float64, "/sim/effective_work", 10)
        self._truth_all = [*self._truth.values(), self._normals, *self._wrench, self._work]
        self._imu_wanted = True
        self._listeners: list[bool] = []
        self._periods = 0
        self._joints = node.create_publisher(JointState, topics.JOINT_STATES, 10)
        self._imu = node.create_publisher(Imu, topics.IMU, 10)
        self._odom = node.create_publisher(Odometry, topics.ODOM, 10)
        self._msg_wrench = [WrenchStamped() for _ in range(n)]
        self._msg_work = Float64()
        self._msg_imu = Imu()

    def publish(self, state: SimState, reading: conv.OdomReading | None, truth: bool) -> None:
        """Publish one period: ``state``, odometry ``reading`` (None: the exact truth),
        and the truth topics if ``truth``."""
        ns = conv.sim_stamp_ns(state.time)         # one stamp for the period's messages
        self._clock.publish(conv.clock(state, ns))
        if self._periods % TRUTH_RECHECK == 0:
            # /imu/data only while someone listens (the controller does not)
            self._imu_wanted = self._imu.get_subscription_count() > 0
        if truth:
            self._publish_truth(state)
        self._periods += 1
        self._joints.publish(conv.joint_states(state, ns))
        if self._imu_wanted:
            self._imu.publish(conv.imu(state, self._msg_imu, stamp=conv.sim_stamp(state.time)))
        self._odom.publish(conv.odometry(state, reading, ns))

    def _publish_truth(self, state: SimState) -> None:
        # truth topics only while someone listens (each publish costs ~5-10 us);
        # who listens is looked up every TRUTH_RECHECK periods
        if self._periods % TRUTH_RECHECK == 0 or not self._listeners:
            self._listeners = [p.get_subscription_count() > 0 for p in self._truth_all]
        wanted = self._listeners
        w = state.wheels
        arrays = (w.slip, w.slip_angle, w.sinkage, w.soil_region)
        for i, (name, values) in enumerate(zip(TRUTH_ARRAYS, arrays, strict=True)):
            if wanted[i]:
                self._truth[name].publish(conv.wheel_array(values))
        m = len(TRUTH_ARRAYS)
        if wanted[m]:
            self._normals.publish(conv.contact_normals(state))
        n = len(self._wrench)
        stamp = conv.sim_stamp(state.time) if any(wanted[m + 1:m + 1 + n]) else None
        for k in range(n):
            if wanted[m + 1 + k]:
                self._wrench[k].publish(conv.wheel_wrench(
                    state, k, self._wheel_links[k], self._msg_wrench[k], stamp))
        if wanted[m + 1 + n]:
            self._work.publish(conv.effective_work(state, self._msg_work))
