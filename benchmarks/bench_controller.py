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
import gc
import importlib
import json
import os
import signal
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.callback_groups import CallbackGroup
from rclpy.clock import Clock
from rclpy.node import Node
from rclpy.timer import Timer
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from benchmarks.common import machine, write_section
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
        while time.monotonic() < end and ctx.ok():     # SIGINT shuts the context down
            ex.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def probe_node(out: Path) -> None:
    """The controller process with every subscription and timer callback timed: runs
    :func:`slipctl.nodes.controller.main` with ``Node.create_subscription`` and
    ``Node.create_timer`` wrapped (about 1 us a callback; with the in-process bus,
    :mod:`slipctl.ros.inprocess`, a subscription's callback is its DDS deliveries, a
    handover runs inside the publishing callback, and the estimators' queued deliveries
    and the shared readers' taps are timed too: :func:`_time_handovers`), and writes
    the callbacks as ``[label, start_ns, end_ns, cpu_ns]`` rows
    (``time.perf_counter_ns``: CLOCK_MONOTONIC, the clock of the driver's stamps too;
    ``cpu_ns`` the thread's CPU time in the callback: a callback whose wall time is far
    above it waited for the core) to the JSON file ``out`` when it stops."""
    from rclpy.node import Node as RosNode

    from slipctl.nodes.controller import main as controller_main

    events: list[tuple[str, int, int, int]] = []
    clock, cpu = time.perf_counter_ns, time.thread_time_ns

    def timed(label: str, callback: Callable[..., Any]) -> Callable[..., Any]:
        def run(*args: Any, **kwargs: Any) -> Any:
            start, cpu_start = clock(), cpu()
            try:
                return callback(*args, **kwargs)
            finally:
                events.append((label, start, clock(), cpu() - cpu_start))
        return run

    create_subscription, create_timer = RosNode.create_subscription, RosNode.create_timer

    def subscription(self: RosNode, msg_type: Any, topic: str, callback: Any,
                     *args: Any, **kwargs: Any) -> Any:
        return create_subscription(self, msg_type, topic,
                                   timed(f"{self.get_name()} {topic}", callback),
                                   *args, **kwargs)

    def timer(self: RosNode, timer_period_sec: float, callback: Callable[..., Any],
              callback_group: CallbackGroup | None = None, clock: Clock | None = None,
              autostart: bool = True) -> Timer:
        return create_timer(self, timer_period_sec, timed(f"{self.get_name()} timer", callback),
                            callback_group, clock, autostart)

    RosNode.create_subscription = subscription              # type: ignore[method-assign]
    RosNode.create_timer = timer                            # type: ignore[method-assign]
    # BENCH_CONTROLLER_PUBLISH=1: each publication timed too; BENCH_CONTROLLER_TIME:
    # functions timed too (MODULE:ATTR or MODULE:CLASS.METHOD, comma-separated)
    if os.environ.get("BENCH_CONTROLLER_PUBLISH"):
        from rclpy.publisher import Publisher

        publish = Publisher.publish

        def published(self: Publisher, msg: Any) -> None:
            timed(f"publish {self.topic_name}", lambda: publish(self, msg))()
        Publisher.publish = published                       # type: ignore[method-assign]
    collecting: list[int] = []              # the garbage collector's passes, as `gc N`

    def on_gc(phase: str, info: dict[str, int]) -> None:
        if phase == "start":
            collecting[:] = [clock(), cpu()]
        elif collecting:
            events.append((f"gc {info['generation']}", collecting[0], clock(),
                           cpu() - collecting[1]))
    gc.callbacks.append(on_gc)
    for name in filter(None, os.environ.get("BENCH_CONTROLLER_TIME", "").split(",")):
        module, _, attr = name.partition(":")
        owner: Any = importlib.import_module(module)
        *path, last = attr.split(".")
        for part in path:
            owner = getattr(owner, part)
        setattr(owner, last, timed(attr, getattr(owner, last)))
    _time_handovers(timed)
    profile_to = os.environ.get("BENCH_CONTROLLER_CPROFILE", "")     # a pstats file
    profiler = None
    if profile_to:
        import cProfile

        profiler = cProfile.Profile(time.thread_time)    # CPU time: a loaded machine
        profiler.enable()
    try:
        controller_main([])
    finally:
        if profiler is not None:
            profiler.disable()
            profiler.dump_stats(profile_to)
        out.write_text(json.dumps(events))


