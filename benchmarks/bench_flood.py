"""A runaway publisher against the controller: wheel-command rate, gaps and memory.

El-Dorado II simulated in real time (``sim_bridge`` with ``mode:=realtime``), the
controller (``slipctl.start.controller``, the process ``ros2 run slipctl controller``
starts), a 10 Hz teleop at v_d 0.2 m/s and this process watching
``/wheel_velocity_controller/commands`` and ``/odom``.  Per scenario, after the wheel
commands flow and a settling time: a quiet window (the reference rate), then a flood
window with one more process publishing one topic in a tight loop: ``/cmd_vel`` (the
teleop's command, as a runaway teleop repeats it), ``/odom`` or ``/joint_states`` (one
genuine message of the driver's, captured and repeated: a stuck relay).

Per window: wheel commands a second (the answers to odometry, tagged with its stamp;
not the watchdog's stops), the largest gap between two, per 100 odometry messages of
the driver's (the controller's own share: a simulator starved by the machine's load
publishes fewer), the mean commanded wheel speed, the body speed over the window
(odometry positions, copies ignored), the controller's CPU time; per flood: the
flooder's messages a second and the controller's resident memory at its start and end.

Run: ``python -m benchmarks.bench_flood [--topics cmd_vel,odom,joint_states]
[--quiet 6] [--flood 20] [--rate 0] [--base DIR] [--write]`` (``--rate``: the
flood's messages a second, 0 as fast as the flooder can).  ``--base DIR``: also run the
scenarios against the source tree DIR (e.g. ``git archive main | tar -x -C DIR``),
the two trees taking turns, so both see the same machine load ("flood" section of
docs/BENCHMARKS.md with ``--write``).
"""

from __future__ import annotations

import argparse
import itertools
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import cast

from benchmarks.common import machine, write_section

ROOT = Path(__file__).resolve().parent.parent
TOPICS = {"cmd_vel": "/cmd_vel", "odom": "/odom", "joint_states": "/joint_states"}
V_D = 0.2                 # the teleop's command [m/s]
WHEELS = "/wheel_velocity_controller/commands"
PERIOD = 0.01             # the simulator's control period [s] (control_rate 100 Hz)


# ----------------------------------------------------------------- the flooding process
def _flood(topic: str, seconds: float, rate: float = 0.0) -> None:
    """Publish on ``topic`` for ``seconds``, ``rate`` messages a second (0: as fast as
    possible); print messages/s."""
    import rclpy
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node("flooder")
    kind = {"/cmd_vel": Twist, "/odom": Odometry, "/joint_states": JointState}[topic]
    if kind is Twist:
        cmd = Twist()
        cmd.linear.x = V_D
        raw = serialize_message(cmd)
    else:                                     # one genuine message of the driver's
        got: list[bytes] = []
        sub = node.create_subscription(kind, topic, got.append, 1, raw=True)
        deadline = time.monotonic() + 30.0
        while not got and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        node.destroy_subscription(sub)
        if not got:
            print("flooder: nothing on", topic, file=sys.stderr)
            return
        raw = got[-1]
    pub = node.create_publisher(kind, topic, 10)
    publish = pub.publish
    n, t0 = 0, time.monotonic()
    end = t0 + seconds
    while True:
        for _ in range(200):
            publish(raw)
        n += 200
        now = time.monotonic()
        if now >= end:
            break
        if rate > 0.0 and (ahead := t0 + n / rate - now) > 0.0:
            time.sleep(ahead)
    print(f"{n / (time.monotonic() - t0):.0f}", flush=True)
    node.destroy_node()
    rclpy.shutdown()


# ----------------------------------------------------------------- the watching node
@dataclass
class Window:
    """What one window measured."""

    rate: float            # wheel commands a second
    gap: float             # largest gap between two wheel commands [s]
    omega: float           # mean commanded wheel speed over the wheels [rad/s]
    speed: float           # body speed, odometry [m/s]
    odom: float            # the driver's odometry messages a second (copies not counted)
    cpu: float = 0.0       # the controller's CPU time over the window [s/s]


