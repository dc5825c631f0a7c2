"""Fig. 7 of the paper, dynamic version (``experiment fig7``): fixed front/rear wheel-speed
ratios up the 9 degree slope through the ROS graph, beside the quasi-static model."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from slipctl.experiments.engine.cluster import EngineOptions, run_specs
from slipctl.experiments.engine.outputs import Outputs
from slipctl.experiments.engine.progress import Progress
from slipctl.experiments.engine.result import RunResult
from slipctl.experiments.engine.spec import RunSpec
from slipctl.experiments.engine.table import ResultTable

#: The paper's angular-velocity ratios omega_w1/omega_w2 (and their inverses).
PAPER_RATIOS = (1.0, 1.05, 1.1, 1.2, 1.4, 1.7, 2.0)
#: Fig. 7 runs: 9 degree slope (full grade from x = 1.0 m), energy over 0.5 m.
FIG7_TERRAIN, FIG7_X = "slope_9", (1.3, 1.8)


def fig7_ratios() -> list[float]:
    """1, the paper's ratios above 1 and their inverses, ascending."""
    return sorted({*PAPER_RATIOS, *(1.0 / r for r in PAPER_RATIOS)})


def fig7_specs(bag_dir: Path, ratios: Sequence[float] | None = None,
               omega_base: float = 1.4) -> list[RunSpec]:
    """Fixed-ratio runs up the 9 degree slope (method RATIO)."""
    out = []
    for r in ratios or fig7_ratios():
        s = RunSpec(terrain=FIG7_TERRAIN, method="RATIO", ratio=r, omega_base=omega_base,
                    x_from=FIG7_X[0], x_to=FIG7_X[1], x_end=FIG7_X[1] + 0.05, t_limit=60.0)
        out.append(s.placed(bag=str(bag_dir / f"{s.label}.mcap")))
    return out


def quasistatic_fig7(ratios: Sequence[float], slope_deg: float = 9.0,
                     distance: float = 0.5) -> list[dict[str, float]]:
    """The quasi-static prediction at the same ratios (the model of Eq. 7-13)."""
    from slipctl.core.quasistatic.from_rover import default_planar
    from slipctl.core.quasistatic.model import QuasiStaticModel
    from slipctl.core.quasistatic.optimal import ratio_sweep
    from slipctl.core.quasistatic.planar import PlanarPose

    model = QuasiStaticModel(default_planar().planar)
    pose = PlanarPose.uniform_slope(math.radians(slope_deg), 2)
    out = []
    for p in ratio_sweep(model, pose, ratios):
        st = p.result.state
        if p.result.ok and st is not None:
            out.append({"ratio": p.ratio, "s1": float(st.slips[0]), "s2": float(st.slips[1]),
                        "energy": float(st.energy_per_metre * distance)})
        else:
            out.append({"ratio": p.ratio, "s1": math.nan, "s2": math.nan, "energy": math.nan})
    return out


def front_rear_slips(run: RunResult) -> tuple[float, float]:
    """Mean slip of the front pair (wheels 1, 4) and the rear pair (2, 3) [-]."""
    vals = run.metrics.slip_mean_per_wheel or (math.nan,) * 4
    return 0.5 * (vals[0] + vals[3]), 0.5 * (vals[1] + vals[2])


