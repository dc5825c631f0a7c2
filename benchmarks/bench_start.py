"""The controller's start: launch to the first wheel command, and its imports.

Per run, ``slipctl.start.controller`` (what ``ros2 run slipctl controller`` runs) is
started as a fresh process while this process already watches
``/wheel_velocity_controller/commands``: the time from the launch to the first wheel
command received (the mux's first watchdog stop: nothing drives it, so it stops, and
that stop is its first command line), and, in another fresh process, the time
``import slipctl.nodes.controller`` takes and the share of it that is numba's import.
The trees take turns (``--base DIR``: a source tree, e.g. ``git archive main | tar -x
-C DIR``), so both see the same machine load; best and median of ``--runs``.

Run: ``python -m benchmarks.bench_start [--runs 5] [--base DIR] [--write]`` ("start"
section of docs/BENCHMARKS.md).
"""

from __future__ import annotations

import argparse
import os
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from benchmarks.common import machine, write_section

ROOT = Path(__file__).resolve().parent.parent
WHEELS = "/wheel_velocity_controller/commands"
CONTROLLER = ("import sys; from slipctl.start import controller; "
              "sys.argv[0] = 'controller'; sys.exit(controller())")
IMPORTS = ("import time; t0 = time.perf_counter(); import numba; t1 = time.perf_counter(); "
           "import slipctl.nodes.controller; t2 = time.perf_counter(); "
           "print(t2 - t0, t1 - t0)")
IMPORTS_NO_NUMBA_FIRST = ("import time, sys; t0 = time.perf_counter(); "
                          "import slipctl.nodes.controller; t1 = time.perf_counter(); "
                          "print(t1 - t0, 'numba' in sys.modules)")


def _env(tree: Path | None) -> dict[str, str]:
    env = dict(os.environ)
    if tree is not None:                  # ``-c`` puts the working directory first
        env["PYTHONPATH"] = str(tree)
    return env


def imports(tree: Path | None) -> tuple[float, float]:
    """Seconds of ``import slipctl.nodes.controller`` in a fresh process, and of numba's
    import within it (numba imported first, alone)."""
    out = subprocess.run([sys.executable, "-c", IMPORTS], env=_env(tree), cwd=tree or ROOT,
                         capture_output=True, text=True, check=True).stdout.split()
    return float(out[0]), float(out[1])


def first_command(watch: Any, tree: Path | None, limit: float = 60.0) -> float:
    """Seconds from the controller's launch to its first wheel command here."""
    watch.subscribe()                   # a new reader: nothing of the last run reaches it
    t0 = time.monotonic()
    proc = subprocess.Popen([sys.executable, "-c", CONTROLLER], env=_env(tree),
                            cwd=tree or ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        while not watch.got and time.monotonic() - t0 < limit:
            watch.ex.spin_once(timeout_sec=0.005)
        return (watch.got[0] - t0) if watch.got else float("nan")
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        # the old controller's node gone from the graph before the next start
        end = time.monotonic() + 2.0
        while time.monotonic() < end:
            watch.ex.spin_once(timeout_sec=0.05)


class Watch:
    """The arrival times of wheel commands."""

    def __init__(self) -> None:
        import rclpy
        from std_msgs.msg import Float64MultiArray

        from slipctl.ros.entry import make_executor

        rclpy.init()
        self._rclpy = rclpy
        self.node = rclpy.create_node("start_watch")
        self.ex = make_executor("events")
        self.ex.add_node(self.node)
        self._type = Float64MultiArray
        self.got: list[float] = []
        self._sub: Any = None

    def subscribe(self) -> None:
        if self._sub is not None:
            self.node.destroy_subscription(self._sub)
        got: list[float] = []
        self.got = got
        self._sub = self.node.create_subscription(
            self._type, WHEELS, lambda _m: got.append(time.monotonic()), 10, raw=True)

    def close(self) -> None:
        self.ex.shutdown()
        self.node.destroy_node()
        self._rclpy.shutdown()


def _stats(xs: list[float]) -> str:
    return f"{min(xs):.2f} / {statistics.median(xs):.2f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n", maxsplit=1)[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--base", type=Path, help="also run against this source tree")
    ap.add_argument("--write", action="store_true", help="update docs/BENCHMARKS.md")
    ns = ap.parse_args()
    trees: list[tuple[str, Path | None]] = [("this", None)]
    if ns.base is not None:
        trees.insert(0, ("base", ns.base.resolve()))
    load0 = os.getloadavg()[0]
    starts: dict[str, list[float]] = {name: [] for name, _ in trees}
    imps: dict[str, list[tuple[float, float]]] = {name: [] for name, _ in trees}
    watch = Watch()
    try:
        for _ in range(ns.runs):
            for name, tree in trees:
                imps[name].append(imports(tree))
                starts[name].append(first_command(watch, tree))
                print(name, f"{starts[name][-1]:.2f} s to the first command, imports "
                      f"{imps[name][-1][0]:.2f} s (numba {imps[name][-1][1]:.2f} s)", flush=True)
    finally:
        watch.close()
    load1 = os.getloadavg()[0]
    rows = [f"| {name} | {_stats(starts[name])} | {_stats([i for i, _ in imps[name]])} | "
            f"{_stats([n for _, n in imps[name]])} |" for name, _ in trees]
    text = "\n".join([
        f"Machine: {machine()}; load average {load0:.1f} at the start, {load1:.1f} at the "
        f"end (2 cores shared with other sessions); {ns.runs} runs per tree, taking turns.",
        "", "| tree | launch to the first wheel command [s] best / median | import "
        "slipctl.nodes.controller [s] | of which numba [s] |", "|---|---|---|---|", *rows])
    print(text)
    if ns.write:
        write_section("start", "## The controller's start\n\n"
                      "`python -m benchmarks.bench_start --base DIR --write` (goal: "
                      "ready within 2 s)\n\n" + text)


if __name__ == "__main__":
    main()
