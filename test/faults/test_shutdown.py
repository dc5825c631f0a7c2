"""A node process stopped by SIGINT or SIGTERM while its inputs keep coming exits with
status 0, without a traceback, a FATAL or a failed publish (issue 19, item 2).

Seen before the fix: ``[slip_estimator]: Exception in 'subscriptions' callback: Failed
to publish: publisher's context is invalid`` and a traceback, once in four Ctrl-C of
the README's processes: rclpy's signal handler shut the context down while a callback
was still running and publishing.  Here 20 processes (two rounds of ten, four
different executables, each round started at once) are stopped, the first round by
SIGINT and the second by SIGTERM, while this test floods odometry, joint states and
/cmd_vel at 200 Hz, so each of them is inside a publishing callback most of the time.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.executors import Executor
from rclpy.node import Node
from sensor_msgs.msg import JointState

from slipctl.core.rover.rover_file import default_rover
from slipctl.ros import topics
from slipctl.ros.convert import time_from_ns
from test.rosutil import make_executor, ros_context, spin_for, spin_until

# processes: twenty shutdowns of node processes under traffic
pytestmark = pytest.mark.slow

#: The publishing executables of one round (the controller holds the other three nodes),
#: started at once: two rounds (SIGINT, then SIGTERM) of ten make the twenty shutdowns.
EXECUTABLES = ("controller", "slip_estimator", "velocity_compensator", "path_follower") * 2 \
    + ("controller", "slip_estimator")
NODE_NAMES = {"controller": "wheel_command_mux"}
ROUNDS = 2
#: What must not appear on a stopped process's stderr.
BAD = ("Traceback", "FATAL", "Exception in", "Failed to publish", "context is invalid")


def executable(name: str) -> list[str]:
    exe = shutil.which(name, path=str(Path(sys.executable).parent))
    return [exe] if exe else [sys.executable, "-m", "slipctl.cli.ros2", "run", "slipctl", name]


class Traffic:
    """Odometry, joint states and /cmd_vel at 200 Hz, stamped with the steady clock."""

    def __init__(self, node: Node) -> None:
        rover = default_rover()
        self._odom = node.create_publisher(Odometry, topics.ODOM, 10)
        self._joints = node.create_publisher(JointState, topics.JOINT_STATES, 10)
        self._cmd = node.create_publisher(Twist, topics.CMD_VEL, 10)
        self._names = [*rover.wheel_joints, *rover.steering_joints, *rover.roles.passive_joints]
        self._clock = node.get_clock()
        node.create_timer(0.005, self._tick)

    def _tick(self) -> None:
        stamp = time_from_ns(self._clock.now().nanoseconds)
        o = Odometry()
        o.header.stamp = stamp
        o.pose.pose.orientation.w = 1.0
        o.twist.twist.linear.x = 0.1
        j = JointState()
        j.header.stamp = stamp
        j.name = self._names
        j.position = [0.0] * len(self._names)
        j.velocity = [1.0] * len(self._names)
        cmd = Twist()
        cmd.linear.x = 0.2
        self._odom.publish(o)
        self._joints.publish(j)
        self._cmd.publish(cmd)


def stacks_of_the_stuck(procs: dict[str, subprocess.Popen[str]]) -> None:
    """Ask each process still running for its threads' stacks (SIGUSR1: run_nodes'
    faulthandler writes them to its stderr, which the failure message shows)."""
    stuck = [p for p in procs.values() if p.poll() is None]
    for p in stuck:
        p.send_signal(signal.SIGUSR1)
    if stuck:
        time.sleep(2.0)


def one_round(ex: Executor, node: Node, sig: signal.Signals, r: int) -> list[str]:
    """Start one process of each executable, stop them all with ``sig`` under traffic;
    what was unclean."""
    procs = {f"{name}#{i}": subprocess.Popen(executable(name), stdout=subprocess.DEVNULL,
                                             stderr=subprocess.PIPE, text=True,
                                             env=os.environ.copy())
             for i, name in enumerate(EXECUTABLES)}
    wanted = Counter(NODE_NAMES.get(n, n) for n in EXECUTABLES)

    def running() -> Counter[str]:
        return Counter(n for n in node.get_node_names() if n in wanted)

    try:
        # a start on a loaded machine takes long: its imports alone (numba)
        assert spin_until(ex, lambda: running() >= wanted, timeout=180.0, step=0.1), \
            {n: p.poll() for n, p in procs.items()}
        spin_for(ex, 0.5)                           # all of them busy with the traffic
        for p in procs.values():
            p.send_signal(sig)
        # the traffic goes on while they stop
        spin_until(ex, lambda: all(p.poll() is not None for p in procs.values()),
                   timeout=120.0, step=0.05)
        stacks_of_the_stuck(procs)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
    failures = []
    for name, p in procs.items():
        err = p.communicate(timeout=20)[1]
        bad = [b for b in BAD if b in err]
        if p.returncode != 0 or bad:
            failures.append(f"round {r} {name} ({sig.name}): exit {p.returncode}, {bad}:\n"
                            f"{err[-6000:]}")
    spin_until(ex, lambda: not running(), timeout=5.0, step=0.05)
    return failures


def test_twenty_shutdowns_under_traffic_are_clean(own_domain: int) -> None:
    # its own domain: a node of an earlier test's process still in the graph (its lease
    # not run out) counted as one of these and let the signals go out before the last
    # process was up (CI, session 20: a path_follower that never stopped, exit -9)
    failures: list[str] = []
    with ros_context() as ctx:
        node = Node("traffic", context=ctx)
        Traffic(node)
        ex = make_executor(ctx, node)
        for r in range(ROUNDS):
            failures += one_round(ex, node, signal.SIGINT if r % 2 == 0 else signal.SIGTERM, r)
        ex.shutdown()
        node.destroy_node()
    print(f"{ROUNDS * len(EXECUTABLES)} shutdowns under traffic, {len(failures)} unclean")
    assert not failures, "\n".join(failures)
