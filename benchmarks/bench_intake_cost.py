"""What a flood of copies costs the process that reads the topic, by way of reading.

One process (``bench_flood``'s flooder) publishes copies of one default Odometry
message on /odom at ``--rate`` messages a second (20,000: the flood benchmark's runaway
relay); another reads /odom one of these ways and measures its own CPU time [s/s] over
``--seconds`` once the flood runs:

* ``middleware``: a subscription (reliable, KEEP_LAST 200) that nothing ever takes:
  the middleware's delivery alone (Fast DDS's threads receive and keep each copy);
* ``shared``: slipctl's shared sensor reader (:mod:`slipctl.ros.shared_intake`) with
  one tap: the middleware's delivery, the reader thread's takes and the copy filter;
* ``executor``: a plain subscription on an EventsExecutor whose callback drops copies
  (:func:`slipctl.ros.intake.drop_copies`): one executor event and one Python call per
  copy, the way a node without the shared reader reads.

The modes take turns, ``--rounds`` times; printed: the median CPU of each and the
reader's resident memory growth.  The controller's CPU under the flood is the
middleware's share plus slipctl's: the part no reader design can remove shows here.

Run: ``python -m benchmarks.bench_intake_cost [--rounds 3] [--seconds 4] [--rate 20000]``
"""

from __future__ import annotations

import argparse
import resource
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass

MODES = ("middleware", "shared", "executor")
DEPTH = 200                    # the readers' KEEP_LAST depth [messages]
SETTLE = 2.5                   # from the flooder's start to the measurement [s]


@dataclass(frozen=True)
class Reading:
    """One mode's round: its CPU time [s/s] and resident memory growth [MB]."""

    mode: str
    cpu: float
    rss_growth: float
    detail: str


def read(mode: str, rate: float, seconds: float) -> Reading:
    """Read /odom by ``mode`` while a flooder process runs; this process's figures."""
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.context import Context
    from rclpy.qos import QoSProfile

    ctx = Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("intake_cost_reader", context=ctx)
    got = [0]

    def count(_: object) -> None:
        got[0] += 1

    executor = None
    hub = None
    if mode == "middleware":
        node.create_subscription(Odometry, "/odom", count, QoSProfile(depth=DEPTH), raw=True)
    elif mode == "shared":
        from slipctl.ros.shared_intake import SensorHub

        hub = SensorHub.of(ctx)
        hub.tap(node, Odometry, "/odom", count, 10)
    else:
        from slipctl.ros.entry import make_executor
        from slipctl.ros.intake import drop_copies

        node.create_subscription(Odometry, "/odom", drop_copies(count),
                                 QoSProfile(depth=DEPTH), raw=True)
        executor = make_executor("events", context=ctx)
        executor.add_node(node)
    flooder = subprocess.Popen(                 # its progress lines not ours
        [sys.executable, "-c", "from benchmarks.bench_flood import _flood; "
         f"_flood('/odom', {seconds + SETTLE + 1.0}, {rate}, capture=False)"],
        stdout=subprocess.DEVNULL)

    def wait(span: float) -> None:
        end = time.monotonic() + span
        while (left := end - time.monotonic()) > 0.0:
            if executor is not None:
                executor.spin_once(timeout_sec=min(left, 0.05))
            else:
                time.sleep(min(left, 0.05))

    wait(SETTLE)
    r0, t0 = resource.getrusage(resource.RUSAGE_SELF), time.monotonic()
    wait(seconds)
    r1, t1 = resource.getrusage(resource.RUSAGE_SELF), time.monotonic()
    flooder.wait(timeout=30)
    cpu = (r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime) / (t1 - t0)
    detail = ""
    if hub is not None and hub.readers():
        reader = hub.readers()[0]
        detail = f"{reader.taken} taken, {reader.copies} copies dropped"
    if executor is not None:
        executor.shutdown()
    node.destroy_node()
    ctx.try_shutdown()
    return Reading(mode, cpu, (r1.ru_maxrss - r0.ru_maxrss) / 1024.0, detail)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n", maxsplit=1)[0])
    ap.add_argument("--rounds", type=int, default=3, help="turns of every mode")
    ap.add_argument("--seconds", type=float, default=4.0, help="each measurement [s]")
    ap.add_argument("--rate", type=float, default=20000.0, help="copies a second")
    ap.add_argument("--modes", default=",".join(MODES),
                    help=f"comma-separated, of {', '.join(MODES)}")
    ap.add_argument("--read", metavar="MODE", help=argparse.SUPPRESS)
    ns = ap.parse_args()
    if ns.read is not None:
        r = read(ns.read, ns.rate, ns.seconds)
        print(f"{r.cpu} {r.rss_growth} {r.detail}", flush=True)
        return
    modes = [m for m in ns.modes.split(",") if m]
    if bad := [m for m in modes if m not in MODES]:
        ap.error(f"--modes: unknown {', '.join(bad)} (of {', '.join(MODES)})")
    rows: dict[str, list[tuple[float, float]]] = {m: [] for m in modes}
    for k in range(ns.rounds):
        for mode in modes:
            out = subprocess.run([sys.executable, "-m", "benchmarks.bench_intake_cost",
                                  "--read", mode, "--rate", str(ns.rate),
                                  "--seconds", str(ns.seconds)],
                                 capture_output=True, text=True, check=False)
            fields = out.stdout.split()
            if out.returncode != 0 or len(fields) < 2:
                print(f"round {k + 1} {mode}: failed: {out.stderr.strip()[-300:]}",
                      file=sys.stderr)
                continue
            rows[mode].append((float(fields[0]), float(fields[1])))
            print(f"round {k + 1} {mode}: CPU {float(fields[0]):.3f} s/s "
                  f"{' '.join(fields[2:])}", file=sys.stderr, flush=True)
    print(f"{ns.rate:,.0f} copies/s of one Odometry on /odom, {ns.rounds} rounds of "
          f"{ns.seconds:g} s (medians)\n")
    print("| reading | reader CPU [s/s] (each round) | per copy [us] | RSS growth [MB] |")
    print("|---|---|---|---|")
    for mode, got in rows.items():
        if not got:
            print(f"| {mode} | failed | - | - |")
            continue
        cpu = statistics.median(c for c, _ in got)
        each = ", ".join(f"{c:.3f}" for c, _ in got)
        print(f"| {mode} | {cpu:.3f} ({each}) | {cpu / ns.rate * 1e6:.1f} | "
              f"{statistics.median(g for _, g in got):+.1f} |")


if __name__ == "__main__":
    main()
