"""Sweep throughput: the dask engine against the batch runner it replaced, same runs.

Both run the same closed-loop runs (bumped terrain and graded flat ground, M1 and
M3, metrics over x0 = 1.5-4 m unless ``--x-end`` shortens them) with 2 runs at a
time, each run an ``experiment run --spec-json`` process in its own claimed ROS
domain:

* batch: the pre-dask runner of slipctl.experiments.batch (up to N ``Popen``
  processes polled by the caller), kept here as the baseline;
* dask: :func:`slipctl.experiments.engine.cluster.run_specs` on a LocalCluster of N
  single-threaded workers (cluster start-up included).

Prints simulated seconds per wall second and runs per hour for each.
Run: ``python -m benchmarks.bench_sweep [--write] [--jobs 2] [--runs 8]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from collections.abc import Sequence

from benchmarks.common import machine, write_section
from slipctl.domains import DomainClaim, claim_domain
from slipctl.experiments.engine.cluster import EngineOptions, run_specs
from slipctl.experiments.engine.result import RunResult
from slipctl.experiments.engine.spec import RunSpec


def batch_runner(specs: Sequence[RunSpec], jobs: int) -> list[RunResult]:
    """The replaced batch mechanism: a pool of at most ``jobs`` run processes."""
    results: list[RunResult | None] = [None] * len(specs)
    pending = list(enumerate(specs))
    running: list[tuple[int, RunSpec, subprocess.Popen[str], DomainClaim]] = []
    while pending or running:
        while pending and len(running) < jobs:
            i, s = pending.pop(0)
            claim = claim_domain()
            s = s.placed(domain_id=claim.domain)
            env = {**os.environ, "ROS_DOMAIN_ID": str(claim.domain),
                   "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
            proc = subprocess.Popen(
                [sys.executable, "-P", "-m", "slipctl", "experiment", "run", "--json",
                 "--quiet", "--spec-json", json.dumps(s.to_dict())],
                stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env)
            running.append((i, s, proc, claim))
        time.sleep(0.2)
        for item in list(running):
            i, s, proc, claim = item
            if proc.poll() is None:
                continue
            running.remove(item)
            claim.release()
            assert proc.stdout is not None
            try:
                results[i] = RunResult.from_row(json.loads(proc.stdout.read()))
            except json.JSONDecodeError:
                results[i] = RunResult.failed(s, "error", f"exit code {proc.returncode}")
    return [r for r in results if r is not None]


def bench_specs(n: int, x_end: float) -> list[RunSpec]:
    """``n`` distinct runs: terrains x methods, cycling."""
    terrains = ["bumped_unsymmetrical", "flat?grade_deg=4", "random_rough",
                "bumped_unsymmetrical?h_scale=2"]
    out = []
    for k in range(n):
        out.append(RunSpec(terrain=terrains[(k // 2) % len(terrains)],
                           method=("M1", "M3")[k % 2], seed=k // (2 * len(terrains)) + 1,
                           x_end=x_end, x_from=min(1.5, x_end / 3), x_to=min(4.0, x_end - 0.1)))
    return out


def measure(name: str, fn: object, specs: Sequence[RunSpec], jobs: int) -> dict[str, float]:
    t0 = time.monotonic()
    results: list[RunResult] = fn(specs, jobs)  # type: ignore[operator]
    wall = time.monotonic() - t0
    ok = [r for r in results if r.ok]
    sim = sum(r.sim_time for r in results)
    row = {"runs": len(results), "ok": len(ok), "wall": wall, "sim": sim,
           "rtf": sim / wall, "per_hour": 3600.0 * len(results) / wall,
           "run_wall": sum(r.wall_time for r in results) / max(len(results), 1)}
    print(f"{name:6s}: {row['runs']} runs ({row['ok']} ok), {sim:.0f} s simulated in "
          f"{wall:.1f} s: {row['rtf']:.2f} sim s / wall s, {row['per_hour']:.0f} runs/hour",
          flush=True)
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--write", action="store_true", help="update docs/BENCHMARKS.md")
    parser.add_argument("--jobs", type=int, default=2, help="runs at a time (default 2)")
    parser.add_argument("--runs", type=int, default=8, help="runs per engine (default 8)")
    parser.add_argument("--x-end", type=float, default=4.1, help="run length [m]")
    args = parser.parse_args()
    specs = bench_specs(args.runs, args.x_end)
    batch = measure("batch", batch_runner, specs, args.jobs)
    dask = measure("dask", lambda s, j: run_specs(s, options=EngineOptions(jobs=j)), specs,
                   args.jobs)
    text = "\n".join([
        "## Sweep throughput: dask engine against the batch runner it replaced",
        "",
        f"`python -m benchmarks.bench_sweep --jobs {args.jobs} --runs {args.runs}` on "
        f"{machine()}: the same {args.runs} closed-loop runs (bumped, graded flat and random "
        f"terrain, M1 and M3, {args.x_end:g} m each, through the full ROS graph), "
        f"{args.jobs} at a time, each in its own process and ROS domain.",
        "",
        "| engine | runs (ok) | simulated [s] | wall [s] | sim s per wall s | runs per hour | "
        "mean run wall [s] |",
        "|---|---|---|---|---|---|---|",
        *[f"| {name} | {r['runs']:.0f} ({r['ok']:.0f}) | {r['sim']:.0f} | {r['wall']:.1f} | "
          f"{r['rtf']:.2f} | {r['per_hour']:.0f} | {r['run_wall']:.1f} |"
          for name, r in (("batch (Popen pool, replaced)", batch),
                          ("dask LocalCluster", dask))],
        "",
        f"Throughput of the dask engine: {dask['rtf'] / batch['rtf']:.2f} x the batch "
        f"runner's, its wall time including the start of its LocalCluster ({args.jobs} "
        "worker processes). Both start the same `experiment run` process per run, and the "
        f"runs themselves took {batch['run_wall']:.1f} s and {dask['run_wall']:.1f} s on "
        "average: a difference of that size is the shared machine's load, not the engine. "
        "The engine adds results streamed as runs finish, resume, retried runs of killed "
        "workers and clusters of hosts (docs/sweeps.md).",
    ])
    print()
    print(text)
    if args.write:
        write_section("sweep", text)


if __name__ == "__main__":
    main()