def plot_fig7(runs: list[RunResult], qs: list[dict[str, float]], out: Path) -> None:
    """Energy over 0.5 m and front/rear slips against the ratio: dynamic vs quasi-static."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in runs if r.ok and r.metrics.effective_work is not None]
    ratios = np.array([r.spec.ratio for r in ok])
    order = np.argsort(ratios)
    fig, (ax_e, ax_s) = plt.subplots(1, 2, figsize=(11, 4.2))
    if ok:
        e = np.array([r.metrics.effective_work for r in ok])[order]
        sl = np.array([front_rear_slips(r) for r in ok])[order]
        ax_e.plot(ratios[order], e, "o-", label="dynamic (sim, from bags)")
        ax_s.plot(ratios[order], sl[:, 0], "o-", label="front s1 (dynamic)")
        ax_s.plot(ratios[order], sl[:, 1], "s-", label="rear s2 (dynamic)")
    qr = np.array([q["ratio"] for q in qs])
    ax_e.plot(qr, [q["energy"] for q in qs], "--", color="0.4", label="quasi-static")
    ax_s.plot(qr, [q["s1"] for q in qs], "--", color="C0", alpha=0.6, label="s1 quasi-static")
    ax_s.plot(qr, [q["s2"] for q in qs], ":", color="C1", alpha=0.8, label="s2 quasi-static")
    ax_e.axhline(68.94, color="C3", lw=0.8, ls="-.", label="paper equal slip 68.94 J")
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    for ax in (ax_e, ax_s):
        ax.set_xscale("log")
        ax.set_xticks([0.5, 0.6, 0.7, 0.8, 1.0, 1.2, 1.4, 1.7, 2.0])
        ax.xaxis.set_major_formatter(ScalarFormatter())
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("omega_1 / omega_2 (front / rear) [-]")
        ax.grid(True, alpha=0.3, which="both")
        ax.legend(fontsize=8)
    ax_e.set_ylabel("effective energy for 0.5 m [J]")
    ax_s.set_ylabel("slip ratio [-]")
    fig.suptitle("Fig. 7 (dynamic): El-Dorado II on a 9 deg slope")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


@dataclass(frozen=True)
class Fig7Point:
    """One ratio: the dynamic run and the quasi-static prediction at the same ratio."""

    run: RunResult
    s1: float                        # front pair's mean slip [-]
    s2: float                        # rear pair's [-]
    quasistatic: dict[str, float]    # ratio, s1, s2, energy [J]

    @property
    def ratio(self) -> float:
        """omega_front / omega_rear [-]."""
        return self.run.spec.ratio

    @property
    def energy(self) -> float | None:
        """Effective work over the 0.5 m window [J]."""
        return self.run.metrics.effective_work


@dataclass
class Fig7Report:
    """Fig. 7 (dynamic): the points, the optimum, the equal-speed point."""

    points: list[Fig7Point]
    wall_time: float
    plot: Path | None = None

    @property
    def optimum(self) -> Fig7Point | None:
        """The finished point of lowest energy."""
        ok = [p for p in self.points if p.run.ok and p.energy is not None]
        return min(ok, key=lambda p: p.energy or math.inf) if ok else None

    @property
    def equal_speed(self) -> Fig7Point | None:
        """The finished point at ratio 1."""
        return next((p for p in self.points if p.run.ok and p.energy is not None
                     and abs(p.ratio - 1.0) < 1e-9), None)

    def to_json(self) -> dict[str, Any]:
        """Plain data for ``--json``."""
        def point(p: Fig7Point | None) -> dict[str, Any] | None:
            return None if p is None else {
                "ratio": p.ratio, "status": p.run.status, "energy": p.energy, "s1": p.s1,
                "s2": p.s2, "quasistatic": p.quasistatic, "bag": p.run.bag}
        return {"points": [point(p) for p in self.points], "optimum": point(self.optimum),
                "equal_speed": point(self.equal_speed), "wall_time": self.wall_time,
                "plot": str(self.plot) if self.plot else None}


def fig7(*, bag_dir: Path, outputs: Outputs, engine: EngineOptions,
         progress: Progress | None = None, ratios: Sequence[float] | None = None,
         plot: bool = True) -> Fig7Report:
    """Run the ratios, write the report and plot to ``outputs``; returns the report."""
    specs = fig7_specs(bag_dir, ratios)
    t0 = time.monotonic()
    runs = run_specs(specs, options=engine, table=ResultTable(outputs.folder),
                     progress=progress)
    qs = quasistatic_fig7([s.ratio for s in specs])
    points = []
    for r, q in zip(runs, qs, strict=True):
        s1, s2 = front_rear_slips(r) if r.ok else (math.nan, math.nan)
        points.append(Fig7Point(run=r, s1=s1, s2=s2, quasistatic=q))
    rep = Fig7Report(points=points, wall_time=time.monotonic() - t0)
    if plot:
        rep.plot = outputs.path("fig7_dynamic.png")
        plot_fig7(runs, qs, rep.plot)
    outputs.report("fig7", "fig7-dynamic", fig7_markdown(rep),
                   (rep.plot,) if rep.plot else ())
    return rep


def _cell(v: float | None, d: int = 3) -> str:
    return "n/a" if v is None or not math.isfinite(v) else f"{v:.{d}f}"


def fig7_markdown(rep: Fig7Report) -> str:
    """The generated "fig7-dynamic" section of docs/results.md."""
    lines = [
        "## Fig. 7, dynamic version",
        "",
        "Generated by `slipctl experiment fig7 --write-docs`: the simulated El-Dorado II "
        "climbs the 9 deg "
        "slope with the front pair (wheels 1, 4) at omega_1 and the rear pair at omega_2 "
        "(the slower pair at 1.4 rad/s, so the faster stays below omega_max = 3 rad/s at "
        "ratio 2), through the ROS graph (sim bridge in lockstep, a "
        "fixed-ratio commander, recorder); energy = effective work over 0.5 m of body "
        f"travel (x from 1.3 to 1.8 m) from the bags; {rep.wall_time:.0f} s of wall time.",
        "",
        "| omega_1/omega_2 | s1 front | s2 rear | energy [J] | quasi-static s1 | s2 | "
        "energy [J] |",
        "|---|---|---|---|---|---|---|",
    ]
    for p in rep.points:
        q = p.quasistatic
        lines.append(f"| {p.ratio:.4f} | {_cell(p.s1)} | {_cell(p.s2)} | {_cell(p.energy, 2)} | "
                     f"{_cell(q['s1'])} | {_cell(q['s2'])} | {_cell(q['energy'], 2)} |")
    best, eq = rep.optimum, rep.equal_speed
    if best and eq and best.energy is not None and eq.energy is not None:
        gap = 100.0 * (eq.energy - best.energy) / eq.energy
        lines += ["", f"Lowest energy at ratio {best.ratio:.3f} ({best.energy:.2f} J, "
                      f"s1 = {_cell(best.s1)}, s2 = {_cell(best.s2)}), {gap:.2f} % below ratio 1 "
                      f"({eq.energy:.2f} J, s1 = {_cell(eq.s1)}, s2 = {_cell(eq.s2)}). "
                      "Paper (simulation): optimum 68.87 J at ratio 0.952 (s = 0.273 / 0.307), "
                      "equal slip 68.94 J (s = 0.295), energy rising on both sides."]
    if rep.plot:
        lines += ["", f"![Fig. 7 dynamic]({rep.plot.name})"]
    return "\n".join(lines)
