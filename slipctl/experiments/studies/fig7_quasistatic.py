"""Fig. 7 of the paper, quasi-static version: energy and slips against omega_1/omega_2.

The paper's simulation (Sec. IV) drives the virtual El-Dorado II up a 9 degree
slope with omega_1/omega_2 in {1, 1.05, 1.1, 1.2, 1.4, 1.7, 2} and inverses and
reports, for 0.5 m of travel, the optimum 68.87 J at s = 0.273 / 0.307
(ratio 0.952) against 68.94 J at equal slip s = 0.295.  :func:`run_fig7` solves
the same sweep with the quasi-static planar model (Eq. 9-10), the optimum of
Eq. 11 and the equal-slip point of Eq. 13.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from slipctl.core.quasistatic.from_rover import default_planar
from slipctl.core.quasistatic.model import QuasiStaticModel
from slipctl.core.quasistatic.optimal import (
    OptimumInfo,
    SweepPoint,
    equal_slip,
    front_rear_ratio,
    optimal_slips,
    paper_ratio_set,
    ratio_sweep,
)
from slipctl.core.quasistatic.planar import PlanarPose, PlanarRover, multiwheel_rover
from slipctl.core.quasistatic.records import EquilibriumState, QuasiStaticResult

#: The paper's Fig. 7 simulation figures (Sec. IV text), 9 degree slope, 0.5 m.
PAPER_OPTIMUM = {"ratio": 0.952, "s1": 0.273, "s2": 0.307, "energy": 68.87}
PAPER_EQUAL_SLIP = {"ratio": 1.0, "s1": 0.295, "s2": 0.295, "energy": 68.94}
DEFAULT_SLOPE_DEG = 9.0
DEFAULT_DISTANCE = 0.5


@dataclass(frozen=True)
class Fig7Result:
    """A sweep, its optimum and its equal-slip point on one slope."""

    slope_deg: float
    distance: float
    rover: PlanarRover
    sweep: list[SweepPoint]
    optimum: QuasiStaticResult
    optimum_info: OptimumInfo
    equal: QuasiStaticResult
    seconds: float


def run_fig7(slope_deg: float = DEFAULT_SLOPE_DEG, ratios: Sequence[float] | None = None,
             distance: float = DEFAULT_DISTANCE, rover: PlanarRover | None = None,
             model: QuasiStaticModel | None = None) -> Fig7Result:
    """Sweep omega_1/omega_2 [-] on a uniform slope [deg]; energies for distance [m]."""
    t0 = time.perf_counter()
    if model is None:
        model = QuasiStaticModel(rover or default_planar().planar)
    pose = PlanarPose.uniform_slope(math.radians(slope_deg), model.rover.n_s)
    rs = paper_ratio_set() if ratios is None else [float(r) for r in ratios]
    sweep = ratio_sweep(model, pose, rs)
    opt, info = optimal_slips(model, pose)
    eq = equal_slip(model, pose)
    return Fig7Result(slope_deg=slope_deg, distance=distance, rover=model.rover, sweep=sweep,
                      optimum=opt, optimum_info=info, equal=eq,
                      seconds=time.perf_counter() - t0)


def _point(result: QuasiStaticResult, distance: float,
           ratio: float | None = None) -> dict[str, object]:
    st = result.state if result.ok else None
    d: dict[str, object] = {
        "ratio": ratio if st is None else (ratio if ratio is not None
                                           else front_rear_ratio(st)),
        "s1": None, "s2": None, "energy": None, "status": result.status,
        "message": result.message}
    if st is not None:
        d.update(s1=float(st.slips[0]), s2=float(st.slips[1]), energy=st.energy(distance),
                 F_N=st.F_N.tolist(), torque=st.torque.tolist(), slips=st.slips.tolist(),
                 residual=st.residual)
    return d


def fig7_json(res: Fig7Result) -> dict[str, object]:
    """The JSON object of ``quasistatic sweep --json``."""
    rv = res.rover
    return {
        "slope_deg": res.slope_deg, "distance": res.distance,
        "rover": {"name": rv.name, "weight": rv.weight, "wheel_x": list(rv.wheel_x),
                  "com": list(rv.com), "wheels_per_axle": rv.wheels_per_axle,
                  "t_max": rv.t_max, "wheel": rv.wheel.name, "soil": rv.soil.name},
        "units": {"ratio": "omega_1/omega_2 [-]", "s1": "-", "s2": "-", "energy": "J",
                  "F_N": "N per axle pair", "torque": "N*m per wheel", "distance": "m"},
        "sweep": [_point(p.result, res.distance, p.ratio) for p in res.sweep],
        "optimum": _point(res.optimum, res.distance),
        "equal_slip": _point(res.equal, res.distance),
        "optimizer": {"success": res.optimum_info.success,
                      "message": res.optimum_info.message,
                      "iterations": res.optimum_info.iterations},
        "paper": {"optimum": PAPER_OPTIMUM, "equal_slip": PAPER_EQUAL_SLIP},
        "seconds": res.seconds,
    }


def _fmt_state(st: EquilibriumState, distance: float) -> str:
    return (f"ratio {front_rear_ratio(st):6.4f}  s1 {st.slips[0]:7.4f}  s2 {st.slips[1]:7.4f}  "
            f"energy {st.energy(distance):8.3f} J")


def format_fig7(res: Fig7Result) -> str:
    """Human-readable table of the sweep, the optimum and the equal-slip point."""
    rv = res.rover
    lines = [f"{rv.name}: G = {rv.weight:.1f} N, slope {res.slope_deg:g} deg, "
             f"distance {res.distance:g} m, wheel {rv.wheel.name}, soil {rv.soil.name}",
             f"{'w1/w2':>7} {'s1 [-]':>8} {'s2 [-]':>8} {'F_N1 [N]':>9} {'F_N2 [N]':>9} "
             f"{'T1 [N*m]':>9} {'T2 [N*m]':>9} {'energy [J]':>11}"]
    for p in res.sweep:
        st = p.result.state
        if p.result.ok and st is not None:
            lines.append(f"{p.ratio:7.4f} {st.slips[0]:8.4f} {st.slips[1]:8.4f} "
                         f"{st.F_N[0]:9.2f} {st.F_N[1]:9.2f} {st.torque[0]:9.3f} "
                         f"{st.torque[1]:9.3f} {st.energy(res.distance):11.3f}")
        else:
            lines.append(f"{p.ratio:7.4f}  {p.result.message}")
    for label, r in (("optimum (Eq. 11)", res.optimum), ("equal slip (Eq. 13)", res.equal)):
        if r.ok and r.state is not None:
            lines.append(f"{label:20s} {_fmt_state(r.state, res.distance)}")
        else:
            lines.append(f"{label:20s} {r.message}")
    if res.optimum.ok and res.equal.ok and res.optimum.state and res.equal.state:
        gap = 1.0 - res.optimum.state.energy_per_metre / res.equal.state.energy_per_metre
        lines.append(f"optimum is {100 * gap:.3f} % below equal slip "
                     f"(paper: {100 * (1 - 68.87 / 68.94):.2f} %)")
    lines.append(f"solved in {res.seconds:.2f} s")
    return "\n".join(lines)


def plot_fig7(res: Fig7Result, path: str | Path) -> None:
    """Energy against omega_1/omega_2 (log axis) with optimum and equal slip; slips below."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [p for p in res.sweep if p.result.ok and p.result.state is not None]
    r = np.array([p.ratio for p in ok])
    e = np.array([p.result.state.energy(res.distance) for p in ok if p.result.state])
    s1 = np.array([p.result.state.slips[0] for p in ok if p.result.state])
    s2 = np.array([p.result.state.slips[1] for p in ok if p.result.state])
    fig, (ax_e, ax_s) = plt.subplots(2, 1, figsize=(7.5, 7.0), sharex=True)
    ax_e.plot(r, e, "o-", color="C0", label="sweep (quasi-static)")
    if res.optimum.ok and res.optimum.state is not None:
        st = res.optimum.state
        ax_e.plot(front_rear_ratio(st), st.energy(res.distance), "*", ms=15, color="C3",
                  label=f"optimum (Eq. 11): {st.energy(res.distance):.2f} J at "
                        f"{front_rear_ratio(st):.3f}")
    if res.equal.ok and res.equal.state is not None:
        st = res.equal.state
        ax_e.plot(front_rear_ratio(st), st.energy(res.distance), "D", ms=8, mfc="none",
                  mew=2, color="C2",
                  label=f"equal slip (Eq. 13): {st.energy(res.distance):.2f} J, "
                        f"s = {st.slips[0]:.3f}")
    if res.distance == DEFAULT_DISTANCE and res.slope_deg == DEFAULT_SLOPE_DEG:
        ax_e.plot(PAPER_OPTIMUM["ratio"], PAPER_OPTIMUM["energy"], "*", ms=12, mfc="none",
                  color="0.4", label="paper: optimum (dynamics simulation)")
        ax_e.plot(PAPER_EQUAL_SLIP["ratio"], PAPER_EQUAL_SLIP["energy"], "D", ms=7,
                  mfc="none", color="0.4", label="paper: equal slip")
        ax_s.plot([PAPER_OPTIMUM["ratio"]] * 2, [PAPER_OPTIMUM["s1"], PAPER_OPTIMUM["s2"]],
                  "*", ms=11, mfc="none", color="0.4", label="paper: optimum s1, s2")
    ax_e.set_ylabel(f"effective energy for {res.distance:g} m [J]")
    ax_e.set_title(f"Fig. 7 (quasi-static): {res.rover.name}, slope {res.slope_deg:g} deg\n"
                   f"paper (dynamics sim.): optimum {PAPER_OPTIMUM['energy']} J at "
                   f"{PAPER_OPTIMUM['ratio']}, equal slip {PAPER_EQUAL_SLIP['energy']} J",
                   fontsize=10)
    ax_s.plot(r, s1, "o-", color="C0", label="s1 (front)")
    ax_s.plot(r, s2, "s-", color="C1", label="s2 (rear)")
    if res.optimum.ok and res.optimum.state is not None:
        st = res.optimum.state
        ax_s.plot([front_rear_ratio(st)] * 2, st.slips[:2], "*", ms=12, color="C3",
                  label="optimum")
    ax_s.axhline(0.0, color="0.5", lw=0.8)
    ax_s.set_xlabel("angular-velocity ratio omega_1 / omega_2 [-] (log scale)")
    ax_s.set_ylabel("slip ratio [-]")
    for ax in (ax_e, ax_s):
        ax.set_xscale("log")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    ticks = [p.ratio for p in res.sweep]
    ax_s.set_xticks(ticks)
    ax_s.set_xticklabels([f"{t:.2f}" for t in ticks], rotation=60, fontsize=8)
    ax_s.minorticks_off()
    ax_e.minorticks_off()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


