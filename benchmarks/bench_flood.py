"""A runaway publisher against the controller: wheel-command rate, gaps and memory.

El-Dorado II simulated in real time (``sim_bridge`` with ``mode:=realtime``), the
controller (``slipctl.start.controller``, the process ``ros2 run slipctl controller``
starts), a 10 Hz teleop at v_d 0.2 m/s and this process watching
``/wheel_velocity_controller/commands``.  This process does not read ``/odom``: the
simulator's process logs each odometry publication (its system time, stamp and
position: :func:`odom_log`), so a flood of ``/odom`` is read by the controller alone,
as on a rover (a fourth reader of the 20,000 copies a second, this watcher, cost the
controller its bound: docs/BENCHMARKS.md).  Per scenario, after the wheel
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

Each gap over :data:`GAP_SHOWN` is printed with its attribution (:class:`Gap`): the
messages' DDS source timestamps tell a gap of the controller's publications from one
of the watcher's delivery, and one with no odometry published from a late answer;
the processes' CPU time, run-queue wait and main-thread state over it
(:class:`_Sampler`) tell a starved process from a blocked one; ``--trace DIR`` adds
each process's collector passes and slow publications (:func:`gc_trace`).  The flood
window starts 1 s after the flooder publishes: its set-up (a subscription of the
driver's topic, to capture the message it repeats) once blocked the simulator's
publication for 330 ms inside the window, and the discovery of its publisher the
controller's (docs/BENCHMARKS.md); the flooder floods once its publisher is matched.

Run: ``python -m benchmarks.bench_flood [--topics cmd_vel,odom,joint_states]
[--quiet 6] [--flood 20] [--rate 0] [--base DIR] [--write] [--trace DIR]`` (``--rate``: the
flood's messages a second, 0 as fast as the flooder can).  ``--base DIR``: also run the
scenarios against the source tree DIR (e.g. ``git archive main | tar -x -C DIR``),
the two trees taking turns, so both see the same machine load ("flood" section of
docs/BENCHMARKS.md with ``--write``).
"""

from __future__ import annotations

import argparse
import itertools
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import cast

from benchmarks.common import machine, write_section

ROOT = Path(__file__).resolve().parent.parent
TOPICS = {"cmd_vel": "/cmd_vel", "odom": "/odom", "joint_states": "/joint_states"}
V_D = 0.2                 # the teleop's command [m/s]
WHEELS = "/wheel_velocity_controller/commands"
PERIOD = 0.01             # the simulator's control period [s] (control_rate 100 Hz)


# ----------------------------------------------------------------- the flooding process
def _flood(topic: str, seconds: float, rate: float = 0.0, capture: bool = True) -> None:
    """Publish on ``topic`` for ``seconds``, ``rate`` messages a second (0: as fast as
    possible), copies of one genuine message of the driver's (``capture``; else of a
    default message: no driver needed); print messages/s."""
    import rclpy
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    def phase(name: str) -> None:          # when each step was done (system clock [s])
        print(f"phase {name} {time.time():.4f}", flush=True)

    rclpy.init()
    node = rclpy.create_node("flooder")
    phase("node")
    kind = {"/cmd_vel": Twist, "/odom": Odometry, "/joint_states": JointState}[topic]
    if kind is Twist:
        cmd = Twist()
        cmd.linear.x = V_D
        raw = serialize_message(cmd)
    elif not capture:
        raw = serialize_message(kind())
    else:                                     # one genuine message of the driver's
        got: list[bytes] = []
        sub = node.create_subscription(kind, topic, got.append, 1, raw=True)
        phase("subscription")
        deadline = time.monotonic() + 30.0
        while not got and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        phase("captured")
        node.destroy_subscription(sub)
        phase("unsubscribed")
        if not got:
            print("flooder: nothing on", topic, file=sys.stderr)
            return
        raw = got[-1]
    pub = node.create_publisher(kind, topic, 10)
    # matched before the flood: the discovery of a new publisher once blocked the
    # controller's own publication for 330 ms (docs/BENCHMARKS.md), a joining's
    # cost, not a flood's (benchmarks.bench_publish_block measures it alone)
    deadline = time.monotonic() + 10.0
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.05)
    phase("publisher")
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
#: Gaps between two wheel commands longer than this are shown and attributed [s].
GAP_SHOWN = 0.025


