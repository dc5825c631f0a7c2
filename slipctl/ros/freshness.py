"""Is an input fresh?  The clock rules of docs/safety.md (judged by
:func:`slipctl.core.control.stop.staleness`), fed from the node's clocks.

* On a real rover (``use_sim_time`` false) an input is stale when it has not
  arrived for ``timeout`` seconds of the steady clock: the ROS clock is the system
  clock, which may be set or slewed, so it is not used to judge.
* Under ``use_sim_time`` an input is stale when the ROS (simulated) clock has run
  ``timeout`` seconds past its arrival: a simulator in lockstep pauses its clock
  and its sensors together while it steps, however slowly the machine runs, and a
  wall-clock rule would fire inside a healthy run and make it non-deterministic.
  The steady clock judges only once the simulator is known to be gone: the
  liveliness of its ``/clock`` writer, asserted by DDS itself, is lost
  (:class:`ClockLiveliness`).  A simulator whose ``/clock`` offers no liveliness
  lease cannot be told from a paused one; its own command timeout must stop it.
"""

from __future__ import annotations

import time

from rclpy.duration import Duration
from rclpy.event_handler import (
    QoSLivelinessChangedInfo,
    QoSRequestedIncompatibleQoSInfo,
    SubscriptionEventCallbacks,
)
from rclpy.node import Node
from rclpy.qos import LivelinessPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from slipctl.core.control.stop import Arrival, ClockStepWatch, StopInputs, staleness, stop_reasons
from slipctl.ros import topics
from slipctl.ros.logs import ros_seconds

#: Liveliness lease [s] the simulator offers on /clock (the sim bridge's publisher):
#: a killed simulator is noticed this long after it died; a living one must have DDS
#: starved this long to be taken for dead.
CLOCK_LEASE = 0.25


def clock_qos() -> QoSProfile:
    """QoS of a simulator's /clock publisher: liveliness asserted by DDS itself (not
    the Python thread) with a lease of :data:`CLOCK_LEASE`, so a stalled but living
    simulator stays alive and a killed one is noticed within the lease."""
    return QoSProfile(depth=10, liveliness=LivelinessPolicy.AUTOMATIC,
                      liveliness_lease_duration=Duration(seconds=CLOCK_LEASE))


class ClockLiveliness:
    """Whether the simulator publishing /clock is alive, from DDS liveliness.

    ``alive`` is None while unknown (no writer matched with a lease), then True or
    False (the writer's lease expired, or it was destroyed).  Only meaningful under
    ``use_sim_time``.  A /clock writer in this very process (the experiment runner
    puts the simulator beside the controller) is asserted only when it writes, so a
    pause would read as lost liveliness; but it cannot die while this node lives:
    :meth:`gone` never reports it gone.
    """

    def __init__(self, node: Node, lease: float) -> None:
        self._node = node
        self.alive: bool | None = None
        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                         liveliness=LivelinessPolicy.AUTOMATIC,
                         liveliness_lease_duration=Duration(seconds=max(lease, CLOCK_LEASE)))
        # raw: only the liveliness events matter, the messages are not even decoded
        self._told = False
        node.create_subscription(Clock, topics.CLOCK, lambda _m: None, qos, raw=True,
                                 event_callbacks=SubscriptionEventCallbacks(
                                     liveliness=self._changed,
                                     incompatible_qos=self._no_lease))

    def _changed(self, info: QoSLivelinessChangedInfo) -> None:
        self.alive = info.alive_count > 0

    def _no_lease(self, _info: QoSRequestedIncompatibleQoSInfo) -> None:
        # rclpy's own line ("No messages will be received from it") is true of this
        # probe only: the node's clock has its own subscription.  Said once, plainly.
        if not self._told:
            self._told = True
            self._node.get_logger().info(
                "this /clock offers no liveliness lease (a default-QoS publisher: a "
                "Gazebo bridge, a bag player): a dead simulator is caught only by the "
                "input timeouts")

    def _local_clock(self) -> bool:
        """Whether a /clock writer shares this node's DDS participant (process)."""
        mine = [bytes(e.endpoint_gid)[:12] for e in
                self._node.get_publishers_info_by_topic("/rosout")
                if e.node_name == self._node.get_name()]
        return bool(mine) and any(bytes(e.endpoint_gid)[:12] in mine for e in
                                  self._node.get_publishers_info_by_topic(topics.CLOCK))

    def gone(self) -> bool:
        """The simulator is known to be gone (not merely paused)."""
        return self.alive is False and not self._local_clock()