class Watch:
    """Teleop at 10 Hz, and the arrival times of wheel commands and odometry."""

    def __init__(self) -> None:
        import rclpy
        from geometry_msgs.msg import Twist
        from nav_msgs.msg import Odometry
        from rclpy.context import Context
        from std_msgs.msg import Float64MultiArray

        from slipctl.ros.convert import decode_command
        from slipctl.ros.entry import make_executor
        from slipctl.ros.shared_intake import tap_sensor

        self._rclpy, self._decode = rclpy, decode_command
        self.ctx = Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node("flood_watch", context=self.ctx)
        self.ex = make_executor("events", context=self.ctx)
        self.ex.add_node(self.node)
        self._cmd = Twist()
        self._cmd.linear.x = V_D
        self._pub = self.node.create_publisher(Twist, "/cmd_vel", 10)
        self.node.create_timer(0.1, lambda: self._pub.publish(self._cmd))
        self.wheels: list[tuple[float, bytes]] = []
        self.odom: list[tuple[float, bytes]] = []
        self.node.create_subscription(Float64MultiArray, WHEELS, lambda m: self.wheels.append(
            (time.monotonic(), cast(bytes, m))), 50, raw=True)
        # the odometry through the process's one reader (slipctl.ros.shared_intake): a
        # flood of copies on /odom starves the watcher less (it shares the 2 cores)
        self._odom_tap = tap_sensor(self.node, Odometry, "/odom", lambda m: self.odom.append(
            (time.monotonic(), m)), 50)

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.02)

    def wait_driving(self, limit: float) -> bool:
        """Whether odometry and wheel commands flow within ``limit`` [s]."""
        t0 = time.monotonic()
        while not (self.wheels and self.odom) and time.monotonic() - t0 < limit:
            self.ex.spin_once(timeout_sec=0.05)
        return bool(self.wheels and self.odom)

    def window(self, seconds: float) -> Window:
        t0 = time.monotonic()
        self.spin(seconds)
        t1 = time.monotonic()
        # the answers to odometry (the watchdog's stops are not the driving's)
        answers = [(t, v) for t, (tag, v) in ((t, self._decode(m)) for t, m in self.wheels
                                              if t0 <= t < t1) if tag is not None and tag >= 0]
        times = [t0] + [t for t, _ in answers] + [t1]
        omegas = [sum(v) / len(v) for _, v in answers if len(v)]
        gap = max(b - a for a, b in itertools.pairwise(times))
        speed, n_odom = self._speed(t0, t1)
        return Window(len(answers) / (t1 - t0), gap, sum(omegas) / max(len(omegas), 1),
                      speed, n_odom / (t1 - t0))

    def _speed(self, t0: float, t1: float) -> tuple[float, int]:
        """Body speed over the window: distance in the plane between its first and last
        odometry sample over the simulated time stepped (one control period per sample:
        a realtime simulator that falls behind the wall clock moves its stamps on
        without stepping); repeated stamps are copies."""
        from slipctl.ros.cdr import odometry

        seen: dict[int, tuple[float, float]] = {}
        for t, m in self.odom:
            got = odometry(m) if t0 <= t < t1 else None
            if got is not None:
                seen.setdefault(got[0], (got[1][0], got[1][1]))
        if len(seen) < 2:
            return float("nan"), len(seen)
        stamps = sorted(seen)
        (xa, ya), (xb, yb) = seen[stamps[0]], seen[stamps[-1]]
        dist = ((xb - xa) ** 2 + (yb - ya) ** 2) ** 0.5
        return float(dist / ((len(stamps) - 1) * PERIOD)), len(seen)

    def drop_before(self, t: float) -> None:
        self.wheels = [w for w in self.wheels if w[0] >= t]
        self.odom = [o for o in self.odom if o[0] >= t]

    def close(self) -> None:
        self._odom_tap.destroy()
        self.ex.shutdown()
        self.node.destroy_node()
        self._rclpy.shutdown(context=self.ctx)


