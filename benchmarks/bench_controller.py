"""Odometry-in to wheel-command-out latency through the controller graph.

The four controller nodes run as one ``controller`` process (EventsExecutor, the
default, or SingleThreadedExecutor via SLIPCTL_EXECUTOR=single); this script plays
the driver: it publishes /joint_states, /cmd_vel and then /odom at 100 Hz, and
times each /odom publication to the wheel command it causes (odom ->
velocity_compensator -> inverse_kinematics -> wheel_command_mux), stage by stage.

Run: ``python -m benchmarks.bench_controller [--write] [--seconds 10]``.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time

import numpy as np
import rclpy
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from benchmarks.common import machine, write_section
from slipctl.core.rover.rover_file import default_rover
from slipctl.domains import claim_domain
from slipctl.ros.entry import make_executor

STAGES = (("odom -> /cmd_vel_compensated (compensator)", "odom", "compensated"),
          ("-> wheel_targets (inverse kinematics)", "compensated", "targets"),
          ("-> wheel command (mux)", "targets", "command"))


def echo_node(seconds: float) -> None:
    """The stand-in for the controller in the floor pass: answers each /odom at once
    with a zero wheel command tagged with its stamp (no controller work: what is left
    is the two cross-process deliveries and their thread wake-ups)."""
    from slipctl.ros.convert import encode_command, odometry_values

    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    node = Node("bench_echo", context=ctx)
    pub = node.create_publisher(Float64MultiArray, "/wheel_velocity_controller/commands",
                                10)
    msg = Float64MultiArray()

    def on_odom(data: bytes) -> None:
        got = odometry_values(data)
        if got is not None:
            pub.publish(encode_command([0.0] * 4, got[0], out=msg))

    node.create_subscription(Odometry, "/odom", on_odom, 10, raw=True)
    ex = make_executor("events", context=ctx)
    ex.add_node(node)
    end = time.monotonic() + seconds
    try:
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)


#: Seconds between the controller's first answer and the start of the measurement.
WARM_UP = 2.0


def measure(executor_kind: str, seconds: float, domain: int,  # noqa: PLR0915 (one script)
            stages: bool = True) -> dict[str, np.ndarray]:
    """Per-stamp latencies [s]: ``total`` (odom published to wheel command received) and,
    with ``stages``, the receive time of each intermediate topic, with the controller on
    ``executor_kind``.  Subscribing to the intermediate topics makes the controller
    publish them to this process too, which costs it time: the totals are taken from a
    pass without them.

    Every message is matched by the odometry stamp it carries (TwistStamped header,
    the targets' stamp, the command's tag), so no latency is paired with the wrong
    period.
    """
    from slipctl.ros.convert import WATCHDOG, command_tag, decode_targets, stamp_ns

    env = {**os.environ, "SLIPCTL_EXECUTOR": executor_kind, "ROS_DOMAIN_ID": str(domain),
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    target = (["-m", "benchmarks.bench_controller", "--echo-node", str(seconds + 30.0)]
              if executor_kind == "echo" else ["-m", "slipctl.nodes.controller"])
    proc = subprocess.Popen([sys.executable, *target], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    rover = default_rover()
    node = Node("bench_driver", context=ctx)
    pubs = {"odom": node.create_publisher(Odometry, "/odom", 10),
            "joints": node.create_publisher(JointState, "/joint_states", 10),
            "cmd": node.create_publisher(Twist, "/cmd_vel", 10)}
    seen: dict[str, dict[int, float]] = {k: {} for k in ("odom", "compensated", "targets",
                                                         "command")}
    measuring = [False]
    first_answer: list[float] = []          # when the controller first answered [s]

    def mark(kind: str, stamp: int | None) -> None:
        if kind == "command" and not first_answer and stamp is not None:
            first_answer.append(time.monotonic())
        if measuring[0] and stamp is not None and stamp != WATCHDOG:
            seen[kind].setdefault(stamp, time.perf_counter())

    def on_compensated(m: TwistStamped) -> None:
        mark("compensated", stamp_ns(m.header.stamp))

    if stages:
        node.create_subscription(TwistStamped, "/cmd_vel_compensated", on_compensated, 10)
        node.create_subscription(
            Float64MultiArray, "/inverse_kinematics/wheel_targets",
            lambda m: mark("targets", decode_targets(m).stamp_ns), 10)
    node.create_subscription(Float64MultiArray, "/wheel_velocity_controller/commands",
                             lambda m: mark("command", command_tag(m)), 10)
    ex = make_executor("events", context=ctx)
    ex.add_node(node)
    js = JointState()
    js.name = [*rover.wheel_joints, *rover.steering_joints, *rover.roles.passive_joints]
    js.position, js.velocity, js.effort = [0.0] * 10, [1.0] * 4 + [0.0] * 6, [0.0] * 10
    odom = Odometry()
    odom.pose.pose.orientation.w = 1.0
    odom.twist.twist.linear.x = 0.08
    cmd = Twist()
    cmd.linear.x = 0.1
    try:
        # measure from WARM_UP s after the controller first answers: before that its
        # process is still starting (imports, kernels, discovery), and the odometry it
        # queues meanwhile drains through the first periods measured (those were the
        # 40-130 ms "outliers" of a loaded machine)
        give_up = time.monotonic() + seconds + 60.0
        t_end = give_up
        while time.monotonic() < t_end:
            stamp = node.get_clock().now()
            js.header.stamp = odom.header.stamp = stamp.to_msg()
            pubs["joints"].publish(js)
            pubs["cmd"].publish(cmd)
            if first_answer and not measuring[0] and (
                    time.monotonic() > first_answer[0] + WARM_UP):
                measuring[0] = True
                t_end = time.monotonic() + seconds
            mark("odom", stamp.nanoseconds)
            pubs["odom"].publish(odom)
            deadline = time.monotonic() + 0.01
            while time.monotonic() < deadline:
                ex.spin_once(timeout_sec=max(deadline - time.monotonic(), 0.0))
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=20)
    kinds = list(seen) if stages else ["odom", "command"]
    stamps = [s for s in seen["odom"] if all(s in seen[k] for k in kinds)]
    out = {"total": np.array([seen["command"][s] - seen["odom"][s] for s in stamps])}
    if stages:
        for name, a, b in STAGES:
            out[name] = np.array([seen[b][s] - seen[a][s] for s in stamps])
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--write", action="store_true", help="update docs/BENCHMARKS.md")
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--echo-node", type=float, metavar="S", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.echo_node is not None:
        echo_node(args.echo_node)
        return
    rows, stages = [], []
    for kind in ("events", "single"):
        with claim_domain() as claim:
            lat = {k: v * 1e3 for k, v in measure(kind, args.seconds, domain=claim.domain,
                                                   stages=False).items()}
            lat.update({k: v * 1e3 for k, v in measure(kind, args.seconds,
                                                        domain=claim.domain).items()
                        if k != "total"})
        name = "EventsExecutor" if kind == "events" else "SingleThreadedExecutor"
        t = lat["total"]
        rows.append(f"| {name} | {t.size} | {np.percentile(t, 50):.2f} ms | "
                    f"{np.percentile(t, 99):.2f} ms | {t.max():.2f} ms |")
        for stage, _, _ in STAGES:
            v = lat[stage]
            stages.append(f"| {name} | {stage} | {np.percentile(v, 50):.2f} ms | "
                          f"{np.percentile(v, 99):.2f} ms |")
    with claim_domain() as claim:
        t = measure("echo", args.seconds, domain=claim.domain, stages=False)["total"] * 1e3
    floor = float(np.percentile(t, 50))
    rows.append(f"| none: an echo answers /odom at once (the floor) | {t.size} | "
                f"{floor:.2f} ms | {np.percentile(t, 99):.2f} ms | {t.max():.2f} ms |")
    text = "\n".join([
        f"Measured by `python -m benchmarks.bench_controller` on {machine()}: the four "
        "controller nodes in one `controller` process; the script, another process, plays "
        "the driver at 100 Hz and times each /odom to the wheel command it causes (three "
        f"hops: compensator, IK, mux), {args.seconds:g} s per executor, same run. Every "
        "message is matched to its odometry sample by the stamp it carries.",
        "",
        "| controller executor | samples | p50 | p99 | max |",
        "|---|---|---|---|---|",
        *rows,
        "",
        "Per stage, from a second pass in which the driver also subscribes to the "
        "intermediate topics (each stage as this process receives them, so each includes "
        "one delivery here):",
        "",
        "| controller executor | stage | p50 | p99 |",
        "|---|---|---|---|",
        *stages,
        "",
        f"The floor row replaces the controller process by an echo that answers each /odom "
        f"with a wheel command at once: the two cross-process deliveries alone take "
        f"{floor:.2f} ms at p50 here, so a 1 ms p50 leaves {1.0 - floor:.2f} ms for the "
        "three in-process hops and the four nodes' callbacks.",
    ])
    print(text)
    if args.write:
        write_section("controller", "## Controller graph latency\n\n" + text)


if __name__ == "__main__":
    main()
