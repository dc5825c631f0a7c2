"""The full graph in lockstep, against the world alone, with a per-period breakdown.

One closed-loop run as the experiment runner makes it (sim bridge in lockstep, the
four controller nodes, the path follower and the recorder, one process, one
EventsExecutor) on the bumped unsymmetrical terrain with method M3, and, in the same
benchmark run, the bare ``SimWorld`` stepping the same number of periods with a
constant command.  Every subscription and timer callback is timed per node (the
callbacks are wrapped when the nodes create them), as are the executor's
``spin_once``, the world's ``step`` (pybullet's share measured inside it) and the
bridge's publishing; the executor's own share is ``spin_once`` minus the callbacks
it ran.  CPU time of the process is reported beside wall time.

Run: ``python -m benchmarks.bench_graph [--write] [--periods 1000] [--runs 2]``
(``--write`` updates the "graph" section of docs/BENCHMARKS.md).

Against another source tree (a worktree of an older commit), side by side in one run:
``python -m benchmarks.bench_graph --base DIR [--rounds 5] [--write]``: each round runs
the world alone and one graph run in a fresh process of either tree, the two trees
taking turns (and starting the round in turn), so both see the same machine load;
best and median per tree ("graph-ab" section with ``--write``).  The base tree needs
``slipctl.experiments.engine.runner`` (any commit since the n-wheel work).
Every run claims a ROS domain of its own: two graphs of a machine on one domain
would answer each other's periods.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.common import graph_main, machine, write_section

Timings = dict[str, float]


class _Timed:
    """Accumulates wall time per key; wraps callables."""

    def __init__(self) -> None:
        self.t: Timings = defaultdict(float)
        self.n: dict[str, int] = defaultdict(int)
        self.inside = 0.0          # callback time while inside spin_once
        self.stepping = False      # inside the bridge's step_period (the loop proper)

    def wrap(self, key: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*a: Any, **k: Any) -> Any:
            if not self.stepping:
                return fn(*a, **k)
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                dt = time.perf_counter() - t0
                self.t[key] += dt
                self.n[key] += 1
                self.inside += dt
        return timed


def _instrument(timed: _Timed) -> Callable[[], None]:
    """Patch rclpy so every node's callbacks, the executor and the bridge are timed;
    returns the undo."""
    import rclpy.node

    from sim_bridge.node import SimBridgeNode
    from sim_bridge.world import SimWorld
    from slipctl.experiments.engine import runner

    node_cls = rclpy.node.Node
    orig_sub, orig_timer = node_cls.create_subscription, node_cls.create_timer
    orig_make = runner.make_executor
    orig_pub, orig_step = SimBridgeNode.publish_state, SimWorld.step
    orig_period = SimBridgeNode.step_period

    def create_subscription(self: Any, msg_type: Any, topic: str, callback: Any,
                            *a: Any, **k: Any) -> Any:
        return orig_sub(self, msg_type, topic, timed.wrap(self.get_name(), callback), *a, **k)

    def create_timer(self: Any, period: float, callback: Any, *a: Any, **k: Any) -> Any:
        return orig_timer(self, period, timed.wrap(self.get_name(), callback), *a, **k)

    class Executor:
        def __init__(self, inner: Any) -> None:
            self._inner = inner

        def _timed(self, spin: Callable[[], None]) -> None:
            if not timed.stepping:
                spin()
                return
            before = timed.inside
            t0 = time.perf_counter()
            spin()
            dt = time.perf_counter() - t0
            timed.t["spin_once"] += dt
            timed.t["spin_callbacks"] += timed.inside - before

        def spin_once(self, timeout_sec: float | None = None) -> None:
            self._timed(lambda: self._inner.spin_once(timeout_sec=timeout_sec))

        def spin_until_future_complete(self, future: Any,
                                       timeout_sec: float | None = None) -> None:
            self._timed(lambda: self._inner.spin_until_future_complete(
                future, timeout_sec=timeout_sec))

        def __getattr__(self, name: str) -> Any:
            return getattr(self._inner, name)

    def make_executor(kind: str = "events", context: Any = None) -> Any:
        return Executor(orig_make(kind, context=context))

    def publish_state(self: Any, state: Any) -> None:
        t0 = time.perf_counter()
        orig_pub(self, state)
        timed.t["publish"] += time.perf_counter() - t0

    def step_period(self: Any, executor: Any = None) -> Any:
        timed.stepping = True
        t0 = time.perf_counter()
        try:
            return orig_period(self, executor)
        finally:
            timed.t["loop"] += time.perf_counter() - t0
            timed.n["loop"] += 1
            timed.stepping = False

    def step(self: Any, n_steps: int = 1) -> None:
        t0 = time.perf_counter()
        orig_step(self, n_steps)
        timed.t["world_step"] += time.perf_counter() - t0

    node_cls.create_subscription = create_subscription  # type: ignore[method-assign]
    node_cls.create_timer = create_timer  # type: ignore[method-assign,assignment]
    runner.make_executor = make_executor
    SimBridgeNode.publish_state = publish_state  # type: ignore[method-assign]
    SimWorld.step = step  # type: ignore[method-assign]
    SimBridgeNode.step_period = step_period  # type: ignore[method-assign]

    def undo() -> None:
        node_cls.create_subscription = orig_sub  # type: ignore[method-assign]
        node_cls.create_timer = orig_timer  # type: ignore[method-assign]
        runner.make_executor = orig_make
        SimBridgeNode.publish_state = orig_pub  # type: ignore[method-assign]
        SimWorld.step = orig_step  # type: ignore[method-assign]
        SimBridgeNode.step_period = orig_period  # type: ignore[method-assign]

    return undo


def world_alone(periods: int) -> float:
    """Real-time factor of the bare world (10 physics steps a period + state())."""
    from sim_bridge.config import SimConfig
    from sim_bridge.world import SimWorld

    with SimWorld(SimConfig(terrain="bumped_unsymmetrical")) as w:
        w.set_wheel_velocity_targets(np.full(4, 2.0))
        t0 = time.perf_counter()
        for _ in range(periods):
            w.state()
            w.step(10)
        return periods * 0.01 / (time.perf_counter() - t0)


def delivery_cost(n: int = 3000) -> float:
    """Wall time [us] of one publish to one raw subscription of the same process plus
    the EventsExecutor's take and dispatch of it to an empty callback (a 4-value
    Float64MultiArray, as most of the graph's messages): the least a delivery of the
    graph costs.  Best of 5 rounds of ``n``."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from std_msgs.msg import Float64MultiArray

    from slipctl.ros.entry import make_executor

    ctx = Context()
    rclpy.init(context=ctx)
    node = Node("bench_delivery", context=ctx)
    ex = make_executor("events", context=ctx)
    ex.add_node(node)
    got = [0]
    try:
        pub = node.create_publisher(Float64MultiArray, "/bench_graph/delivery", 10)
        node.create_subscription(Float64MultiArray, "/bench_graph/delivery",
                                 lambda _b: got.__setitem__(0, got[0] + 1), 10, raw=True)
        end = time.monotonic() + 2.0
        while pub.get_subscription_count() == 0 and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        msg = Float64MultiArray(data=[0.0, 1.0, 2.0, 3.0])
        best = float("inf")
        for _ in range(5):
            t0 = time.perf_counter()
            for _ in range(n):
                pub.publish(msg)
                ex.spin_once(timeout_sec=0.0)
            best = min(best, (time.perf_counter() - t0) / n)
        if got[0] != 5 * n:
            raise RuntimeError(f"delivery benchmark: {got[0]} of {5 * n} messages arrived")
        return best * 1e6
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)