class Freshness:
    """Arrival record of one input of ``node``, judged by the module's clock rules.

    Under ``use_sim_time`` the steady-clock rule needs ``liveliness`` and applies only
    once it says the simulator is gone; without it (nodes that do not stop the wheels
    themselves) only the simulated clock judges.
    """

    def __init__(self, node: Node, sim_time: bool,
                 liveliness: ClockLiveliness | None = None) -> None:
        self._node = node
        self.sim_time = sim_time
        self._liveliness = liveliness
        self._ros: float | None = None
        self._steady: float | None = None

    @property
    def received(self) -> bool:
        """Whether the input has arrived at least once."""
        return self._steady is not None

    def mark(self) -> None:
        """The input arrived now."""
        self._ros = ros_seconds(self._node)
        self._steady = time.monotonic()

    def arrival(self, now: float | None = None) -> Arrival:
        """How long ago the input last arrived, on the steady and the ROS clock [s]
        (``now``: the ROS clock's time [s] already read, None: read it)."""
        if self._steady is None or self._ros is None:
            return Arrival(None, None)
        ros_now = ros_seconds(self._node) if now is None else now
        return Arrival(time.monotonic() - self._steady, ros_now - self._ros)

    def stale(self, timeout: float, now: float | None = None) -> str:
        """Why the input is stale after ``timeout`` [s] (empty string: it is fresh), by
        :func:`slipctl.core.control.stop.staleness` (``now``: as :meth:`arrival`)."""
        live = self._liveliness
        return staleness(self.arrival(now), timeout, sim_time=self.sim_time,
                         clock_gone=None if live is None else live.gone)


class StopFacts:
    """What the stop rule (:func:`slipctl.core.control.stop.stop_reasons`) looks at, for
    the wheel command mux: the arrival of its ``inputs`` (:class:`Freshness`, with the
    /clock liveliness under ``use_sim_time``, accepting leases up to ``clock_lease``
    [s]), the ROS clock's steps back, the e-stop, a standstill /cmd_vel and the stamp
    [s] of the latest targets; :meth:`faults` gathers them at one instant."""

    def __init__(self, node: Node, clock_lease: float,
                 inputs: tuple[str, ...] = ("targets", "slip", "cmd_vel")) -> None:
        self._node = node
        self.sim_time = bool(node.get_parameter("use_sim_time").value)
        live = ClockLiveliness(node, clock_lease) if self.sim_time else None
        self.fresh = {k: Freshness(node, self.sim_time, live) for k in inputs}
        self._clock_watch = ClockStepWatch(ros_seconds(node))
        self.estop = False
        self.standstill = False                   # the latest /cmd_vel asks to stand
        self.targets_stamp = 0.0                  # stamp [s] of the latest targets

    def clocks(self) -> tuple[float, float | None]:
        """The steady clock [s] and, under ``use_sim_time``, the simulated one [s] (None
        on a real rover): what a commanded standstill's wind-down counts on
        (:class:`slipctl.core.control.stop.Deceleration`)."""
        return time.monotonic(), (ros_seconds(self._node) if self.sim_time else None)

    def faults(self, timeout: float, needs: tuple[str, ...], no_targets: str = ""
               ) -> tuple[str, ...]:
        """Why the law must not run now (empty: it may), with ``needs`` the inputs the
        law in force needs fresh within ``timeout`` [s] (``input_timeout``)."""
        now = ros_seconds(self._node)
        driver = self.sim_time and self.fresh["targets"].received
        return stop_reasons(StopInputs(
            timeout=timeout, estop=self.estop, standstill=self.standstill,
            clock_fault=self._clock_watch.update(now),
            stale={name: self.fresh[name].stale(timeout, now) for name in needs},
            no_targets=no_targets, lead=self.targets_stamp - now if driver else None))