@dataclass
class Gap:
    """One gap between two wheel commands (answers), and where it came from.

    ``arrived``: as the watcher received them (the figure the bound is on); ``sent``:
    between their publications by the controller (DDS source timestamps: a gap of the
    watcher's own delivery is the difference); ``no_input``: the longest time in it
    with no odometry published by the simulator (a gap the controller could not fill);
    ``late``: the odometry the closing command answers, published this long before it
    (a late controller); ``sched``: per process sampled, its CPU time and its threads'
    time waiting for a core (runnable, not running) over the gap [s]."""

    at: float              # start, from the window's start [s]
    arrived: float
    sent: float
    no_input: float
    late: float
    sched: dict[str, tuple[float, float]]
    wall: float = 0.0      # its start, system clock [s]
    stops: int = 0         # the watchdog's stops received in it (an input went stale)
    phases: list[tuple[str, float]] = field(default_factory=list)   # the flooder's steps
    states: dict[str, str] = field(default_factory=dict)   # main threads (_Sampler.states)
    collector: list[str] = field(default_factory=list)   # passes over 1 ms in it (--trace)

    def cause(self) -> str:
        """The attribution: ``watcher`` (the gap is not in the publications),
        ``no input`` (the simulator published nothing for most of it), else
        ``controller late``."""
        if self.arrived - self.sent > 0.5 * self.arrived:
            return "watcher"
        if self.no_input >= self.sent - PERIOD:
            return "no input"
        return "controller late"

    def text(self) -> str:
        stops = f", {self.stops} watchdog stops" if self.stops else ""
        if self.phases:
            name, t = min(self.phases, key=lambda p: abs(p[1] - self.wall))
            stops += f", starts {self.wall - t:+.3f} s from the flooder's {name}"
        sched = ", ".join(f"{k} cpu {c * 1e3:.0f} wait {w * 1e3:.0f}"
                          for k, (c, w) in self.sched.items())
        return (f"t+{self.at:.2f} s: {self.arrived * 1e3:.0f} ms arrived, "
                f"{self.sent * 1e3:.0f} sent, no odometry {self.no_input * 1e3:.0f}, "
                f"answer {self.late * 1e3:.0f} after its odometry{stops}: {self.cause()} "
                f"[{sched} ms]"
                + (" main threads: " + "; ".join(f"{k} {v}" for k, v in self.states.items())
                   if self.arrived > 0.1 else "")
                + (f" gc: {', '.join(self.collector)}" if self.collector
                                   else ""))

    def passes(self, trace: Path) -> None:
        """Note the collector passes of ``trace/*.gc`` (:func:`gc_trace`) overlapping
        the gap."""
        end = self.wall + self.arrived
        for f in sorted(trace.glob("*.gc")):
            for line in f.read_text().splitlines():
                fields = line.split()
                if len(fields) != 3:           # a line being written
                    continue
                t, gen, ms = fields
                if float(ms) < 1.0:
                    continue
                t1 = float(t)
                if t1 - float(ms) * 1e-3 <= end and t1 >= self.wall - 0.005:
                    self.collector.append(f"{f.stem} {gen} {float(ms):.0f} ms")


