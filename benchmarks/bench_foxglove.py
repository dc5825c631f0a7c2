"""The Foxglove bridge's cost on the lockstep loop it watches.

Closed-loop runs of the experiment runner (:func:`slipctl.experiments.engine.runner.
run_closed_loop`: sim bridge in lockstep, the M3 controller graph, path follower and
recorder in one process), alternately without and with the Foxglove bridge attached:
``python -m slipctl.foxglove.bridge`` as its own process (what ``slipctl view`` is) on
the run's ROS domain, with a WebSocket client in this process subscribed to the
channels of docs/foxglove-layout.json (the 3-D scene and the plots), and, as the
heaviest session there can be, to every channel offered (all graph topics raw plus
the derived ones).  The ``control`` kind is the layout's session with
``allow_control:=true`` (teleop offered, no client publishing): what the bridge costs
the loop when it could be driven but nobody drives.

Two real-time factors per run: the runner's own (simulated time over the whole run's
wall time, set-up and 1 s of discovery included) and the stepping loop's (simulated
time over the wall time between the first and the last ``step_period``).  Runs
alternate so that load from elsewhere on the machine hits both kinds alike; the
medians are compared.

Run: ``python -m benchmarks.bench_foxglove [--write] [--triples 3] [--seconds 6]
[--base DIR] [--kinds ...]`` (``--write`` updates the "foxglove" section of
docs/BENCHMARKS.md).  ``--base DIR`` adds the kind ``layout@base``: the layout's
session with the bridge run from another source tree (``DIR`` holds its ``slipctl``
and ``sim_bridge``, e.g. ``git archive`` of an older commit), interleaved with the
others, so a change to the bridge is measured against the code before it under the
same load.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from benchmarks.common import machine, write_section
from sim_bridge import node as sim_node
from slipctl.domains import claim_domain
from slipctl.experiments.engine.runner import run_closed_loop
from slipctl.experiments.engine.spec import RunSpec

TERRAIN = "bumped_unsymmetrical"
#: What the layout of docs/foxglove-layout.json shows: the 3-D scene and the plots.
LAYOUT = ("/tf", "/tf_static", "/robot_description", "/terrain/mesh", "/wheel_markers",
          "/slip_estimator/slip", "/odom", "/cmd_vel", "/wheel_velocity_controller/commands")


class _StepClock:
    """Wraps SimBridgeNode.step_period to time the stepping loop."""

    def __init__(self) -> None:
        self.first = self.last = 0.0
        self.count = 0
        self._inner = sim_node.SimBridgeNode.step_period
        clock = self

        def timed(node: Any, executor: Any = None) -> Any:
            out = clock._inner(node, executor)
            now = time.perf_counter()
            if clock.count == 0:
                clock.first = now
            clock.last = now
            clock.count += 1
            return out

        sim_node.SimBridgeNode.step_period = timed  # type: ignore[method-assign,assignment]

    def reset(self) -> None:
        self.first = self.last = 0.0
        self.count = 0

    def rtf(self, period: float = 0.01) -> float:
        return (self.count - 1) * period / max(self.last - self.first, 1e-9)


def _cpu_seconds(pid: int) -> float:
    """User + system CPU time [s] a process used so far (Linux /proc)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return float("nan")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _start_bridge(domain: int, port: int, topics: tuple[str, ...], control: bool = False,
                  source: str | None = None
                  ) -> tuple[subprocess.Popen[str], subprocess.Popen[str]]:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    if source is not None:          # the bridge's code from that tree, before the venv's
        env["PYTHONPATH"] = os.pathsep.join([source, env.get("PYTHONPATH", "")]).rstrip(
            os.pathsep)
    proc = subprocess.Popen(
        [*_off_the_run_core(), sys.executable, "-m", "slipctl.foxglove.bridge", "--ros-args",
         "-p", f"port:={port}", "-p", f"terrain:={TERRAIN}", "--log-level", "warn",
         *(("-p", "allow_control:=true") if control else ())],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline:
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.2):
                break
        except OSError:
            if proc.poll() is not None:
                err = proc.stderr.read() if proc.stderr else ""
                raise RuntimeError(f"bridge exited: {err}") from None
            time.sleep(0.1)
    # the client in its own process too: its decoding must not count as the loop's
    client = subprocess.Popen([*_off_the_run_core(), sys.executable, "-m", "test.wsclient",
                               str(port), *topics],
                              stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    return proc, client


def _off_the_run_core() -> list[str]:
    """Command prefix running a child on the cores the benchmark's run does not hold
    (the run pins itself to one, as every experiment run does; the viewer gets the
    others); empty when there are none or no ``taskset``."""
    others = set(range(os.cpu_count() or 1)) - os.sched_getaffinity(0)
    tool = shutil.which("taskset")
    if not others or tool is None:
        return []
    return [tool, "-c", ",".join(str(c) for c in sorted(others))]


def _stop(proc: subprocess.Popen[str]) -> str:
    proc.send_signal(signal.SIGINT)
    try:
        out, _ = proc.communicate(timeout=10.0)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate(timeout=5.0)
    return out or ""


def one_run(seconds: float, domain: int, clock: _StepClock, watch: tuple[str, ...] | None,
            control: bool = False, source: str | None = None) -> dict[str, float]:
    """One closed-loop run, with the bridge (``control``: allow_control) and a client
    watching ``watch`` (None: no bridge); returns its RTFs (and what the client
    received)."""
    proc = client = None
    bridged = watch is not None
    if watch is not None:
        proc, client = _start_bridge(domain, _free_port(), watch, control, source)
        time.sleep(0.5)                     # the client connects
    clock.reset()
    bridge_cpu0 = _cpu_seconds(proc.pid) if proc is not None else 0.0
    cpu0 = resource.getrusage(resource.RUSAGE_SELF)
    try:
        res = run_closed_loop(RunSpec(terrain=TERRAIN, method="M3", t_limit=seconds,
                                      domain_id=domain))
    finally:
        cpu1 = resource.getrusage(resource.RUSAGE_SELF)
        if proc is not None and client is not None:
            cpu = _cpu_seconds(proc.pid) - bridge_cpu0
            words = _stop(client).split()
            _stop(proc)
    loop_cpu = (cpu1.ru_utime + cpu1.ru_stime - cpu0.ru_utime - cpu0.ru_stime)
    out = {"rtf_run": res.real_time_factor, "rtf_loop": clock.rtf(),
           "timeouts": float(res.lockstep_timeouts),
           "cpu_per_sim_s": loop_cpu / max(res.sim_time, 1e-9)}
    if bridged:
        ok = len(words) == 3 and words[0] == "received"
        out.update(received=float(words[1]) if ok else float("nan"),
                   channels=float(words[2]) if ok else float("nan"),
                   bridge_cpu=cpu / max(res.wall_time, 1e-9))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--write", action="store_true", help="update docs/BENCHMARKS.md")
    parser.add_argument("--triples", type=int, default=3,
                        help="rounds of (no bridge, idle, layout, control, all-channels "
                             "client) runs (default 3)")
    parser.add_argument("--seconds", type=float, default=6.0,
                        help="simulated seconds per run (default 6)")
    parser.add_argument("--base", default=None, metavar="DIR",
                        help="also run the layout's session with the bridge from the "
                             "source tree DIR (kind layout@base)")
    parser.add_argument("--kinds", nargs="+", default=None, metavar="KIND",
                        help="only these kinds (none is always run): idle layout control "
                             "all layout@base")
    args = parser.parse_args()
    from slipctl.domains import pin_to_free_cpu

    pinned = pin_to_free_cpu()          # the runs on one core, as experiment runs are
    clock = _StepClock()
    load0 = os.getloadavg()[0]
    kinds: dict[str, tuple[str, ...] | None] = {"none": None, "idle": (),
                                                "layout": LAYOUT, "control": LAYOUT,
                                                "all": ("*",)}
    if args.base is not None:
        kinds["layout@base"] = LAYOUT
    if args.kinds:
        kinds = {k: v for k, v in kinds.items() if k == "none" or k in args.kinds}
    res: dict[str, list[dict[str, float]]] = {k: [] for k in kinds}
    with claim_domain() as claim:
        for k in range(max(args.triples, 1)):
            n = len(kinds)
            order = list(kinds)[k % n:] + list(kinds)[:k % n]   # rotate the order
            for kind in order:
                r = one_run(args.seconds, claim.domain, clock, kinds[kind],
                            control=kind == "control",
                            source=args.base if kind == "layout@base" else None)
                res[kind].append(r)
                print(f"round {k + 1}, client watching {kind}: RTF run {r['rtf_run']:.2f}, "
                      f"loop {r['rtf_loop']:.2f}, run process CPU "
                      f"{r['cpu_per_sim_s']:.3f} s per simulated s"
                      + (f", client got {r['received']:.0f} messages on "
                         f"{r['channels']:.0f} channels, bridge CPU "
                         f"{100 * r['bridge_cpu']:.0f} % of a core"
                         if kind != "none" else ""),
                      flush=True)

    def med(kind: str, key: str) -> float:
        return statistics.median(r[key] for r in res[kind])

    def cost(kind: str, key: str) -> float:
        """Median over the rounds of the slowdown against the same round's no-bridge run
        (pairs runs close in time, so slow drifts of the machine's load cancel)."""
        return 100.0 * statistics.median(1.0 - r[key] / b[key]
                                         for r, b in zip(res[kind], res["none"], strict=True))

    def more_cpu(kind: str) -> float:
        return 100.0 * statistics.median(r["cpu_per_sim_s"] / b["cpu_per_sim_s"] - 1.0
                                         for r, b in zip(res[kind], res["none"], strict=True))

    lines = [
        "## Foxglove bridge on the lockstep loop",
        "",
        f"Measured by `python -m benchmarks.bench_foxglove` on {machine()}: "
        f"{args.triples} rounds of closed-loop runs of the experiment runner ({TERRAIN}, "
        f"M3, {args.seconds:g} s simulated each), in rotating order: without the bridge; "
        "with `python -m slipctl.foxglove.bridge` attached (its own process, as `slipctl "
        "view`) and a WebSocket client subscribed to the channels of "
        "docs/foxglove-layout.json (`layout`: " + ", ".join(LAYOUT) + "); and with the "
        "client subscribed to every channel offered (`all`). Medians over the rounds; "
        "slowdown = 1 - RTF / RTF of the same round without the bridge.",
        "",
        "| client watching | runner RTF (whole run) | slowdown | stepping-loop RTF "
        "| slowdown | run process CPU per sim s | more CPU | bridge process "
        "| messages to the client per run |",
        "|---|---|---|---|---|---|---|---|---|",
        f"| no bridge | {med('none', 'rtf_run'):.2f} | - | {med('none', 'rtf_loop'):.2f} "
        f"| - | {med('none', 'cpu_per_sim_s'):.3f} s | - | - | - |",
        *(f"| {k} | {med(k, 'rtf_run'):.2f} | {cost(k, 'rtf_run'):.1f} % | "
          f"{med(k, 'rtf_loop'):.2f} | {cost(k, 'rtf_loop'):.1f} % | "
          f"{med(k, 'cpu_per_sim_s'):.3f} s | "
          f"{more_cpu(k):.1f} % | "
          f"{100 * med(k, 'bridge_cpu'):.0f} % of a core | "
          f"{med(k, 'received'):.0f} on {med(k, 'channels'):.0f} channels |"
          for k in kinds if k != "none"),
        "",
        "`idle`: the bridge attached, a client connected but subscribed to nothing. "
        "`control`: the layout's client with `allow_control:=true` (teleop offered, "
        "nobody publishing). `layout@base`: the layout's session with the bridge of "
        "the `--base` source tree (the code before a change), in the same rounds. The "
        "client runs in a process of its own. Requirement: the layout's session slows the "
        "loop by less than 10 %. The machine (2 cores) is shared with other jobs (load "
        f"average {load0:.1f} at the start, {os.getloadavg()[0]:.1f} at the end), so the "
        "wall-clock RTFs scatter widely from run to run and the slowdowns above include "
        "the bridge process taking CPU the loop would otherwise get; the CPU the run "
        "process itself spends per simulated second is the cost the bridge adds to the "
        "loop's own work (DDS delivery to one more reader). Lockstep timeouts: "
        f"{sum(r['timeouts'] for rs in res.values() for r in rs):.0f}.",
    ]
    if pinned is not None:
        lines.append("")
        lines.append(f"The runs were pinned to core {pinned.domain}, as every experiment "
                     "run pins itself; the bridge and the client ran on the other cores.")
    text = "\n".join(lines)
    print(text)
    if args.write:
        write_section("foxglove", text)


if __name__ == "__main__":
    main()