def graph_run(periods: int) -> dict[str, Any]:
    """One instrumented closed-loop run of ``periods`` control periods."""
    import sim_bridge.world as world_mod
    from slipctl.domains import claim_domain
    from slipctl.experiments.engine.runner import RunSpec, run_closed_loop

    timed = _Timed()
    undo = _instrument(timed)
    physics: list[float] = []
    orig_timing = world_mod.SimWorld.timing

    def timing(self: Any) -> dict[str, float]:
        out = orig_timing(self)
        physics.append(out["physics"])
        return out

    world_mod.SimWorld.timing = timing  # type: ignore[method-assign]
    try:
        with claim_domain() as claim:
            spec = RunSpec(terrain="bumped_unsymmetrical", method="M3", v_d=0.2, x_end=50.0,
                           t_limit=periods * 0.01 - 1e-9, x_from=0.5, x_to=1.0,
                           domain_id=claim.domain)
            cpu0 = time.process_time()
            res = run_closed_loop(spec)
            cpu = time.process_time() - cpu0
    finally:
        undo()
        world_mod.SimWorld.timing = orig_timing  # type: ignore[method-assign]
    return {"result": res, "t": dict(timed.t), "n": dict(timed.n), "cpu": cpu}


def breakdown(run: dict[str, Any]) -> list[tuple[str, float]]:
    """(item, us per period) rows from an instrumented run."""
    res, t = run["result"], run["t"]
    per = 1e6 / max(res.periods, 1)
    node_rows = {k: v for k, v in t.items() if k not in _NOT_CALLBACKS}
    rows = [
        ("world step (pybullet + terramechanics + per-step loop)", t.get("world_step", 0.0)),
        ("sim message construction + publishes", t.get("publish", 0.0)),
        ("executor inside its spin calls (take, deserialize, dispatch)",
         t.get("spin_once", 0.0) - t.get("spin_callbacks", 0.0)),
    ]
    for name in ("inverse_kinematics", "slip_estimator", "velocity_compensator",
                 "wheel_command_mux", "path_follower", "recorder", "slip_tracker",
                 "sim_bridge"):
        if name in node_rows:
            rows.append((f"{name} callbacks", node_rows.pop(name)))
    rows.extend((f"{k} callbacks", v) for k, v in sorted(node_rows.items()))
    return [(k, v * per) for k, v in rows]


