"""The full controller graph in lockstep for each shipped rover: real-time factors.

For each rover, one process-local graph as ``ros2 run slipctl sim_bridge`` plus
``ros2 run slipctl controller`` make it (the simulated driver in lockstep and the four
controller nodes: slip estimator, inverse kinematics, velocity compensator, mux with
M3), on one EventsExecutor, driven by a constant /cmd_vel of 0.1 m/s sent on every
odometry message (a path follower's rate) over the bumped unsymmetrical terrain:

* El-Dorado II as the preset (the four-wheel kernels, no rover file);
* El-Dorado II as its rover file (config/rovers/eldorado2.yaml: the general kernels);
* the six-wheel rocker-bogie (config/rovers/rocker_bogie6.yaml);
* the four-wheel skid-steer (config/rovers/skid4.yaml).

The real-time factor is simulated time over the wall time of the stepping loop
(start-up excluded); the rovers take turns, best of ``--runs``.

Run: ``python -m benchmarks.bench_rovers [--write] [--periods 1000] [--runs 2]``
(``--write`` updates the "rovers" section of docs/BENCHMARKS.md).
"""

from __future__ import annotations

import os
import time

from benchmarks.common import graph_main, machine

#: (label, rover parameter) of each set-up; "" is the preset.
SETUPS = (("El-Dorado II, preset (four-wheel kernels)", ""),
          ("El-Dorado II, rover file eldorado2 (general kernels)", "eldorado2"),
          ("6-wheel rocker-bogie, rover file rocker_bogie6", "rocker_bogie6"),
          ("4-wheel skid-steer, rover file skid4", "skid4"))


def graph_rtf(rover: str, periods: int) -> tuple[float, int]:
    """Real-time factor of ``periods`` lockstep periods of the graph for ``rover``, and
    the number of wheels."""
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from sim_bridge.node import SimBridgeNode
    from slipctl.nodes.controller import CONTROLLER_NODES
    from slipctl.ros import topics
    from slipctl.ros.entry import local_graph

    with local_graph() as (c, ex, nodes):
        mine = [Parameter("rover", value=rover)] if rover else []
        bridge = SimBridgeNode(context=c, parameter_overrides=[
            *mine, Parameter("mode", value="lockstep"),
            Parameter("terrain", value="bumped_unsymmetrical"),
            Parameter("lockstep_timeout", value=10.0)])
        nodes.append(bridge)
        for cls in CONTROLLER_NODES:
            own = [Parameter("use_sim_time", value=True)]
            if cls.__name__.startswith("Velocity"):
                own.append(Parameter("trigger", value="cmd_vel"))
            else:
                own += mine
            nodes.append(cls(context=c, parameter_overrides=own))
        probe = Node("probe", context=c)
        nodes.append(probe)
        pub = probe.create_publisher(Twist, topics.CMD_VEL, 10)
        twist = Twist()
        twist.linear.x = 0.1
        probe.create_subscription(Odometry, topics.ODOM, lambda _m: pub.publish(twist), 10)
        for n in nodes:
            ex.add_node(n)
        for _ in range(50):
            ex.spin_once(timeout_sec=0.01)
        for _ in range(20):                       # the first periods: caches, matching
            bridge.step_period(ex)
        t0 = time.perf_counter()
        for _ in range(periods):
            bridge.step_period(ex)
        wall = time.perf_counter() - t0
        return periods * bridge.control_period / wall, bridge.world.n_wheels

def run(periods: int, runs: int) -> str:
    best: dict[str, float] = {}
    wheels: dict[str, int] = {}
    for _ in range(runs):
        for label, rover in SETUPS:
            rtf, n = graph_rtf(rover, periods)
            best[label] = max(best.get(label, 0.0), rtf)
            wheels[label] = n
    base = best[SETUPS[0][0]]
    lines = [
        f"Machine: {machine()}; load average {os.getloadavg()[0]:.1f} at the end.",
        f"{periods} periods of 10 ms per run, bumped unsymmetrical terrain, M3, the "
        "simulated driver in lockstep and the four controller nodes on one "
        f"EventsExecutor; best of {runs} runs, the rovers taking turns.",
        "",
        "| rover | wheels | real-time factor | against El-Dorado II (preset) |",
        "|---|---|---|---|",
    ]
    for label, _ in SETUPS:
        lines.append(f"| {label} | {wheels[label]} | {best[label]:.2f}x | "
                     f"{best[label] / base:.2f} |")
    six = best[SETUPS[2][0]] / base
    lines += ["", f"The 6-wheel rocker-bogie runs at {six:.2f} of El-Dorado II's real-time "
              f"factor (the goal: at least 0.7): "
              + ("met." if six >= 0.7 else "NOT met.")]
    return "\n".join(lines)


def main() -> None:
    graph_main(__doc__ or "", run, "rovers", "Any rover: the full controller graph per rover")


if __name__ == "__main__":
    main()