def _time_handovers(timed: Callable[[str, Callable[..., Any]], Callable[..., Any]]
                    ) -> None:
    """The deliveries :func:`probe_node`'s wrapped subscriptions do not see, timed by
    ``timed(label, callback)``: the in-process bus's queued ones (``NODE TOPIC
    (queued)``) and the shared sensor readers' taps (``NODE TOPIC (tap)``), in a tree
    that has them."""
    from rclpy.node import Node as RosNode

    try:           # a tree with the in-process bus: its queued deliveries timed too
        from slipctl.ros.inprocess import InProcessBus
    except ImportError:
        pass
    else:
        run_later = InProcessBus.run_later

        def queued(self: InProcessBus, reader: Any, msg: bytes) -> None:
            timed(f"{reader.node} {reader.topic} (queued)",
                  lambda: run_later(self, reader, msg))()
        InProcessBus.run_later = queued                     # type: ignore[method-assign]
    try:           # a tree with the shared sensor readers: each tap's callback timed
        from slipctl.ros.shared_intake import SensorHub
    except ImportError:
        pass
    else:
        tap = SensorHub.tap

        def tapped(self: SensorHub, node: RosNode, msg_type: Any, topic: str,
                   callback: Callable[[bytes], None], *args: Any, **kwargs: Any) -> Any:
            return tap(self, node, msg_type, topic,
                       timed(f"{node.get_name()} {topic} (tap)", callback), *args, **kwargs)
        SensorHub.tap = tapped                              # type: ignore[method-assign]


#: The key prefix of a callback's CPU time in :func:`period_breakdown`'s rows.
CPU_OF = "cpu of "


def period_breakdown(events: list[tuple[str, int, int, int]], sent: dict[int, float],
                     answered: dict[int, float]) -> dict[str, np.ndarray]:
    """Per period, what the controller did between the driver's /odom publication
    (``sent``: odometry stamp -> perf_counter [s]) and the wheel command's arrival
    (``answered``): the time [s] inside each callback label (0 in a period it did not
    run), ``busy`` (every callback of the window), ``waiting`` (the rest: deliveries,
    the executor's wake-ups, another process on the core) and ``callbacks`` (how many
    ran), ``cpu`` (the controller's CPU time in those callbacks: ``busy`` far above it
    means the callbacks waited for the core, another process had it), and per label
    its CPU time (key ``CPU_OF + label``).  A callback is
    counted for the part of it inside the window (its CPU time in proportion)."""
    rows = sorted(events, key=lambda e: e[1])
    starts = np.array([e[1] for e in rows], dtype=np.int64)
    labels = sorted({e[0] for e in rows})
    out: dict[str, list[float]] = {k: [] for k in (*labels, *(CPU_OF + k for k in labels),
                                                   "busy", "waiting", "callbacks", "cpu")}
    for stamp in sorted(set(sent) & set(answered)):
        t0, t1 = int(sent[stamp] * 1e9), int(answered[stamp] * 1e9)
        first = max(int(np.searchsorted(starts, t0)) - 1, 0)
        last = int(np.searchsorted(starts, t1))
        inside = dict.fromkeys(labels, 0.0)
        inside_cpu = dict.fromkeys(labels, 0.0)
        count = 0
        for label, start, end, cpu_ns in rows[first:last]:
            part = min(end, t1) - max(start, t0)
            if part > 0:
                inside[label] += part * 1e-9
                inside_cpu[label] += cpu_ns * 1e-9 * part / max(end - start, 1)
                count += 1
        busy, used = sum(inside.values()), sum(inside_cpu.values())
        for label in labels:
            out[label].append(inside[label])
            out[CPU_OF + label].append(inside_cpu[label])
        out["busy"].append(busy)
        out["waiting"].append((t1 - t0) * 1e-9 - busy)
        out["callbacks"].append(float(count))
        out["cpu"].append(used)
    return {k: np.array(v) for k, v in out.items()}


#: Seconds between the controller's first answer and the start of the measurement.
WARM_UP = 2.0
#: The slowest periods a probe pass lists (``BENCH_CONTROLLER_SLOWEST``).
SLOWEST = int(os.environ.get("BENCH_CONTROLLER_SLOWEST", "5"))


