"""The controller's start: launch to the first wheel command, and its imports.

Per run, ``slipctl.start.controller`` (what ``ros2 run slipctl controller`` runs) is
started as a fresh process while this process already watches
``/wheel_velocity_controller/commands``: the time from the launch to the controller's
first wheel-command line on its output (the mux's first watchdog stop, ``wheels held
at zero``: nothing drives it, so it stops, and that stop is its first command) and to
the first wheel command received here (that, plus DDS discovery); and, in another
fresh process, the time ``import slipctl.nodes.wheel_command_mux`` takes (the module
the controller starts with) and whether it imports numba.  The launch inherits this
process's environment: the ROS wheels' re-exec (scripts/env.sh) is not in the figures.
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
import threading
import time
from pathlib import Path
from typing import Any

from benchmarks.common import machine, write_section

ROOT = Path(__file__).resolve().parent.parent
WHEELS = "/wheel_velocity_controller/commands"
CONTROLLER = ("import sys; from slipctl.start import controller; "
              "sys.argv[0] = 'controller'; sys.exit(controller())")
IMPORTS = ("import time, sys; t0 = time.perf_counter(); "
           "import slipctl.nodes.wheel_command_mux; t1 = time.perf_counter(); "
           "print(t1 - t0, int('numba' in sys.modules))")
#: The mux's log line of its first command (a stop: no targets yet).
FIRST_LINE = "wheels held at zero"


def _env(tree: Path | None) -> dict[str, str]:
    env = dict(os.environ)
    if tree is not None:                  # ``-c`` puts the working directory first
        env["PYTHONPATH"] = str(tree)
    return env


def imports(tree: Path | None) -> tuple[float, float]:
    """Seconds of ``import slipctl.nodes.wheel_command_mux`` in a fresh process, and 1
    if that imported numba (else 0)."""
    out = subprocess.run([sys.executable, "-c", IMPORTS], env=_env(tree), cwd=tree or ROOT,
                         capture_output=True, text=True, check=True).stdout.split()
    return float(out[0]), float(out[1])


def first_command(watch: Any, tree: Path | None, limit: float = 60.0) -> tuple[float, float]:
    """Seconds from the controller's launch to its first wheel-command line, and to its
    first wheel command received here."""
    watch.subscribe()                   # a new reader: nothing of the last run reaches it
    line: list[float] = []
    t0 = time.monotonic()
    proc = subprocess.Popen([sys.executable, "-c", CONTROLLER], env=_env(tree),
                            cwd=tree or ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)

    def read() -> None:
        assert proc.stdout is not None
        for text in proc.stdout:
            if FIRST_LINE in text and not line:
                line.append(time.monotonic())

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        while not (watch.got and line) and time.monotonic() - t0 < limit:
            watch.ex.spin_once(timeout_sec=0.005)
        return ((line[0] - t0) if line else float("nan"),
                (watch.got[0] - t0) if watch.got else float("nan"))
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        reader.join(timeout=5)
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
    starts: dict[str, list[tuple[float, float]]] = {name: [] for name, _ in trees}
    imps: dict[str, list[tuple[float, float]]] = {name: [] for name, _ in trees}
    watch = Watch()
    try:
        for _ in range(ns.runs):
            for name, tree in trees:
                imps[name].append(imports(tree))
                starts[name].append(first_command(watch, tree))
                (line, seen), (imp, numba) = starts[name][-1], imps[name][-1]
                print(name, f"{line:.2f} s to the first command line, {seen:.2f} s to the "
                      f"first command seen; the mux's imports {imp:.2f} s "
                      f"(numba: {bool(numba)})", flush=True)
    finally:
        watch.close()
    load1 = os.getloadavg()[0]
    rows = [f"| {name} | {_stats([a for a, _ in starts[name]])} | "
            f"{_stats([b for _, b in starts[name]])} | {_stats([i for i, _ in imps[name]])} | "
            f"{'yes' if any(n for _, n in imps[name]) else 'no'} |" for name, _ in trees]
    text = "\n".join([
        f"Machine: {machine()}; load average {load0:.1f} at the start, {load1:.1f} at the "
        f"end (2 cores shared with other sessions); {ns.runs} runs per tree, taking turns.",
        "", "| tree | launch to the first wheel-command line [s] best / median | launch to "
        "the first wheel command seen by another process [s] | import "
        "slipctl.nodes.wheel_command_mux [s] | numba imported by it |",
        "|---|---|---|---|---|", *rows])
    print(text)
    if ns.write:
        write_section("start", "## The controller's start\n\n"
                      "`python -m benchmarks.bench_start --base DIR --runs 3 --write` (DIR: "
                      "`git archive main`; goal: ready within 2 s)\n\n" + text)


if __name__ == "__main__":
    main()