class _Sampler:
    """Every 5 ms, each process's CPU time and run-queue wait (all its threads:
    /proc/PID/task/*/schedstat), in a thread."""

    def __init__(self, pids: dict[str, int]) -> None:
        self.pids = pids
        self.rows: list[tuple[float, dict[str, tuple[int, int]]]] = []
        #: per sample, each process's main thread: its state and where it sleeps
        self.where: list[tuple[float, dict[str, str]]] = []
        #: per sample, the controller's threads: name -> (CPU, wait) [ns] (summed by name)
        self.threads: list[tuple[float, dict[str, tuple[int, int]]]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        if pids:
            self._thread.start()

    @staticmethod
    def _read(pid: int) -> tuple[int, int]:
        cpu = wait = 0
        try:
            for task in os.listdir(f"/proc/{pid}/task"):
                with open(f"/proc/{pid}/task/{task}/schedstat") as f:
                    c, w, _ = f.read().split()
                cpu, wait = cpu + int(c), wait + int(w)
        except (OSError, ValueError):
            pass
        return cpu, wait

    @staticmethod
    def _main_thread(pid: int) -> str:
        """``state:wchan`` of ``pid``'s main thread (R: running or runnable)."""
        try:
            with open(f"/proc/{pid}/stat") as f:
                state = f.read().rsplit(")", 1)[1].split()[0]
            with open(f"/proc/{pid}/wchan") as f:
                return f"{state}:{f.read().strip() or '-'}"
        except (OSError, IndexError):
            return "?"

    def _run(self) -> None:
        while not self._stop.wait(0.005):
            now = time.monotonic()
            self.rows.append((now, {k: self._read(p) for k, p in self.pids.items()}))
            self.where.append((now, {k: self._main_thread(p) for k, p in self.pids.items()}))
            if "controller" in self.pids:
                self.threads.append((now, self._by_thread(self.pids["controller"])))

    @staticmethod
    def _by_thread(pid: int) -> dict[str, tuple[int, int]]:
        out: dict[str, tuple[int, int]] = {}
        try:
            for task in os.listdir(f"/proc/{pid}/task"):
                with open(f"/proc/{pid}/task/{task}/comm") as f:
                    name = "main" if task == str(pid) else f.read().strip()
                with open(f"/proc/{pid}/task/{task}/schedstat") as f:
                    c, w, _ = f.read().split()
                a, b = out.get(name, (0, 0))
                out[name] = (a + int(c), b + int(w))
        except (OSError, ValueError):
            pass
        return out

    def busiest(self, ta: float, tb: float) -> str:
        """The controller's threads by CPU + wait over ``ta``..``tb`` (top 4) [ms]."""
        before = [r for r in self.threads if r[0] <= ta]
        after = [r for r in self.threads if r[0] >= tb]
        if not before or not after:
            return ""
        a, b = before[-1][1], after[0][1]
        d = {k: ((b[k][0] - a.get(k, (0, 0))[0]) * 1e-6, (b[k][1] - a.get(k, (0, 0))[1]) * 1e-6)
             for k in b}
        top = sorted(d.items(), key=lambda x: -(x[1][0] + x[1][1]))[:4]
        return ", ".join(f"{k} {c:.0f}/{w:.0f}" for k, (c, w) in top)

    def states(self, ta: float, tb: float) -> dict[str, str]:
        """Per process, its main thread's states over ``ta``..``tb``, most seen first
        (``state:wchan xN``)."""
        out: dict[str, str] = {}
        for k in self.pids:
            seen: dict[str, int] = {}
            for t, w in self.where:
                if ta <= t <= tb:
                    seen[w[k]] = seen.get(w[k], 0) + 1
            out[k] = " ".join(f"{s} x{n}" for s, n in sorted(seen.items(),
                                                              key=lambda x: -x[1])[:3])
        return out

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()

    def over(self, ta: float, tb: float) -> dict[str, tuple[float, float]]:
        """Per process: CPU time and wait [s] between the samples around ``ta``, ``tb``."""
        before = [r for r in self.rows if r[0] <= ta]
        after = [r for r in self.rows if r[0] >= tb]
        if not before or not after:
            return {}
        a, b = before[-1][1], after[0][1]
        return {k: ((b[k][0] - a[k][0]) * 1e-9, (b[k][1] - a[k][1]) * 1e-9) for k in a}


class _Reader:
    """The news of a topic (``every``: each message) with its arrival and publication
    time, in a thread of its own (a subscription no executor sees: no executor event
    per message; rclpy's EventsExecutor fails on a callback taking the message info)."""

    def __init__(self, node: object, msg_type: object, topic: str,
                 into: list[tuple[float, int, bytes]], every: bool = False) -> None:
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

        from slipctl.ros.intake import CopyFilter, LatestIntake

        self._rclpy, self._into, self._type = _rclpy, into, msg_type
        self._intake = LatestIntake(node, msg_type, topic, depth=200)   # type: ignore
        self._filter = CopyFilter()
        self._every = every                  # copies kept too
        self._ctx = node.context                                         # type: ignore
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        sub = self._intake._sub
        ws = self._rclpy.WaitSet(1, 0, 0, 0, 0, 0, self._ctx.handle)
        while not self._stop:
            ws.clear_entities()
            ws.add_subscription(sub)
            ws.wait(50_000_000)
            while (got := sub.take_message(self._type, True)) is not None:
                raw, info = got
                if self._every or self._filter.news(raw):
                    self._into.append((time.monotonic(), int(info["source_timestamp"]),
                                       bytes(raw)))

    def destroy(self) -> None:
        self._stop = True
        self._thread.join(timeout=2.0)
        self._intake.destroy()


@dataclass
class Window:
    """What one window measured."""

    rate: float            # wheel commands a second
    gap: float             # largest gap between two wheel commands [s]
    omega: float           # mean commanded wheel speed over the wheels [rad/s]
    speed: float           # body speed, odometry [m/s]
    odom: float            # the driver's odometry messages a second (copies not counted)
    cpu: float = 0.0       # the controller's CPU time over the window [s/s]
    gaps: list[Gap] = field(default_factory=list)   # the gaps over GAP_SHOWN
    late: tuple[float, float] = (0.0, 0.0)   # odometry published -> answered: p50, max [s]
    gap_sent: float = 0.0  # largest gap between the answers' publications (DDS stamps) [s]


class Watch:
    """Teleop at 10 Hz, the arrival times of wheel commands, and the simulator's
    odometry publications from its log (``odom_log``: :func:`odom_log`'s file)."""

    def __init__(self, odom_log: Path) -> None:
        import rclpy
        from geometry_msgs.msg import Twist
        from rclpy.context import Context
        from std_msgs.msg import Float64MultiArray

        from slipctl.ros.convert import decode_command
        from slipctl.ros.entry import make_executor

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
        #: (arrival [s, steady], publication [ns, system clock: the DDS source
        #: timestamp], bytes) of each wheel command
        self.wheels: list[tuple[float, int, bytes]] = []
        #: (publication [s, steady], publication [ns, system clock], stamp [ns], x [m],
        #: y [m]) of each odometry message the simulator published, from its log
        self.odom: list[tuple[float, int, int, float, float]] = []
        self._wheels_tap = _Reader(self.node, Float64MultiArray, WHEELS, self.wheels, True)
        self._odom_log, self._odom_read = odom_log, 0
        self._wall = time.time() - time.monotonic()        # system clock - steady [s]

    def read_odom(self) -> None:
        """The simulator's odometry publications logged since the last call."""
        try:
            with self._odom_log.open("rb") as f:
                f.seek(self._odom_read)
                chunk = f.read()
        except FileNotFoundError:
            return
        lines = chunk.split(b"\n")
        self._odom_read += len(chunk) - len(lines[-1])      # a partial last line later
        for line in lines[:-1]:
            src, stamp, x, y = line.split()
            self.odom.append((int(src) * 1e-9 - self._wall, int(src), int(stamp),
                              float(x), float(y)))

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.02)

    def wait_driving(self, limit: float) -> bool:
        """Whether odometry and wheel commands flow within ``limit`` [s]."""
        t0 = time.monotonic()
        while not (self.wheels and self.odom) and time.monotonic() - t0 < limit:
            self.ex.spin_once(timeout_sec=0.05)
            self.read_odom()
        return bool(self.wheels and self.odom)

    def window(self, seconds: float, pids: dict[str, int] | None = None) -> Window:
        """One window of ``seconds``; ``pids``: the processes whose scheduling is
        sampled (name: pid) for the gaps' attribution."""
        sampler = _Sampler(pids or {})
        t0 = time.monotonic()
        self.spin(seconds)
        t1 = time.monotonic()
        sampler.stop()
        self.read_odom()
        # the answers to odometry (the watchdog's stops are not the driving's)
        answers = [(t, src, tag, v) for t, src, (tag, v) in
                   ((t, src, self._decode(m)) for t, src, m in self.wheels if t0 <= t < t1)
                   if tag is not None and tag >= 0]
        times = [t0] + [a[0] for a in answers] + [t1]
        omegas = [sum(a[3]) / len(a[3]) for a in answers if len(a[3])]
        gap = max(b - a for a, b in itertools.pairwise(times))
        speed, n_odom = self._speed(t0, t1)
        w = Window(len(answers) / (t1 - t0), gap, sum(omegas) / max(len(omegas), 1),
                   speed, n_odom / (t1 - t0))
        w.gaps = self._gaps(answers, t0, t1, sampler)
        sent = sorted(a[1] * 1e-9 for a in answers)
        w.gap_sent = max((b - a for a, b in itertools.pairwise(sent)), default=float("nan"))
        w.late = self._lateness(answers)
        return w

    def _lateness(self, answers: Sequence[tuple[float, int, int, object]]) -> tuple[float, float]:
        """The median and largest time [s] from an odometry message's publication to
        the publication of the wheel command answering it."""
        sent = self._odom_sent()
        late = sorted((src - sent[tag]) * 1e-9 for _, src, tag, _ in answers if tag in sent)
        return (late[len(late) // 2], late[-1]) if late else (float("nan"), float("nan"))

    def _odom_sent(self) -> dict[int, int]:
        """Odometry stamp [ns] -> its publication [ns, system clock] (the first)."""
        sent: dict[int, int] = {}
        for _, src, stamp, _, _ in self.odom:
            sent.setdefault(stamp, src)
        return sent

    def _gaps(self, answers: Sequence[tuple[float, int, int, object]], t0: float, t1: float,
              sampler: _Sampler) -> list[Gap]:
        """Every gap of the window over :data:`GAP_SHOWN` between two answers as the
        watcher received them, and its attribution (:class:`Gap`)."""
        sent = self._odom_sent()
        inputs = sorted(sent.values())
        stops = [t for t, _, m in list(self.wheels) if t0 <= t < t1
                 and (self._decode(m)[0] or 0) < 0]
        out: list[Gap] = []
        wall = time.time() - time.monotonic()          # steady -> system clock [s]
        for a, b in itertools.pairwise([None, *answers, None]):
            ta = a[0] if a else t0
            tb = b[0] if b else t1
            if tb - ta <= GAP_SHOWN:
                continue
            # the controller's own publications (a missing end: the arrival's time)
            sa = a[1] * 1e-9 if a else ta + wall
            sb = b[1] * 1e-9 if b else tb + wall
            inside = [x * 1e-9 for x in inputs if sa * 1e9 - 5e6 <= x <= sb * 1e9]
            no_input = max((q - p for p, q in itertools.pairwise([sa, *inside, sb])),
                           default=sb - sa)
            late = (sb - sent[b[2]] * 1e-9) if b and b[2] in sent else float("nan")
            out.append(Gap(ta - t0, tb - ta, sb - sa, no_input, late,
                           sampler.over(ta, tb), ta + wall,
                           sum(1 for t in stops if ta < t < tb)))
            out[-1].states = sampler.states(ta, tb)
            out[-1].states["controller threads cpu/wait ms"] = sampler.busiest(ta, tb)
        return out

    def _speed(self, t0: float, t1: float) -> tuple[float, int]:
        """Body speed over the window: distance in the plane between its first and last
        odometry sample over the simulated time stepped (one control period per sample:
        a realtime simulator that falls behind the wall clock moves its stamps on
        without stepping); a repeated stamp counted once."""
        seen: dict[int, tuple[float, float]] = {}
        for t, _, stamp, x, y in self.odom:
            if t0 <= t < t1:
                seen.setdefault(stamp, (x, y))
        if len(seen) < 2:
            return float("nan"), len(seen)
        stamps = sorted(seen)
        (xa, ya), (xb, yb) = seen[stamps[0]], seen[stamps[-1]]
        dist = ((xb - xa) ** 2 + (yb - ya) ** 2) ** 0.5
        return float(dist / ((len(stamps) - 1) * PERIOD)), len(seen)

    def drop_before(self, t: float) -> None:
        self.read_odom()
        # in place: the wheel commands' reader appends to its list from its thread
        del self.wheels[:sum(1 for x in list(self.wheels) if x[0] < t)]
        del self.odom[:sum(1 for x in self.odom if x[0] < t)]

    def close(self) -> None:
        self._wheels_tap.destroy()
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


def gc_trace(path: str) -> None:
    """Append to ``path`` each collector pass of this process over 1 ms: the system
    clock at its end [s], its generation and its duration [ms] (``--trace``); and so
    each publication over 5 ms (``publish/topic``)."""
    import gc

    log = open(path, "a", buffering=1)  # noqa: SIM115 (open for the process's life)
    started = [0.0]

    def timed(phase: str, info: dict[str, int]) -> None:
        if phase == "start":
            started[0] = time.perf_counter()
        elif (took := time.perf_counter() - started[0]) > 1e-3:
            log.write(f"{time.time():.4f} gc{info['generation']} {took * 1e3:.1f}\n")

    gc.callbacks.append(timed)

    from rclpy.publisher import Publisher  # and each publication over 5 ms

    publish = Publisher.publish

    def published(self: Publisher, msg: object) -> None:
        t = time.perf_counter()
        publish(self, msg)
        if (took := time.perf_counter() - t) > 5e-3:
            log.write(f"{time.time():.4f} publish{self.topic_name} {took * 1e3:.1f}\n")

    Publisher.publish = published             # type: ignore[method-assign]


def odom_log(path: str) -> None:
    """Append to ``path`` each /odom publication of this process (the simulator's):
    ``system time [ns] stamp [ns] x [m] y [m]``, the time taken just before the
    publication (as the middleware's source timestamp is)."""
    from rclpy.publisher import Publisher

    from slipctl.ros.cdr import odometry

    log = open(path, "a", buffering=1)  # noqa: SIM115 (open for the process's life)
    publish = Publisher.publish

    def logged(self: Publisher, msg: object) -> None:
        if self.topic_name == "/odom":
            got = (odometry(bytes(msg)) if isinstance(msg, bytes | bytearray | memoryview)
                   else None)
            if got is None and hasattr(msg, "header") and hasattr(msg, "pose"):
                stamp, pos = msg.header.stamp, msg.pose.pose.position
                got = (stamp.sec * 1_000_000_000 + stamp.nanosec, (pos.x, pos.y))
            if got is not None:
                log.write(f"{time.time_ns()} {got[0]} {got[1][0]!r} {got[1][1]!r}\n")
        publish(self, msg)

    Publisher.publish = logged                # type: ignore[method-assign]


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
             rate: float = 0.0, trace: Path | None = None, nice: int = 0) -> Scenario:
    """Bring the graph up, a quiet window, a flood window on ``topic``, take it down
    (``trace``: each process's collector passes over 1 ms into ``trace/NAME.gc``;
    ``nice``: the flooder's niceness, 0 the graph's own)."""
    run = "import sys; from slipctl.start import {0}; sys.argv[0] = '{0}'; sys.exit({0}())"
    if trace is not None:
        trace.mkdir(parents=True, exist_ok=True)
        run = (f"from benchmarks.bench_flood import gc_trace; gc_trace('{trace}/{{0}}.gc'); "
               + run)
    logs = Path(tempfile.mkdtemp(prefix="bench_flood_"))
    odom = logs / "odom.log"
    # (the simulator's process loads this file for the log, the rest from ``tree``)
    sim = _child("import importlib.util as u, sys; "
                 f"s = u.spec_from_file_location('_flood_log', {__file__!r}); "
                 "m = sys.modules['_flood_log'] = u.module_from_spec(s); "
                 "s.loader.exec_module(m); "
                 f"m.odom_log({str(odom)!r}); " + run.format("sim_bridge"),
                 tree, "--ros-args", "-p", "mode:=realtime")
    ctl = _child(run.format("controller"), tree)
    watch = Watch(odom)
    try:
        if not watch.wait_driving(120.0):
            raise RuntimeError("no odometry and wheel commands within 120 s")
        watch.spin(3.0)                                         # settle on v_d
        c0 = _cpu(ctl.pid)
        pids = {"controller": ctl.pid, "simulator": sim.pid}
        calm = watch.window(quiet, pids)
        calm.cpu = (_cpu(ctl.pid) - c0) / quiet
        flooder = _child(f"import os; os.nice({int(nice)}); "
                         f"from benchmarks.bench_flood import _flood; "
                         f"_flood({TOPICS[topic]!r}, {flood + 2.0}, {rate})", None, out=True)
        lines: list[str] = []

        def read() -> None:
            for ln in cast(Iterable[str], flooder.stdout):
                lines.append(ln.strip())

        reading = threading.Thread(target=read, daemon=True)
        reading.start()
        # the window starts 1 s after the flooder publishes: its set-up (a reliable
        # subscription of the driver's topic to capture a message) is not the flood's,
        # and it blocked the simulator's publication for 330 ms once it fell inside
        # the window (docs/BENCHMARKS.md, "Where the gaps come from")
        t_wait = time.monotonic()
        while (not any(ln.startswith("phase publisher") for ln in lines)
               and flooder.poll() is None and time.monotonic() - t_wait < 60.0):
            watch.spin(0.05)
        watch.spin(1.0)                     # the flood's first messages
        rss0 = _rss_mb(ctl.pid)
        watch.drop_before(time.monotonic())
        c0 = _cpu(ctl.pid)
        flooded = watch.window(flood, {**pids, "flooder": flooder.pid})
        flooded.cpu = (_cpu(ctl.pid) - c0) / flood
        rss1 = _rss_mb(ctl.pid)
        flooder.wait(timeout=60)
        reading.join(timeout=5.0)
        if trace is not None:
            for g in (*calm.gaps, *flooded.gaps):
                g.passes(trace)
        lines = [ln for ln in lines if ln]
        rate = float(lines[-1]) if lines and not lines[-1].startswith("phase") else float("nan")
        phases = [(ln.split()[1], float(ln.split()[2])) for ln in lines if ln.startswith("phase")]
        for g in (*calm.gaps, *flooded.gaps):
            g.phases = phases
        return Scenario(topic, calm, flooded, rate, (rss0, rss1))
    finally:
        watch.close()
        shutil.rmtree(logs, ignore_errors=True)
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
            f"{q.gap * 1e3:.0f} | {f.gap * 1e3:.0f} | {f.gap_sent * 1e3:.0f} | "
            f"{q.late[0] * 1e3:.1f} / {f.late[0] * 1e3:.1f} | "
            f"{q.speed:.3f} | {f.speed:.3f} | {q.omega:.2f} / {f.omega:.2f} | "
            f"{q.odom:.0f} / {f.odom:.0f} | {q.cpu:.2f} / {f.cpu:.2f} | "
            f"{s.rss[1] - s.rss[0]:+.1f} ({s.rss[0]:.0f}) |")