def measure(executor_kind: str, seconds: float, domain: int,  # noqa: PLR0915 (one script)
            stages: bool = True, tree: Path | None = None,
            probe: bool = False, env: dict[str, str] | None = None
            ) -> dict[str, np.ndarray]:
    """Per-stamp latencies [s]: ``total`` (odom published to wheel command received) and,
    with ``stages``, the receive time of each intermediate topic, with the controller on
    ``executor_kind``.  Subscribing to the intermediate topics makes the controller
    publish them to this process too, which costs it time: the totals are taken from a
    pass without them.

    Every message is matched by the odometry stamp it carries (TwistStamped header,
    the targets' stamp, the command's tag), so no latency is paired with the wrong
    period.

    ``tree``: the source tree whose controller runs (None: this one); this script, the
    driver, is always this tree's.  ``probe``: the controller's callbacks are timed
    (:func:`probe_node`) and the result also holds :func:`period_breakdown`'s rows,
    keyed ``"probe " + label``.  ``env``: more environment for the controller's process
    (``SLIPCTL_SHARED_INTAKE=0``).
    """
    from slipctl.core.rover.driven import DrivenRover
    from slipctl.core.rover.rover_file import default_rover
    from slipctl.ros.convert import WATCHDOG, command_tag, decode_targets, stamp_ns

    here = Path(__file__).resolve()
    tree = here.parent.parent if tree is None else tree
    env = {**os.environ, **(env or {}), "SLIPCTL_EXECUTOR": executor_kind,
           "ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
           "PYTHONPATH": str(tree)}
    probe_file = Path(os.environ.get("TMPDIR", "/tmp")) / f"bench_controller_{os.getpid()}.json"
    if executor_kind == "echo":
        target = [str(here), "--echo-node", str(seconds + 30.0)]
    elif probe:
        target = [str(here), "--probe-node", str(probe_file)]
    else:
        target = ["-m", "slipctl.nodes.controller"]
    proc = subprocess.Popen([sys.executable, *target], env=env, cwd=tree,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    rover = DrivenRover.from_model(default_rover())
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
    js.name = list(dict.fromkeys([*rover.wheel_joints, *rover.steering_joints,
                                  *rover.chain_joints, *rover.other_joints]))
    js.position, js.effort = [0.0] * len(js.name), [0.0] * len(js.name)
    js.velocity = [1.0] * rover.n_wheels + [0.0] * (len(js.name) - rover.n_wheels)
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
        wait = 5 if executor_kind == "echo" else 20     # the echo has nothing to keep
        try:
            _, log = proc.communicate(timeout=wait)  # read: a full pipe would block it
        except subprocess.TimeoutExpired:           # stuck in its wind-down: killed
            proc.kill()
            _, log = proc.communicate()
            if executor_kind != "echo":
                log += f"\n(did not stop within {wait} s of SIGINT: killed)"
        if log.strip():
            print(f"the controller's log ({tree.name}):\n{log.rstrip()}", file=sys.stderr)
    kinds = list(seen) if stages else ["odom", "command"]
    stamps = [s for s in seen["odom"] if all(s in seen[k] for k in kinds)]
    out = {"total": np.array([seen["command"][s] - seen["odom"][s] for s in stamps])}
    if stages:
        for name, a, b in STAGES:
            out[name] = np.array([seen[b][s] - seen[a][s] for s in stamps])
    if probe:
        events = json.loads(probe_file.read_text())
        probe_file.unlink()
        kept = set(stamps)
        rows = period_breakdown(events, {s: t for s, t in seen["odom"].items() if s in kept},
                                seen["command"])
        out.update({f"probe {k}": v for k, v in rows.items()})
    return out


#: The rows of :func:`period_breakdown` that are sums, not callbacks.
_SUMS = ("probe busy", "probe waiting", "probe callbacks", "probe cpu")


def _outlier(rows: dict[str, np.ndarray], i: int) -> str:
    """Period ``i`` of a probe pass in a few words: its total, the waiting and the
    largest callbacks [ms]."""
    parts = sorted(((float(v[i]), k.removeprefix("probe ")) for k, v in rows.items()
                    if k.startswith("probe ") and k not in _SUMS
                    and not k.startswith("probe " + CPU_OF)), reverse=True)
    inside = ", ".join(f"{label} {v * 1e3:.2f}" for v, label in parts[:3] if v > 0)
    return (f"{rows['total'][i] * 1e3:.2f} ms: waiting {rows['probe waiting'][i] * 1e3:.2f}, "
            f"{int(rows['probe callbacks'][i])} callbacks taking "
            f"{rows['probe busy'][i] * 1e3:.2f} of which CPU {rows['probe cpu'][i] * 1e3:.2f}"
            f" ({inside})")


def compare(trees: dict[str, tuple[Path, dict[str, str]]], rounds: int, seconds: float,
            probe: bool = True) -> str:
    """``rounds`` rounds, each an echo-floor pass and one pass (EventsExecutor, probed:
    ``probe``) of each tree's controller (a tree: its source and more environment for
    its process), the trees taking turns (and starting the round in turn); medians over
    the rounds, each tree's p50 and p99 over the round's floor too, and the per-callback
    breakdown of :func:`period_breakdown` as the mean time per period [us].  A pass that
    measured nothing (a controller that did not start) is left out, and said."""
    got: dict[str, list[dict[str, np.ndarray]]] = {k: [] for k in ("echo", *trees)}
    over: dict[str, list[tuple[float, float]]] = {k: [] for k in trees}
    empty: list[str] = []
    load0 = os.getloadavg()[0]
    loads = [load0]
    for r in range(rounds):
        order = list(trees) if r % 2 == 0 else list(trees)[::-1]
        floor: dict[str, np.ndarray] | None = None
        for name in ["echo", *order]:
            tree, env = trees.get(name, (None, {}))
            with claim_domain() as claim:
                one = measure("echo" if name == "echo" else "events", seconds,
                              domain=claim.domain, stages=False, tree=tree,
                              probe=probe and name != "echo", env=env)
            if one["total"].size == 0:
                empty.append(f"{name} in round {r + 1}")
                continue
            got[name].append(one)
            if name == "echo":
                floor = one
            elif floor is not None:
                over[name].append(tuple(float(np.percentile(one["total"], q)
                                              - np.percentile(floor["total"], q))
                                        for q in (50, 99)))  # type: ignore[arg-type]
        loads.append(os.getloadavg()[0])
    load1 = os.getloadavg()[0]
    got = {k: v for k, v in got.items() if v}

    def med(name: str, fn: Callable[[np.ndarray], float]) -> str:
        return f"{statistics.median(fn(g['total']) * 1e3 for g in got[name]):.2f} ms"

    def above(name: str, i: int) -> str:
        if not over.get(name):
            return "-"
        return (f"{statistics.median(o[i] for o in over[name]) * 1e3:+.2f} ms ("
                + ", ".join(f"{o[i] * 1e3:+.2f}" for o in over[name]) + ")")

    lines = [
        f"Machine: {machine()}; 1-minute load average {load0:.1f} at the start, "
        f"{load1:.1f} at the end (the machine was shared with other work; after each "
        f"round: {', '.join(f'{x:.1f}' for x in loads[1:])}).",
        f"{rounds} rounds of {seconds:g} s at 100 Hz; each round the echo floor, then each "
        "tree's `controller` (EventsExecutor)"
        + (" with its callbacks timed" if probe else "") + ", the trees taking "
        "turns. Medians over the rounds of each pass's p50, p99 and max, and of each "
        "pass's p50 and p99 less the round's floor (each round's in brackets); this "
        "script, the driver, is the same for all."
        + (f" Left out, nothing measured: {', '.join(empty)}." if empty else ""),
        "",
        "| controller | samples (median) | p50 | p99 | max | p50 over the floor | "
        "p99 over the floor |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, passes in got.items():
        label = "none: the echo (the floor)" if name == "echo" else name
        lines.append(f"| {label} | {statistics.median(g['total'].size for g in passes):.0f}"
                     f" | {med(name, lambda v: float(np.percentile(v, 50)))} | "
                     f"{med(name, lambda v: float(np.percentile(v, 99)))} | "
                     f"{med(name, lambda v: float(v.max()))} | {above(name, 0)} | "
                     f"{above(name, 1)} |")
    trees = {k: v for k, v in trees.items() if k in got}
    if not probe:
        return "\n".join(lines)
    labels = sorted({k for name in trees for g in got[name] for k in g
                     if k.startswith("probe ") and k not in _SUMS
                     and not k.startswith("probe " + CPU_OF)})
    lines += ["", "Where a period's time goes, from /odom sent to the wheel command received: "
              "per callback of the controller (its node and topic) the median over the "
              "periods of its time inside the window / of its CPU time there, then the "
              "window's `busy` (every callback), the controller's `CPU` in them (busy far "
              "above it: the callbacks waited for a core another process had) and "
              "`waiting` (the rest: the deliveries between the nodes and the processes, "
              "the executor's wake-ups); median over the rounds [us].", "",
              "| callback | " + " | ".join(trees) + " |",
              "|---|" + "---|" * len(trees)]

    def cell(k: str, fn: Callable[[np.ndarray], float], n: str, scale: float = 1e6,
             fmt: str = ".0f") -> str:
        return format(statistics.median(fn(g[k]) * scale if k in g else 0.0
                                        for g in got[n]), fmt)

    def p50(v: np.ndarray) -> float:
        return float(np.median(v))

    for k in labels:
        label = k.removeprefix("probe ")
        lines.append(f"| {label} | " + " | ".join(
            f"{cell(k, p50, n)} / {cell('probe ' + CPU_OF + label, p50, n)}"
            for n in trees) + " |")
    for k, title in (("probe busy", "busy"), ("probe cpu", "CPU in the callbacks"),
                     ("probe waiting", "waiting")):
        lines.append(f"| **{title}** | " + " | ".join(cell(k, p50, n) for n in trees) + " |")
    lines.append("| callbacks per period | " + " | ".join(
        cell("probe callbacks", p50, n, 1.0, ".0f") for n in trees) + " |")
    lines += ["", "The slowest periods of each tree (all rounds):", ""]
    for name in trees:
        worst = sorted(((float(g["total"][i]), r, i) for r, g in enumerate(got[name])
                        for i in range(g["total"].size)), reverse=True)[:SLOWEST]
        lines.append(f"- {name}: " + "; ".join(
            f"period {i} of round {r + 1}, {_outlier(got[name][r], i)}" for _, r, i in worst))
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--write", action="store_true", help="update docs/BENCHMARKS.md")
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--base", type=Path, help="source tree to compare with, "
                        "side by side (a worktree of an older commit)")
    parser.add_argument("--probe", action="store_true",
                        help="only the per-callback breakdown of this tree")
    parser.add_argument("--off", action="store_true", help="this tree with the shared "
                        "sensor reader off (SLIPCTL_SHARED_INTAKE=0) as well, side by side")
    parser.add_argument("--no-probe", action="store_true", help="--base / --off without "
                        "the callbacks timed")
    parser.add_argument("--rounds", type=int, default=5,
                        help="rounds of --base / --probe / --off")
    parser.add_argument("--env", action="append", default=[], metavar="NAME=VALUE[,...]",
                        help="this tree with these environment variables as well, side by "
                        "side (repeatable: one row each)")
    parser.add_argument("--echo-node", type=float, metavar="S", help=argparse.SUPPRESS)
    parser.add_argument("--probe-node", type=Path, metavar="FILE", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.echo_node is not None:
        echo_node(args.echo_node)
        return
    if args.probe_node is not None:
        probe_node(args.probe_node)
        return
    if args.base is not None or args.probe or args.off or args.env:
        here = Path(__file__).resolve().parent.parent
        trees: dict[str, tuple[Path, dict[str, str]]] = {"this tree": (here, {})}
        if args.off:
            trees["this tree, SLIPCTL_SHARED_INTAKE=0"] = (here,
                                                           {"SLIPCTL_SHARED_INTAKE": "0"})
        for spec in args.env:
            env = dict(kv.split("=", 1) for kv in spec.split(",") if "=" in kv)
            if not env:
                parser.error(f"--env {spec!r}: expected NAME=VALUE[,NAME=VALUE...]")
            trees[f"this tree, {spec}"] = (here, env)
        if args.base is not None:
            base = args.base.resolve()
            rev = subprocess.run(["git", "-C", str(base), "rev-parse", "--short", "HEAD"],
                                 capture_output=True, text=True, check=False).stdout.strip()
            trees[f"base ({rev or base.name})"] = (base, {})
        text = compare(trees, args.rounds, args.seconds, probe=not args.no_probe)
        print(text)
        if args.write:
            write_section("controller-ab", "## Controller latency against its base\n\n"
                          + text)
        return
    rows, stages = [], []
    events = np.zeros(0)                  # the EventsExecutor's latencies [ms]
    for kind in ("events", "single"):
        with claim_domain() as claim:
            lat = {k: v * 1e3 for k, v in measure(kind, args.seconds, domain=claim.domain,
                                                   stages=False).items()}
            lat.update({k: v * 1e3 for k, v in measure(kind, args.seconds,
                                                        domain=claim.domain).items()
                        if k != "total"})
        name = "EventsExecutor" if kind == "events" else "SingleThreadedExecutor"
        t = lat["total"]
        if kind == "events":
            events = t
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
        "one delivery here; with the controller's in-process bus the command path runs "
        "inside one callback and the intermediate topics are published after the wheel "
        "command, so the later stages can read negative: the analysis below):",
        "",
        "| controller executor | stage | p50 | p99 |",
        "|---|---|---|---|",
        *stages,
        "",
        f"The floor row replaces the controller process by an echo that answers each /odom "
        f"with a wheel command at once: the two cross-process deliveries alone take "
        f"{floor:.2f} ms at p50 here. The goal (p50 within 1 ms of the floor, p99 under "
        f"3 ms): the EventsExecutor's p50 {np.percentile(events, 50) - floor:+.2f} ms over "
        f"the floor, its p99 {np.percentile(events, 99):.2f} ms.",
    ])
    print(text)
    if args.write:
        write_section("controller", "## Controller graph latency\n\n" + text)


if __name__ == "__main__":
    main()
