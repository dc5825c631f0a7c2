"""Terramechanics throughput: batched load solves and one 4-wheel call, vs a quad+brentq reference.

Run: ``python -m benchmarks.bench_terramech [--write]`` (``--write`` updates the
"terramech" section of docs/BENCHMARKS.md).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from benchmarks.common import best_time, machine, write_section
from slipctl.core.rover.params import soil_preset, wheel_preset
from slipctl.core.terramechanics.wheel import WheelSoilModel
from test.support.terramechanics_ref import ReferenceModel

BATCH = 100_000
N_REF = 150


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--write", action="store_true", help="update docs/BENCHMARKS.md")
    parser.add_argument("--soil", default="lunar_regolith_sim_ishigami2007")
    args = parser.parse_args()

    wheel, soil = wheel_preset("ElDoradoII"), soil_preset(args.soil)
    model = WheelSoilModel(wheel, soil)
    ref = ReferenceModel(wheel, soil)
    rng = np.random.default_rng(0)
    W = rng.uniform(20.0, 120.0, BATCH)
    s = rng.uniform(0.05, 0.9, BATCH)

    t0 = time.perf_counter()
    model.solve_load(W[:4], s[:4])
    first_call = time.perf_counter() - t0          # includes loading the compiled cache
    t_batch = best_time(lambda: model.solve_load(W, s), repeat=3)
    st = model.solve_load(W, s)
    w4, s4 = W[:4].copy(), s[:4].copy()
    t_solve4 = best_time(lambda: model.solve_load(w4, s4), repeat=5, number=2000)
    t1_4 = st.theta1[:4].copy()
    tb4 = np.zeros(4)
    t_fwd4 = best_time(lambda: model.forces_raw(t1_4, s4, tb4), repeat=5, number=20000)
    t_fwd4_api = best_time(lambda: model.forces(t1_4, s4), repeat=5, number=5000)

    t0 = time.perf_counter()
    refs = [ref.solve_load(float(W[i]), float(s[i])) for i in range(N_REF)]
    t_ref = (time.perf_counter() - t0) / N_REF
    f_dp = np.array([r.F_DP for r in refs])
    m_r = np.array([r.M_R for r in refs])
    keep = np.abs(f_dp) > 0.01 * W[:N_REF]     # relative error of a pull near 0 is meaningless
    err_dp = float(np.max(np.abs(st.F_DP[:N_REF][keep] - f_dp[keep]) / np.abs(f_dp[keep])))
    err_dp_w = float(np.max(np.abs(st.F_DP[:N_REF] - f_dp) / W[:N_REF]))
    err_mr = float(np.max(np.abs(st.M_R[:N_REF] - m_r) / np.abs(m_r)))
    rate = BATCH / t_batch
    rate_ref = 1.0 / t_ref

    lines = [
        f"Measured by `python -m benchmarks.bench_terramech` on {machine()}; wheel ElDoradoII, "
        f"soil {args.soil}, W uniform in [20, 120] N, s uniform in [0.05, 0.9], "
        f"{model.n_quad} Gauss-Legendre nodes per arc piece.",
        "",
        "| what | slipctl (compiled quadrature) | reference (scipy quad + brentq) | ratio |",
        "|---|---|---|---|",
        f"| load-solved states per second, batch of {BATCH:,} | {rate:,.0f} /s | "
        f"{rate_ref:,.1f} /s | {rate / rate_ref:,.0f}x |",
        f"| one 4-wheel load solve (`solve_load`, 4 states) | {t_solve4 * 1e6:.1f} us | "
        f"{4 * t_ref * 1e3:.0f} ms | {4 * t_ref / t_solve4:,.0f}x |",
        f"| one 4-wheel forward call (`forces_raw`, the simulator's per-step call) | "
        f"{t_fwd4 * 1e6:.2f} us | - | - |",
        f"| one 4-wheel forward call through the validating `forces` API | "
        f"{t_fwd4_api * 1e6:.1f} us | - | - |",
        "",
        f"Accuracy against the reference over {N_REF} states: max relative difference of "
        f"F_DP {100 * err_dp:.1e} % (states with |F_DP| > 1 % of W; max |dF_DP|/W = "
        f"{100 * err_dp_w:.1e} %), of M_R {100 * err_mr:.1e} % (goal: below 0.5 %).",
        f"First call in a fresh process (loads the compiled kernels from numba's cache): "
        f"{first_call:.2f} s. Goals: >= 100,000 states/s batched, < 50 us per 4-wheel call.",
    ]
    text = "\n".join(lines)
    print(text)
    if args.write:
        write_section("terramech", "## Terramechanics\n\n" + text)


if __name__ == "__main__":
    main()