def run(periods: int, runs: int) -> str:
    alone = max(world_alone(periods) for _ in range(2))
    graphs = [graph_run(periods) for _ in range(runs)]
    delivery = delivery_cost()
    best = max(graphs, key=lambda g: g["result"].real_time_factor)
    res = best["result"]
    rtf = res.real_time_factor
    wall_per = best["t"]["loop"] / best["n"]["loop"] * 1e6
    world_per = 0.01 / alone * 1e6
    lines = [
        f"Machine: {machine()}; load average {os.getloadavg()[0]:.1f} at the end.",
        f"{res.periods} periods of 10 ms, bumped unsymmetrical terrain, M3, the "
        f"experiment runner's graph (bridge, 4 controller nodes, path follower, "
        f"recorder, slip tracker); best of {runs} runs.",
        "",
        "| set-up | real-time factor | wall per period |",
        "|---|---|---|",
        f"| world alone (SimWorld, state + 10 steps) | {alone:.1f}x | {world_per:.0f} us |",
        f"| full graph in lockstep, the stepping loop | {1e4 / wall_per:.2f}x | "
        f"{wall_per:.0f} us |",
        f"| full graph, the whole run (with start-up, discovery, shut-down) | {rtf:.2f}x | "
        f"{res.wall_time / res.periods * 1e6:.0f} us |",
        "",
        f"ROS overhead per period (stepping loop minus world alone): "
        f"{wall_per - world_per:.0f} us; CPU time of the run's process (whole run) "
        f"{best['cpu'] / res.periods * 1e6:.0f} us per period.",
        "",
        "| item (per period) | us | share of the period |",
        "|---|---|---|",
    ]
    rows = breakdown(best)
    total = sum(v for _, v in rows)
    for k, v in rows:
        lines.append(f"| {k} | {v:.0f} | {100 * v / wall_per:.1f} % |")
    lines.append(f"| (measured items) | {total:.0f} | {100 * total / wall_per:.1f} % |")
    lines.append("")
    lines.append("Items are timed inside the bridge's stepping loop only; the rest of a "
                 "period is the loop's own Python and idle waits for DDS delivery.")
    dispatches = sum(v for k, v in best["n"].items() if k not in _NOT_CALLBACKS) / res.periods
    floor = world_per + dispatches * delivery
    lines += [
        "",
        f"The floor of this graph here: {dispatches:.1f} callbacks a period (each topic "
        f"once per subscriber), and one publish-and-deliver to an empty raw callback "
        f"costs {delivery:.1f} us (measured in the same benchmark run), so the world "
        f"alone plus the deliveries take {world_per:.0f} + {dispatches:.1f} x "
        f"{delivery:.1f} = {floor:.0f} us a period before any node does its work: at "
        f"most {1e4 / floor:.1f}x real time (5x is a 2000 us period).",
    ]
    return "\n".join(lines)