HEADER = ("| tree | flooded | flood msg/s | wheel cmd/s quiet | flooded | wheel cmd per 100 "
          "odometry quiet / flooded | largest gap quiet "
          "[ms] | flooded [ms] | flooded, as published [ms] | odometry to its answer p50 quiet / "
          "flooded [ms] | body speed quiet [m/s] | flooded | mean wheel cmd quiet / "
          "flooded [rad/s] | odometry/s quiet / flooded | controller CPU quiet / flooded "
          "[s/s] | controller RSS growth [MB] (at start) |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n", maxsplit=1)[0])
    ap.add_argument("--topics", default=",".join(TOPICS))
    ap.add_argument("--quiet", type=float, default=6.0, help="quiet window [s]")
    ap.add_argument("--flood", type=float, default=20.0, help="flood window [s]")
    ap.add_argument("--rate", type=float, default=0.0,
                    help="the flood's messages a second (0: as fast as possible)")
    ap.add_argument("--base", type=Path, help="also run against this source tree")
    ap.add_argument("--write", action="store_true", help="update docs/BENCHMARKS.md")
    ap.add_argument("--trace", type=Path, help="the collector passes over 1 ms of the "
                    "controller and the simulator into DIR/controller.gc, sim_bridge.gc")
    ap.add_argument("--flooder-nice", type=int, default=0, metavar="N",
                    help="run the flooder at niceness N (19: it gets a core only when "
                    "the graph leaves one: what the flood costs the graph beyond CPU)")
    ns = ap.parse_args()
    if ns.trace is not None:
        ns.trace.mkdir(parents=True, exist_ok=True)
        gc_trace(str(ns.trace / "bench.gc"))
    load0 = os.getloadavg()[0]
    trees: list[tuple[str, Path | None]] = [("this", None)]
    if ns.base is not None:
        trees.insert(0, ("base", ns.base.resolve()))
    rows = []
    for topic in ns.topics.split(","):
        for name, tree in trees:
            s = scenario(topic, tree, ns.quiet, ns.flood, ns.rate, ns.trace,
                         ns.flooder_nice)
            rows.append(_row(name, s))
            print(rows[-1], flush=True)
            for kind, w in (("quiet", s.quiet), ("flooded", s.flood)):
                print(f"  {kind}: answered {w.late[0] * 1e3:.1f} ms after the odometry "
                      f"(p50), {w.late[1] * 1e3:.0f} ms at most; os.getloadavg "
                      f"{os.getloadavg()[0]:.2f}", flush=True)
                for g in w.gaps:
                    print(f"    gap {g.text()}", flush=True)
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
