"""The executables as processes: nothing arriving on a topic or a command line ends
one with a traceback (issue: crashes on one message)."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray

from slipctl.ros import topics
from slipctl.ros.convert import time_from_ns
from test.rosutil import (
    Collector,
    make_executor,
    ros_context,
    spin_for,
    spin_until,
    wait_for_nodes,
)
from test.test_node_processes import ros2

# processes: every test starts node processes
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
BIG, NAN = 1e300, math.nan


@contextmanager
def process(*args: str) -> Iterator[subprocess.Popen[str]]:
    proc = subprocess.Popen([*ros2(), "run", "slipctl", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=os.environ.copy())
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


def stop(proc: subprocess.Popen[str]) -> str:
    """SIGINT the process; its stderr.  It must have been alive until then."""
    assert proc.poll() is None, proc.communicate()[1]
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=20)
    assert proc.returncode == 0, err
    return err


def odometry(stamp_ns: int, **fields: float) -> Odometry:
    o = Odometry()
    o.header.stamp = time_from_ns(stamp_ns)
    o.pose.pose.orientation.w = 1.0
    o.twist.twist.linear.x = 0.1
    for path, value in fields.items():
        obj: Any = o
        *parents, leaf = path.split("__")
        for p in parents:
            obj = getattr(obj, p)
        setattr(obj, leaf, value)
    return o


def hostile_odometry(now: int) -> list[Odometry]:
    return [
        odometry(now, pose__pose__orientation__x=BIG),
        odometry(now, pose__pose__orientation__w=0.0),
        odometry(now, pose__pose__position__x=BIG),
        odometry(now, pose__pose__position__x=1e6),
        odometry(now, twist__twist__linear__x=1e3),
        odometry(now, twist__twist__angular__z=NAN),
        odometry(now + 86_400 * 1_000_000_000),
        odometry(0),
    ]


def hostile_joints(now: int) -> list[JointState]:
    out = []
    for names, pos, vel in ((["a", "a"], [0.0, 0.0], []), (["wheel_1_joint"], [0.0, 1.0], []),
                            (["wheel_1_joint", "rocker_left_joint"], [BIG, NAN], [BIG, BIG]),
                            ([], [], [])):
        j = JointState()
        j.header.stamp = time_from_ns(now)
        j.name, j.position, j.velocity = names, pos, vel
        out.append(j)
    return out


def flood(node: Node, seconds: float, ex: Any) -> None:
    """Publish every kind of hostile input on every controller topic for ``seconds``."""
    pubs = {
        "odom": node.create_publisher(Odometry, topics.ODOM, 10),
        "joints": node.create_publisher(JointState, topics.JOINT_STATES, 10),
        "cmd": node.create_publisher(Twist, topics.CMD_VEL, 10),
        "cmd_c": node.create_publisher(TwistStamped, topics.CMD_VEL_COMPENSATED, 10),
        "targets": node.create_publisher(Float64MultiArray, topics.WHEEL_TARGETS, 10),
        "slip": node.create_publisher(Float64MultiArray, topics.SLIP, 10),
        "beta": node.create_publisher(Float64MultiArray, topics.SLIP_ANGLE, 10),
    }
    assert spin_until(ex, lambda: all(p.get_subscription_count() > 0 for k, p in pubs.items()
                                      if k not in ("cmd_c", "targets", "slip", "beta")
                                      ), timeout=10.0)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        now = node.get_clock().now().nanoseconds
        for o in hostile_odometry(now):
            pubs["odom"].publish(o)
        for j in hostile_joints(now):
            pubs["joints"].publish(j)
        t = Twist()
        t.linear.x, t.angular.z = BIG, NAN
        pubs["cmd"].publish(t)
        ts = TwistStamped()
        ts.header.stamp = time_from_ns(now)
        ts.twist.linear.x = NAN
        pubs["cmd_c"].publish(ts)
        for data in ([NAN] * 20, [1.0] * 3, [BIG] * 20, []):
            pubs["targets"].publish(Float64MultiArray(data=data))
            pubs["slip"].publish(Float64MultiArray(data=data[:4]))
            pubs["beta"].publish(Float64MultiArray(data=data[:4]))
        spin_for(ex, 0.02)


def test_controller_process_survives_hostile_topics() -> None:
    with process("controller") as proc, ros_context() as ctx:
        assert wait_for_nodes(["wheel_command_mux"])
        node = Node("attacker", context=ctx)
        wheels = Collector(node, Float64MultiArray, topics.WHEEL_COMMANDS)
        ex = make_executor(ctx, node)
        flood(node, 3.0, ex)
        spin_for(ex, 0.5)
        err = stop(proc)
    assert "Traceback" not in err and "RuntimeWarning" not in err
    assert "odometry dropped" in err and "joint state dropped" in err
    # all it sent were stops: nothing plausible ever arrived
    assert wheels.msgs and all(list(m.data) == [0.0] * 4 for m in wheels.msgs)


def test_path_follower_survives_and_keeps_its_mission() -> None:
    with process("path_follower", "--ros-args", "-p", "path_length:=5.0") as proc, \
            ros_context() as ctx:
        assert wait_for_nodes(["path_follower"])
        node = Node("attacker", context=ctx)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        flags: list[bool] = []
        node.create_subscription(Bool, "/path_follower/done", lambda m: flags.append(m.data),
                                 latched)
        cmds = Collector(node, Twist, topics.CMD_VEL)
        ex = make_executor(ctx, node)
        pub = node.create_publisher(Odometry, topics.ODOM, 10)
        assert spin_until(ex, lambda: pub.get_subscription_count() > 0, timeout=10.0)
        for k in range(60):
            now = node.get_clock().now().nanoseconds
            pub.publish(odometry(now, pose__pose__position__x=0.002 * k))
            if k == 30:                       # one absurd pose, then others
                for o in hostile_odometry(now):
                    pub.publish(o)
            spin_for(ex, 0.02)
        spin_for(ex, 0.3)
        err = stop(proc)
    assert "Traceback" not in err
    assert flags and flags[-1] is False            # the mission did not end
    assert cmds.msgs and cmds.msgs[-1].linear.x > 0.0


@pytest.mark.parametrize(("args", "match"), [
    (["controller", "--ros-args", "--params-file", "BAD"], "is not valid YAML"),
    (["controller", "--ros-args", "--params-file", "/nonexistent/p.yaml"], "does not exist"),
    (["velocity_compensator", "--ros-args", "-p", "kp:=abc"], "kp"),
    (["velocity_compensator", "--ros-args", "-p", "trigger:=ODOM", "-p", "kp:=-1.0"],
     "velocity_compensator: parameter 'kp' refused"),
    (["sim_bridge", "--ros-args", "-p", "contact:=SOFT"], "contact"),
])
def test_bad_command_lines_are_one_clear_line(tmp_path: Path, args: list[str],
                                              match: str) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("controller:\n  ros__parameters:\n    kp: [1, 2\n")
    args = [str(bad) if a == "BAD" else a for a in args]
    with process(*args) as proc:
        _, err = proc.communicate(timeout=30)
    assert proc.returncode == 2, err
    assert match in err and "Traceback" not in err
    assert len([line for line in err.splitlines() if "error" in line.lower()]) == 1, err


@pytest.mark.parametrize("choice", [("recorder", "compression:=ZSTD"),
                                    ("velocity_compensator", "trigger:=ODOM"),
                                    ("sim_bridge", "contact:=RIGID")])
def test_choices_in_any_case_are_accepted(tmp_path: Path, choice: tuple[str, str]) -> None:
    exe, param = choice
    extra = ["-o", str(tmp_path / "b.mcap")] if exe == "recorder" else []
    with process(exe, *extra, "--ros-args", "-p", param) as proc:
        assert wait_for_nodes([exe])
        err = stop(proc)
    assert "Traceback" not in err


def test_a_killed_sim_bridge_gets_zeros_soon() -> None:
    # the case: with use_sim_time the watchdog ran on the clock the dead
    # bridge no longer sent, and no zero command ever followed
    from rclpy.parameter import Parameter

    from slipctl.nodes.controller import CONTROLLER_NODES
    from slipctl.nodes.path_follower import PathFollowerNode
    from slipctl.ros.convert import WATCHDOG, command_tag
    from slipctl.ros.entry import make_executor as events_executor
    from slipctl.ros.freshness import CLOCK_LEASE
    from slipctl.ros.timeouts import INPUT_TIMEOUT

    with process("sim_bridge", "--ros-args", "-p", "lockstep_timeout:=0.5") as proc, \
            ros_context() as ctx:
        sim = [Parameter("use_sim_time", value=True)]
        nodes = [cls(context=ctx, parameter_overrides=sim) for cls in CONTROLLER_NODES]
        nodes.append(PathFollowerNode(context=ctx, parameter_overrides=sim))
        probe = Node("probe", context=ctx)
        got: list[tuple[float, int | None, list[float]]] = []
        probe.create_subscription(Float64MultiArray, topics.WHEEL_COMMANDS, lambda m: got.append(
            (time.monotonic(), command_tag(m), list(m.data))), 100)
        ex = events_executor("events", context=ctx)
        for n in (*nodes, probe):
            ex.add_node(n)
        assert wait_for_nodes(["sim_bridge"])
        end = time.monotonic() + 4.0
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        assert any(t not in (None, WATCHDOG) and max(d) > 0.0 for _, t, d in got), \
            "the controller never drove the bridge"
        proc.kill()
        proc.wait()
        t_kill = time.monotonic()
        end = t_kill + 3.0
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        ex.shutdown()
        for n in (*nodes, probe):
            n.destroy_node()
    stops = [t for t, tag, d in got if t > t_kill and tag == WATCHDOG and max(d) == 0.0]
    assert stops, "no zero command followed the bridge's death"
    # noticed by the /clock liveliness lease, then judged after input_timeout, at
    # the next watchdog tick (0.05 s); 0.5 s of slack for a loaded machine
    assert stops[0] - t_kill < CLOCK_LEASE + INPUT_TIMEOUT + 0.05 + 0.5