#: Keys of the timings that are not node callbacks.
_NOT_CALLBACKS = ("spin_once", "spin_callbacks", "publish", "world_step", "loop")


def measure(periods: int) -> dict[str, float]:
    """One round in this process: the world alone (best of 2) and one graph run."""
    alone = max(world_alone(periods) for _ in range(2))
    g = graph_run(periods)
    res = g["result"]
    loop = 1e4 / (g["t"]["loop"] / g["n"]["loop"] * 1e6)
    return {"world": alone, "loop": loop, "whole": res.real_time_factor,
            "cpu_us": g["cpu"] / res.periods * 1e6, "final_x": res.final_x,
            "timeouts": res.lockstep_timeouts}


def _round(tree: Path, periods: int) -> dict[str, float]:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--json",
                          "--periods", str(periods)], cwd=tree, env=env, check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def compare(base: Path, rounds: int, periods: int) -> str:
    """Side by side against the tree ``base``, ``rounds`` rounds taking turns."""
    here = Path(__file__).resolve().parent.parent
    rev = subprocess.run(["git", "-C", str(base), "rev-parse", "--short", "HEAD"],
                         capture_output=True, text=True, check=False).stdout.strip()
    trees = {"this tree": here, f"base ({rev or base.name})": base}
    got: dict[str, list[dict[str, float]]] = {k: [] for k in trees}
    load0 = os.getloadavg()[0]
    for r in range(rounds):
        for name in (list(trees) if r % 2 == 0 else list(trees)[::-1]):
            got[name].append(_round(trees[name], periods))
    load1 = os.getloadavg()[0]
    lines = [
        f"Machine: {machine()}; 1-minute load average {load0:.1f} at the start, "
        f"{load1:.1f} at the end (the machine was shared with other work).",
        f"{rounds} rounds of {periods} periods (bumped unsymmetrical, M3), the trees taking "
        "turns; each round a fresh process per tree: the world alone (best of 2), then one "
        "graph run. Ratio = real-time factor of the graph / that of the world alone in the "
        "same process. Best and median over the rounds.",
        "",
        "| tree | whole run / world alone | stepping loop / world alone | whole run RTF | "
        "stepping loop RTF | world alone RTF | CPU per period | final x |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, rows in got.items():
        whole = [g["whole"] / g["world"] for g in rows]
        loop = [g["loop"] / g["world"] for g in rows]

        def bm(vals: list[float], fmt: str) -> str:
            return f"{max(vals):{fmt}} / {statistics.median(vals):{fmt}}"

        lines.append(
            f"| {name} | {bm(whole, '.3f')} | {bm(loop, '.3f')} | "
            f"{bm([g['whole'] for g in rows], '.2f')}x | {bm([g['loop'] for g in rows], '.2f')}x"
            f" | {bm([g['world'] for g in rows], '.2f')}x | "
            f"{min(g['cpu_us'] for g in rows):.0f} / "
            f"{statistics.median(g['cpu_us'] for g in rows):.0f} us | "
            f"{', '.join(sorted({format(g['final_x'], '.6f') for g in rows}))} m |")
    lines += ["", "(best / median; CPU: least / median CPU time of the run's process per "
              "period, whole run.)"]
    return "\n".join(lines)


def main() -> None:
    if "--json" in sys.argv or "--base" in sys.argv:
        ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n", maxsplit=1)[0])
        ap.add_argument("--json", action="store_true", help=argparse.SUPPRESS)
        ap.add_argument("--base", type=Path, help="source tree to compare with")
        ap.add_argument("--rounds", type=int, default=5)
        ap.add_argument("--periods", type=int, default=1000)
        ap.add_argument("--write", action="store_true", help="update docs/BENCHMARKS.md")
        ns = ap.parse_args()
        if ns.json:
            from slipctl.domains import pin_to_free_cpu

            claim = pin_to_free_cpu()
            print(json.dumps(measure(ns.periods)))
            del claim
            return
        text = compare(ns.base.resolve(), ns.rounds, ns.periods)
        print(text)
        if ns.write:
            write_section("graph-ab", "## The full graph in lockstep against its base\n\n"
                          + text)
        return
    graph_main(__doc__ or "", run, "graph", "The full graph in lockstep")


if __name__ == "__main__":
    main()
