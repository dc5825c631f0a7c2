"""How long one ``publish`` can take while another process joins and leaves the graph.

A plain rclpy publisher (no slipctl code on its path) publishes a small
Float64MultiArray every 10 ms for 5 s per trial and times each call; meanwhile a
new process creates a subscription of the topic (reliable, or best effort with
``--best-effort``), spins it 2 s and exits.  Per trial: the slowest publication [ms]
and when it came, from the subscription's creation [s].  The flood benchmark found
publications of the simulator, the controller and its own teleop blocked for
257-330 ms at such moments (docs/BENCHMARKS.md, "Where the gaps come from").

Run: ``python -m benchmarks.bench_publish_block [--trials 6] [--best-effort]``
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

PERIOD = 0.01             # between two publications [s]
TRIAL = 5.0               # one trial [s]

SUBSCRIBER = (
    "import time, rclpy\n"
    "from std_msgs.msg import Float64MultiArray\n"
    "from rclpy.qos import qos_profile_sensor_data\n"
    "rclpy.init(); n = rclpy.create_node('newcomer'); t = time.time()\n"
    "s = n.create_subscription(Float64MultiArray, '/publish_block', lambda m: None, {qos})\n"
    "print(t, flush=True)\n"
    "end = time.monotonic() + 2.0\n"
    "while time.monotonic() < end:\n"
    "    rclpy.spin_once(n, timeout_sec=0.05)\n")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n", maxsplit=1)[0])
    ap.add_argument("--trials", type=int, default=6)
    ap.add_argument("--best-effort", action="store_true",
                    help="the newcomer's subscription best effort (default reliable)")
    ns = ap.parse_args()
    import rclpy
    from std_msgs.msg import Float64MultiArray

    rclpy.init()
    node = rclpy.create_node("publish_block")
    pub = node.create_publisher(Float64MultiArray, "/publish_block", 10)
    msg = Float64MultiArray()
    msg.data = [0.0] * 6
    qos = "qos_profile_sensor_data" if ns.best_effort else "10"
    for trial in range(ns.trials):
        sub = subprocess.Popen([sys.executable, "-c", SUBSCRIBER.format(qos=qos)],
                               stdout=subprocess.PIPE, text=True)
        worst, at = 0.0, 0.0
        end = time.monotonic() + TRIAL
        while time.monotonic() < end:
            t = time.perf_counter()
            pub.publish(msg)
            if (took := time.perf_counter() - t) > worst:
                worst, at = took, time.time()
            time.sleep(PERIOD)
        out = sub.communicate(timeout=30)[0].split()
        created = float(out[0]) if out else float("nan")
        print(f"{'best effort' if ns.best_effort else 'reliable'} trial {trial}: slowest "
              f"publish {worst * 1e3:.1f} ms, {at - created:+.3f} s from the subscription's "
              f"creation; load {os.getloadavg()[0]:.1f}", flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