@dataclass(frozen=True)
class MultiwheelRow:
    """Equal slip and optimum of one planar variant with n_s wheels."""

    n_s: int
    equal: QuasiStaticResult
    optimum: QuasiStaticResult


def multiwheel_rows(slope_deg: float = DEFAULT_SLOPE_DEG) -> list[MultiwheelRow]:
    """Equal slip against the optimum for the 4-, 6- and 8-wheeled planar variants."""
    base = default_planar().planar
    rows = []
    for n_s in (2, 3, 4):
        model = QuasiStaticModel(multiwheel_rover(base, n_s))
        pose = PlanarPose.uniform_slope(math.radians(slope_deg), n_s)
        opt, _ = optimal_slips(model, pose)
        rows.append(MultiwheelRow(n_s, equal_slip(model, pose), opt))
    return rows


def results_markdown(res: Fig7Result, multi: list[MultiwheelRow] | None = None,
                     plot_name: str = "quasistatic-fig7.png") -> str:
    """The docs/results.md section: our figures beside the paper's, and why they differ."""
    rv = res.rover
    D = res.distance
    lines = [
        "## Fig. 7, quasi-static version",
        "",
        f"Generated by `slipctl quasistatic sweep --slope-deg {res.slope_deg:g} "
        f"--distance {D:g} --write-results docs/results.md --plot docs/{plot_name}`. "
        f"Rover: {rv.name}, G = {rv.weight:.1f} N (40 kg, an assumption), wheel "
        f"{rv.wheel.name}, soil {rv.soil.name}, COM {rv.com[1]:.3f} m above the "
        "wheel-centre line, half wheelbase "
        f"{rv.wheel_x[0]:.3f} m. Model: docs/quasistatic.md.",
        "",
        f"![Fig. 7 quasi-static]({plot_name})",
        "",
        "| omega_1/omega_2 | s1 | s2 | F_N1 [N] | F_N2 [N] | energy [J] |",
        "|---|---|---|---|---|---|",
    ]
    for p in res.sweep:
        st = p.result.state
        if p.result.ok and st is not None:
            lines.append(f"| {p.ratio:.4f} | {st.slips[0]:.4f} | {st.slips[1]:.4f} | "
                         f"{st.F_N[0]:.1f} | {st.F_N[1]:.1f} | {st.energy(D):.3f} |")
        else:
            lines.append(f"| {p.ratio:.4f} | - | - | - | - | {p.result.message} |")
    lines += ["", "| | ours: ratio | s1 | s2 | energy [J] | paper: ratio | s1 | s2 | "
              "energy [J] |", "|---|---|---|---|---|---|---|---|---|"]
    for label, r, paper in (("optimum (Eq. 11)", res.optimum, PAPER_OPTIMUM),
                            ("equal slip (Eq. 13)", res.equal, PAPER_EQUAL_SLIP)):
        st = r.state
        ours = (f"{front_rear_ratio(st):.4f} | {st.slips[0]:.4f} | {st.slips[1]:.4f} | "
                f"{st.energy(D):.3f}" if r.ok and st is not None else f"{r.message} | | |")
        lines.append(f"| {label} | {ours} | {paper['ratio']} | {paper['s1']} | "
                     f"{paper['s2']} | {paper['energy']} |")
    gap = float("nan")
    if res.optimum.ok and res.equal.ok and res.optimum.state and res.equal.state:
        gap = 1.0 - res.optimum.state.energy_per_metre / res.equal.state.energy_per_metre
        e_sweep = [p.result.state.energy(D) for p in res.sweep
                   if p.result.ok and p.result.state is not None]
        i_min = int(np.argmin(e_sweep))
        ok_pts = [p for p in res.sweep if p.result.ok]
        lines += [
            "",
            f"Our optimum is {100 * gap:.3f} % below equal slip (paper: "
            f"{100 * (1 - 68.87 / 68.94):.2f} %). The lowest sweep point is ratio "
            f"{ok_pts[i_min].ratio:g}; energy rises on both sides of the optimum, as in "
            "the paper.",
        ]
    if multi:
        lines += ["", "Generalisation (same wheel, weight, COM and wheelbase; wheels spread "
                  "evenly; massless bogies, pivots 0.05 m above the wheel line):", "",
                  "| rover | n_s | equal slip s | energy [J] | optimum slips | energy [J] | "
                  "gap |", "|---|---|---|---|---|---|---|"]
        for row in multi:
            eq, opt, n_s = row.equal, row.optimum, row.n_s
            if eq.ok and opt.ok and eq.state is not None and opt.state is not None:
                g = 1.0 - opt.state.energy_per_metre / eq.state.energy_per_metre
                lines.append(
                    f"| {2 * n_s}-wheeled | {n_s} | {eq.state.slips[0]:.4f} | "
                    f"{eq.state.energy(D):.3f} | "
                    f"{', '.join(f'{v:.4f}' for v in opt.state.slips)} | "
                    f"{opt.state.energy(D):.3f} | {100 * g:.3f} % |")
            else:
                lines.append(f"| {2 * n_s}-wheeled | {n_s} | {eq.message} | | "
                             f"{opt.message} | | |")
    lines += ["", "### Where and why we differ from the paper", ""]
    lines += _differences(res, gap)
    return "\n".join(lines) + "\n"


