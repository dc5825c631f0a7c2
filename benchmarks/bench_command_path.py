"""The controller's command path in one process, its callbacks fed recorded bytes (issue 27 item 8).

velocity_compensator, inverse_kinematics and wheel_command_mux (the default rover,
default parameters) are built without an executor; each publisher of the command chain
is replaced by the next node's callback (as the in-process bus hands them on: the
compensator's command and the IK's targets as values, their bytes made after the next
node ran), the mux's commands are kept.
``--periods`` periods of 10 ms are made once (joint states, /cmd_vel
and odometry serialized, a slow sine on every value) and fed in order: per period
/cmd_vel to the three nodes, the IK's /joint_states and /odom, then the compensator's
/odom, which runs the whole chain to the wheel command.  Printed: the median time [us]
of each callback after the first 200 periods (the compensator's /odom includes the IK's
/cmd_vel_compensated, which includes the mux's targets); ``--pace 0.01`` feeds a
period every 10 ms, as the driver does (the process asleep in between, its code and data
gone cold: the live controller's case); ``--out FILE`` writes every command's bytes
(hex, one a line), so two trees' outputs compare with ``cmp``.  The nodes read a ROS
clock set to each odometry stamp plus 1 ms.  Run (this tree or, with ``PYTHONPATH=TREE``,
another): ``python -m benchmarks.bench_command_path [--periods 2000] [--pace 0.01]
[--out FILE]``.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

T0 = 1_700_000_000_000_000_000          # the first period's stamp [ns]
PERIOD = 10_000_000                      # [ns]
WARM = 200                               # periods not counted


def _messages(n: int, names: list[str], n_wheels: int) -> list[tuple[bytes, bytes, bytes]]:
    """``n`` periods of (JointState, Odometry, Twist) bytes."""
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from rclpy.time import Time
    from sensor_msgs.msg import JointState

    out = []
    for k in range(n):
        st = Time(nanoseconds=T0 + k * PERIOD).to_msg()
        js = JointState()
        js.header.stamp, js.name = st, names
        js.position = [0.01 * math.sin(0.01 * k + i) for i in range(len(names))]
        js.velocity = ([1.0 + 0.1 * math.sin(0.02 * k)] * n_wheels
                       + [0.0] * (len(names) - n_wheels))
        js.effort = [0.0] * len(names)
        od = Odometry()
        od.header.stamp, od.header.frame_id, od.child_frame_id = st, "odom", "base_link"
        od.pose.pose.position.x = 0.001 * k
        od.pose.pose.orientation.z = math.sin(0.0005 * k)
        od.pose.pose.orientation.w = math.cos(0.0005 * k)
        od.twist.twist.linear.x = 0.08 + 0.01 * math.sin(0.05 * k)
        od.twist.twist.angular.z = 0.01 * math.cos(0.03 * k)
        cmd = Twist()
        cmd.linear.x = 0.1 if k < 0.8 * n else 0.0
        cmd.angular.z = 0.02 * math.sin(0.01 * k)
        out.append((serialize_message(js), serialize_message(od), serialize_message(cmd)))
    return out


def run(periods: int, pace: float = 0.0) -> tuple[dict[str, float], list[bytes]]:
    """Median callback times [us] and the mux's commands, in order (``pace`` [s]: each
    period starts that long after the one before, as the driver's do; 0: at once)."""
    import rclpy

    import slipctl.nodes.inverse_kinematics as ik_mod
    import slipctl.nodes.velocity_compensator as vc_mod
    from slipctl.core.rover.driven import DrivenRover
    from slipctl.core.rover.rover_file import default_rover

    rclpy.init()
    comp, ik = vc_mod.VelocityCompensatorNode(), ik_mod.InverseKinematicsNode()
    from slipctl.nodes.wheel_command_mux import WheelCommandMuxNode
    mux = WheelCommandMuxNode()
    now = [0.0]
    for mod in (vc_mod, ik_mod):
        setattr(mod, "ros_seconds", lambda _node: now[0])  # noqa: B010 (a module's name)
    times: dict[str, list[float]] = {}

    def timed(key: str, fn: Callable[[Any], object]) -> Callable[[Any], None]:
        times[key] = []

        def call(msg: Any) -> None:
            t = time.perf_counter()
            fn(msg)
            times[key].append(time.perf_counter() - t)
        return call

    sent: list[bytes] = []
    to_mux = timed("mux /wheel_targets", getattr(mux, "_on_targets"))  # noqa: B009
    to_ik = timed("IK /cmd_vel_compensated (with the mux)",
                  getattr(ik, "_on_compensated"))  # noqa: B009
    def handing(to: Callable[[Any], None]) -> Callable[[Any], None]:
        def publish(msg: Any) -> None:   # a tree whose nodes hand values on the bus
            if hasattr(msg, "values") and hasattr(msg, "encode"):   # inprocess.Handed
                to(msg.values)        # as the bus: the values first, the bytes made after
                msg.encode()
            else:
                to(bytes(msg))
        return publish
    for sender, to in ((ik, to_mux), (comp, to_ik)):
        pub = getattr(sender, "_pub")  # noqa: B009
        pub.publish, pub.hands_values = handing(to), True
    for pub in ("_pub_wheels", "_pub_steer"):
        getattr(mux, pub).publish = lambda b: sent.append(bytes(b))
    rover = DrivenRover.from_model(default_rover())
    names = list(dict.fromkeys([*rover.wheel_joints, *rover.steering_joints,
                                *rover.chain_joints, *rover.other_joints]))
    steps = [timed(k, getattr(node, cb)) for k, node, cb in (
        ("compensator /cmd_vel", comp, "_on_cmd"), ("IK /cmd_vel", ik, "_on_cmd"),
        ("mux /cmd_vel", mux, "_on_cmd_vel"), ("IK /joint_states", ik, "_on_joints"),
        ("IK /odom", ik, "_on_odom"),
        ("compensator /odom (the whole path)", comp, "_on_odom"))]
    start = time.perf_counter()
    for k, (joints, odom, cmd) in enumerate(_messages(periods, names, rover.n_wheels)):
        if pace > 0.0:
            time.sleep(max(0.0, start + k * pace - time.perf_counter()))
        now[0] = (T0 + k * PERIOD) * 1e-9 + 0.001
        for step, msg in zip(steps, (cmd, cmd, cmd, joints, odom, odom), strict=True):
            step(msg)
    for node in (comp, ik, mux):
        node.destroy_node()
    rclpy.shutdown()
    return {k: statistics.median(v[WARM:]) * 1e6 for k, v in times.items()}, sent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n", maxsplit=1)[0])
    ap.add_argument("--periods", type=int, default=2000)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--pace", type=float, default=0.0, help="[s] between periods")
    a = ap.parse_args()
    medians, sent = run(a.periods, a.pace)
    print(json.dumps({k: round(v, 1) for k, v in medians.items()}, indent=1))
    print(f"{len(sent)} commands")
    if a.out is not None:
        a.out.write_text("".join(b.hex() + "\n" for b in sent))


if __name__ == "__main__":
    main()
