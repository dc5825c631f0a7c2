"""Quasi-static analysis timing: the Fig. 7 sweep command, one equilibrium, the optimum.

Run: ``python -m benchmarks.bench_quasistatic [--write]`` (``--write`` updates the
"quasistatic" section of docs/BENCHMARKS.md).
"""

from __future__ import annotations

import argparse
import math
import shutil
import subprocess
import sys
import time

from benchmarks.common import best_time, machine, write_section
from slipctl.core.quasistatic.from_rover import default_planar
from slipctl.core.quasistatic.model import QuasiStaticModel
from slipctl.core.quasistatic.optimal import equal_slip, optimal_slips
from slipctl.core.quasistatic.planar import PlanarPose
from slipctl.experiments.studies.fig7_quasistatic import run_fig7

GOAL_S = 10.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--write", action="store_true", help="update docs/BENCHMARKS.md")
    args = parser.parse_args()

    exe = shutil.which("slipctl")
    cmd = ([exe] if exe else [sys.executable, "-m", "slipctl"]) + [
        "quasistatic", "sweep", "--slope-deg", "9", "--json"]
    walls = []
    for _ in range(3):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        walls.append(time.perf_counter() - t0)
    wall = min(walls)

    model = QuasiStaticModel(default_planar().planar)
    pose = PlanarPose.uniform_slope(math.radians(9.0), 2)
    run_fig7(model=model)                                  # warm the compiled kernels
    t_sweep = best_time(lambda: run_fig7(model=model), repeat=3)
    t_one = best_time(lambda: model.solve_ratios(pose, [1.0 / 1.2]), repeat=5, number=10)
    t_eq = best_time(lambda: equal_slip(model, pose), repeat=5, number=10)
    t_opt = best_time(lambda: optimal_slips(model, pose), repeat=3)
    res = run_fig7(model=model)
    n = len(res.sweep)

    lines = [
        f"Measured by `python -m benchmarks.bench_quasistatic` on {machine()}; El-Dorado II "
        "(config/rovers/eldorado2.yaml), 9 degree slope, the paper's 13 ratios.",
        "",
        "| what | time |",
        "|---|---|",
        f"| `slipctl quasistatic sweep --slope-deg 9 --json` (whole process: start-up, "
        f"imports, compiled-kernel load, {n} equilibria, optimum, equal slip), best of 3 | "
        f"{wall:.2f} s (goal < {GOAL_S:g} s) |",
        f"| the same work in-process (`run_fig7`) | {t_sweep * 1e3:.0f} ms |",
        f"| one equilibrium at a given omega_1/omega_2 (`solve_ratios`) | "
        f"{t_one * 1e3:.1f} ms |",
        f"| equal-slip solution (Eq. 13) | {t_eq * 1e3:.1f} ms |",
        f"| energy optimum (Eq. 11, SLSQP + exact re-solve) | {t_opt * 1e3:.0f} ms |",
    ]
    text = "\n".join(lines)
    print(text)
    if args.write:
        write_section("quasistatic", "## Quasi-static analysis\n\n" + text)


if __name__ == "__main__":
    main()