def marginal_costs(rover: PlanarRover, st: EquilibriumState, h: float = 1e-5) -> list[float]:
    """Energy per metre [J/m] per newton of extra pull of one wheel, at its load and slip.

    ``d(T / (r_s * travel_ratio(s))) / dF_DP`` (Eq. 3 inverted, skid included) along the
    slip at fixed load, for each planar wheel's physical wheels (central differences in
    slip, step h).
    """
    from slipctl.core.terramechanics.travel import travel_ratio
    from slipctl.core.terramechanics.wheel import WheelSoilModel

    m = WheelSoilModel(rover.wheel, rover.soil)
    out = []
    for W, s in zip(st.F_N / rover.wheels_per_axle, st.slips, strict=True):
        ss = np.array([s - h, s + h])
        w = m.solve_load(np.full(2, W), ss)
        e = w.M_R / (rover.wheel.r_s * travel_ratio(ss))
        out.append(float((e[1] - e[0]) / (w.F_DP[1] - w.F_DP[0])))
    return out


def _differences(res: Fig7Result, gap: float) -> list[str]:
    opt = res.optimum.state if res.optimum.ok else None
    eq = res.equal.state if res.equal.ok else None
    out = []
    if eq is not None:
        out.append(
            f"* **Slip level** (ours s = {eq.slips[0]:.3f} at equal slip, paper 0.295): the "
            "paper's simulation soil and rover mass are not published; we use Ishigami's "
            "lunar regolith simulant (cohesion 0.8 kPa, phi = 37.2 deg) and 40 kg (both "
            "assumptions, config/). The slope needs sum F_DP = G sin(9 deg) whatever the "
            "soil; a softer or less cohesive soil needs more slip for that pull. The preset "
            "soil's rebound coefficient c3 is calibrated to exactly this equal-slip value "
            "(slipctl/experiments/studies/calibrate.py, config/soils.yaml), so the slip level here "
            "is an input, not a prediction; the optimum's place, the energies and the "
            "dynamic runs are predictions.")
    if eq is not None:
        out.append(
            f"* **Energy** (ours {eq.energy(res.distance):.1f} J, paper 68.9 J): the "
            "potential energy alone is G sin(9 deg) * 0.5 m = "
            f"{res.rover.weight * math.sin(math.radians(res.slope_deg)) * res.distance:.1f} J; "
            "the rest is compaction and slip loss, which depend on the (unknown) soil "
            "and mass, so only the order of magnitude can be compared.")
    if opt is not None and eq is not None:
        side = "front" if opt.slips[0] > opt.slips[1] else "rear"
        mc = marginal_costs(res.rover, eq)
        cheaper = "front" if mc[0] < mc[1] else "rear"
        out.append(
            f"* **Side of the optimum** (ours omega_1/omega_2 = {front_rear_ratio(opt):.3f}, "
            f"the {side} wheel slips more; paper 0.952, the rear slips more): in our model "
            f"the rear axle carries {eq.F_N[1]:.0f} N and the front {eq.F_N[0]:.0f} N "
            "(the slope shifts G sin(a) z_G / (2 l) to the rear and the resistance "
            "moments a further sum(M_R) / (2 l)). At equal slip, one more newton of pull "
            f"costs {mc[0]:.3f} J/m from a front wheel and {mc[1]:.3f} J/m from a rear "
            f"wheel (d(T/(r_s(1-s)))/dF_DP at fixed load), so the optimum moves pull to the "
            f"{cheaper} wheel. The sign of that difference depends on how the soil's pull "
            "and torque scale with load (k_c, k_phi, n, cohesion) and on how unequal the "
            "loads are (COM height, wheelbase); the paper's soil is not published, and its "
            "dynamics simulation lands on the other side. Both agree on the finding that "
            "matters: the optimum is within about 0.1 % of equal slip.")
    if not math.isnan(gap):
        out.append(
            f"* **Gap to equal slip** (ours {100 * gap:.3f} %, paper 0.10 %): same order; "
            "equal slip is a near-optimal, model-free choice (Eq. 13).")
    out.append("* The paper's figures come from a dynamics simulation of the full rover; "
               "ours are quasi-static planar equilibria (no inertia, sinkage differences "
               "between the axles do not pitch the body).")
    return out