# ----------------------------------------------------------------- one scenario
def _rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def _cpu(pid: int) -> float:
    """CPU time [s] of process ``pid`` so far (user + system)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _child(code: str, tree: Path | None, *args: str, out: bool = False
           ) -> subprocess.Popen[str]:
    env = dict(os.environ)
    if tree is not None:          # ``-c`` puts the working directory first on the path
        env["PYTHONPATH"] = str(tree)
    return subprocess.Popen([sys.executable, "-c", code, *args], env=env, cwd=tree or ROOT,
                            stdout=subprocess.PIPE if out else subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, text=True)


@dataclass
class Scenario:
    """One topic flooded against one tree."""

    topic: str
    quiet: Window
    flood: Window
    flood_rate: float      # the flooder's messages a second
    rss: tuple[float, float]   # the controller's resident memory at the flood's start, end [MB]


def scenario(topic: str, tree: Path | None, quiet: float, flood: float,
             rate: float = 0.0) -> Scenario:
    """Bring the graph up, a quiet window, a flood window on ``topic``, take it down."""
    run = "import sys; from slipctl.start import {0}; sys.argv[0] = '{0}'; sys.exit({0}())"
    sim = _child(run.format("sim_bridge"), tree, "--ros-args", "-p", "mode:=realtime")
    ctl = _child(run.format("controller"), tree)
    watch = Watch()
    try:
        if not watch.wait_driving(120.0):
            raise RuntimeError("no odometry and wheel commands within 120 s")
        watch.spin(3.0)                                         # settle on v_d
        c0 = _cpu(ctl.pid)
        calm = watch.window(quiet)
        calm.cpu = (_cpu(ctl.pid) - c0) / quiet
        flooder = _child(f"from benchmarks.bench_flood import _flood; "
                         f"_flood({TOPICS[topic]!r}, {flood + 1.0}, {rate})", None, out=True)
        watch.spin(1.0)                     # the flooder's discovery and first messages
        rss0 = _rss_mb(ctl.pid)
        watch.drop_before(time.monotonic())
        c0 = _cpu(ctl.pid)
        flooded = watch.window(flood)
        flooded.cpu = (_cpu(ctl.pid) - c0) / flood
        rss1 = _rss_mb(ctl.pid)
        out, _ = flooder.communicate(timeout=60)
        rate = float(out.strip().splitlines()[-1]) if out.strip() else float("nan")
        return Scenario(topic, calm, flooded, rate, (rss0, rss1))
    finally:
        watch.close()
        for proc in (ctl, sim):
            proc.send_signal(signal.SIGINT)
        for proc in (ctl, sim):
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def _pct(a: float, b: float) -> str:
    return f"{100 * a / b:.0f} %" if b > 0 else "-"


def _row(tree: str, s: Scenario) -> str:
    q, f = s.quiet, s.flood
    return (f"| {tree} | /{s.topic} | {s.flood_rate:,.0f} | {q.rate:.1f} | {f.rate:.1f} "
            f"({_pct(f.rate, q.rate)}) | {_pct(q.rate, q.odom)} / {_pct(f.rate, f.odom)} | "
            f"{q.gap * 1e3:.0f} | {f.gap * 1e3:.0f} | "
            f"{q.speed:.3f} | {f.speed:.3f} | {q.omega:.2f} / {f.omega:.2f} | "
            f"{q.odom:.0f} / {f.odom:.0f} | {q.cpu:.2f} / {f.cpu:.2f} | "
            f"{s.rss[1] - s.rss[0]:+.1f} ({s.rss[0]:.0f}) |")


HEADER = ("| tree | flooded | flood msg/s | wheel cmd/s quiet | flooded | wheel cmd per 100 "
          "odometry quiet / flooded | largest gap quiet "
          "[ms] | flooded [ms] | body speed quiet [m/s] | flooded | mean wheel cmd quiet / "
          "flooded [rad/s] | odometry/s quiet / flooded | controller CPU quiet / flooded "
          "[s/s] | controller RSS growth [MB] (at start) |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n", maxsplit=1)[0])
    ap.add_argument("--topics", default=",".join(TOPICS))
    ap.add_argument("--quiet", type=float, default=6.0, help="quiet window [s]")
    ap.add_argument("--flood", type=float, default=20.0, help="flood window [s]")
    ap.add_argument("--rate", type=float, default=0.0,
                    help="the flood's messages a second (0: as fast as possible)")
    ap.add_argument("--base", type=Path, help="also run against this source tree")
    ap.add_argument("--write", action="store_true", help="update docs/BENCHMARKS.md")
    ns = ap.parse_args()
    load0 = os.getloadavg()[0]
    trees: list[tuple[str, Path | None]] = [("this", None)]
    if ns.base is not None:
        trees.insert(0, ("base", ns.base.resolve()))
    rows = []
    for topic in ns.topics.split(","):
        for name, tree in trees:
            s = scenario(topic, tree, ns.quiet, ns.flood, ns.rate)
            rows.append(_row(name, s))
            print(rows[-1], flush=True)
    load1 = os.getloadavg()[0]
    text = "\n".join([
        f"Machine: {machine()}; load average {load0:.1f} at the start, {load1:.1f} at the "
        f"end (2 cores shared with other sessions). Windows: {ns.quiet:g} s quiet, "
        f"{ns.flood:g} s flooded; the wheel-command rate of the driver is 100/s.", "",
        HEADER, *rows])
    print(text)
    if ns.write:
        write_section("flood", "## A runaway publisher against the controller\n\n"
                      "`python -m benchmarks.bench_flood --base DIR --write`\n\n" + text)


if __name__ == "__main__":
    main()
