"""Table 3 of the paper (``experiment table3``): M1, M2, M3 and the Eq. 12 law on the
bumped unsymmetrical and the random rough terrain, measured from the bags: the runs,
the table, the findings and the report (with the Fig. 11-12 plots of :mod:`fig12`).
"""

from __future__ import annotations

import math
import os
import platform
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from slipctl.core.control.modes import METHODS as CONTROL_METHODS
from slipctl.experiments.engine.cluster import EngineOptions, run_specs
from slipctl.experiments.engine.outputs import Outputs
from slipctl.experiments.engine.progress import Progress
from slipctl.experiments.engine.result import RunResult
from slipctl.experiments.engine.spec import RunSpec
from slipctl.experiments.engine.table import ResultTable
from slipctl.experiments.studies.fig12 import fig12_plots

TERRAINS = {"bumped": "bumped_unsymmetrical", "random": "random_rough"}
#: Table 3's rows: every law of the controller graph.
METHODS = CONTROL_METHODS
#: The paper's Table 3: (effective work [J], time [s]) for x0 from 1.5 m to 4 m.
PAPER = {
    "bumped_unsymmetrical": {"M1": (387.5, 13.26), "M2": (384.6, 13.06), "M3": (385.8, 9.52)},
    "random_rough": {"M1": (434.1, 15.91), "M2": (401.3, 15.14), "M3": (433.3, 13.18)},
}


def table3_specs(seeds: Sequence[int | None], bag_dir: Path, v_d: float = 0.2,
                 methods: Sequence[str] = METHODS,
                 terrains: Sequence[str] = tuple(TERRAINS.values()),
                 rover: str | None = None) -> list[RunSpec]:
    """One run per terrain, method and (random terrain) seed; bags under ``bag_dir``.

    ``rover``: a rover file or shipped rover name (None: El-Dorado II, the paper's)."""
    specs = []
    for terrain in terrains:
        for seed in (seeds if terrain == "random_rough" else [None]):
            for m in methods:
                s = RunSpec(terrain=terrain, method=m, seed=seed, v_d=v_d, rover=rover)
                specs.append(s.placed(bag=str(bag_dir / f"{s.label}.mcap")))
    return specs


@dataclass(frozen=True)
class Cell:
    """Mean and spread (sample std, 0 for one run) of one metric over seeds."""

    mean: float
    std: float
    n: int

    def fmt(self, digits: int = 1) -> str:
        """``mean`` or ``mean ± std (n)``."""
        if not math.isfinite(self.mean):
            return "n/a"
        if self.n <= 1:
            return f"{self.mean:.{digits}f}"
        return f"{self.mean:.{digits}f} ± {self.std:.{digits}f} (n={self.n})"


def _cell(values: list[float | None]) -> Cell:
    v = [x for x in values if x is not None and math.isfinite(x)]
    if not v:
        return Cell(float("nan"), float("nan"), 0)
    return Cell(float(np.mean(v)), float(np.std(v, ddof=1)) if len(v) > 1 else 0.0, len(v))


Table = dict[str, dict[str, dict[str, Cell]]]
#: The metrics Table 3 tabulates (RunMetrics field names).
TABLE_METRICS = ("effective_work", "time", "mean_speed", "slip_spread", "slip_mae",
                 "command_step_rms", "effort_step_rms")


def aggregate(runs: Sequence[RunResult]) -> Table:
    """terrain -> method -> metric -> Cell, over the runs that finished ("ok")."""
    out: Table = {}
    for terrain in {r.spec.terrain for r in runs}:
        out[terrain] = {}
        for m in METHODS:
            mine = [r for r in runs if r.spec.terrain == terrain and r.spec.method == m]
            if not mine:
                continue
            ok = [r.metrics for r in mine if r.ok]
            out[terrain][m] = {name: _cell([getattr(x, name) for x in ok])
                               for name in TABLE_METRICS}
    return out


@dataclass(frozen=True)
class Finding:
    """One of the paper's qualitative statements checked against our runs."""

    statement: str
    holds: bool
    numbers: str

    def line(self) -> str:
        """``holds: statement (numbers)``."""
        return (f"{'holds' if self.holds else 'DOES NOT HOLD'}: {self.statement} "
                f"({self.numbers})")


def findings(agg: Table, v_d: float) -> list[Finding]:
    """The paper's qualitative checks, one :class:`Finding` each."""
    out = []
    for terrain, rows in sorted(agg.items()):
        if "M1" not in rows:
            continue
        m1 = rows["M1"]
        if "M3" in rows:
            r = rows["M3"]["time"].mean / m1["time"].mean
            out.append(Finding(f"{terrain}: M3 time <= 0.85 x M1 time", r <= 0.85,
                               f"M3/M1 time = {r:.3f}"))
            dev = rows["M3"]["mean_speed"].mean / v_d - 1.0
            out.append(Finding(f"{terrain}: M3 mean speed within 5 % of v_d",
                               abs(dev) <= 0.05,
                               f"{rows['M3']['mean_speed'].mean:.4f} m/s vs {v_d:g} m/s "
                               f"({100 * dev:+.1f} %)"))
        if "M2" in rows:
            r = rows["M2"]["effective_work"].mean / m1["effective_work"].mean
            out.append(Finding(f"{terrain}: M2 energy not above M1 energy", r <= 1.0,
                               f"M2/M1 work = {r:.3f}"))
        for m in ("M2", "M3"):
            if m in rows:
                a, b = rows[m]["slip_spread"].mean, m1["slip_spread"].mean
                out.append(Finding(f"{terrain}: {m} slip spread below M1's", a < b,
                                   f"{a:.4f} vs {b:.4f}"))
        if "SLIP_FF" in rows and "M2" in rows:
            a, b = rows["SLIP_FF"]["slip_spread"].mean, rows["M2"]["slip_spread"].mean
            out.append(Finding(
                f"{terrain}: the Eq. 12 law is less robust than equal slip (it spreads the "
                "slips more than M2)", a > b,
                f"slip spread {a:.4f} vs M2 {b:.4f}; work "
                f"{rows['SLIP_FF']['effective_work'].mean:.1f} J vs M2 "
                f"{rows['M2']['effective_work'].mean:.1f} J"))
    return out


def format_table(agg: Table) -> str:
    """Markdown Table 3, ours beside the paper's, with M2/M1 and M3/M1 ratios."""
    lines = ["| terrain | method | effective work [J] | paper [J] | time [s] | paper [s] | "
             "mean speed [m/s] | slip spread [-] | slip MAE est. vs true [-] | "
             "chatter: command [rad/s] | chatter: effort [N m] |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for terrain in sorted(agg):
        rows = agg[terrain]
        for m in METHODS:
            if m not in rows:
                continue
            c = rows[m]
            pw, pt = PAPER.get(terrain, {}).get(m, (float("nan"), float("nan")))
            lines.append(
                f"| {terrain} | {m} | {c['effective_work'].fmt(1)} | "
                f"{pw if math.isfinite(pw) else '-'} | {c['time'].fmt(2)} | "
                f"{pt if math.isfinite(pt) else '-'} | {c['mean_speed'].fmt(4)} | "
                f"{c['slip_spread'].fmt(4)} | {c['slip_mae'].fmt(4)} | "
                f"{c['command_step_rms'].fmt(4)} | {c['effort_step_rms'].fmt(4)} |")
    lines += ["", "| terrain | ratio | ours: work | paper: work | ours: time | paper: time |",
              "|---|---|---|---|---|---|"]
    for terrain in sorted(agg):
        rows = agg[terrain]
        if "M1" not in rows:
            continue
        for m in ("M2", "M3", "SLIP_FF"):
            if m not in rows:
                continue
            w = rows[m]["effective_work"].mean / rows["M1"]["effective_work"].mean
            t = rows[m]["time"].mean / rows["M1"]["time"].mean
            pm, p1 = PAPER.get(terrain, {}).get(m), PAPER.get(terrain, {}).get("M1")
            paper_w = f"{pm[0] / p1[0]:.3f}" if pm and p1 else "-"
            paper_t = f"{pm[1] / p1[1]:.3f}" if pm and p1 else "-"
            lines.append(f"| {terrain} | {m}/M1 | {w:.3f} | {paper_w} | {t:.3f} | "
                         f"{paper_t} |")
    return "\n".join(lines)


@dataclass
class Table3Report:
    """Table 3's runs and what they say."""

    runs: list[RunResult]
    wall_time: float                 # [s] of the whole batch
    v_d: float                       # [m/s]
    seeds: list[int | None]
    jobs: int
    findings: list[Finding]
    table_markdown: str
    plots: dict[str, Path] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """Plain data for ``--json``."""
        return {"runs": [r.to_row() for r in self.runs], "wall_time": self.wall_time,
                "v_d": self.v_d, "seeds": self.seeds,
                "findings": [{"statement": f.statement, "holds": f.holds,
                              "numbers": f.numbers} for f in self.findings],
                "plots": {k: str(v) for k, v in self.plots.items()}}


def table3(*, seeds: Sequence[int | None], methods: Sequence[str], terrains: Sequence[str],
           v_d: float, bag_dir: Path, outputs: Outputs, engine: EngineOptions,
           progress: Progress | None = None, plots: bool = True,
           sections: bool = True, rover: str | None = None) -> Table3Report:
    """Run Table 3, write its report (and plots) to ``outputs``; returns the report.

    ``sections`` False (Fig. 11-12 alone): the plots only, no report or benchmark
    sections.  ``rover``: see :func:`table3_specs` (the track map of Fig. 11 is
    El-Dorado II's alone)."""
    specs = table3_specs(seeds, bag_dir, v_d=v_d, methods=methods, terrains=terrains,
                         rover=rover)
    t0 = time.monotonic()
    runs = run_specs(specs, options=engine, table=ResultTable(outputs.folder),
                     progress=progress)
    agg = aggregate(runs)
    rep = Table3Report(runs=runs, wall_time=time.monotonic() - t0, v_d=v_d,
                       seeds=list(seeds), jobs=engine.jobs, findings=findings(agg, v_d),
                       table_markdown=format_table(agg))
    if plots:
        rep.plots = fig12_plots(runs, outputs.folder)
    if not sections:
        outputs.plots(tuple(rep.plots.values()))
        return rep
    outputs.report("table3", "table3", table3_markdown(rep), tuple(rep.plots.values()))
    outputs.benchmark(f"experiments-{len(rep.seeds)}seed", experiments_benchmark(rep))
    return rep


def experiments_benchmark(rep: Table3Report) -> str:
    """The generated "experiments-Nseed" section of docs/BENCHMARKS.md (Table 3 timing)."""
    runs = rep.runs
    sim = sum(r.sim_time for r in runs)
    rtfs = [r.real_time_factor for r in runs if r.wall_time > 0]
    n = len(rep.seeds)
    return "\n".join([
        f"## Table 3 through the full ROS graph, {n} random-terrain seed{'s' * (n > 1)}",
        "",
        f"`slipctl experiment table3 --jobs {rep.jobs} --write-docs` with seeds "
        f"{rep.seeds}: {len(runs)} "
        f"runs, {sim:.0f} s simulated in {rep.wall_time:.0f} s of wall time on "
        f"{platform.machine()} with {os.cpu_count()} cores (goal: under 180 s for one seed).",
        f"Real-time factor through the full graph (sim bridge at 1 kHz physics / 100 Hz "
        f"control in lockstep, four controller nodes, path follower, recorder; one process "
        f"and one EventsExecutor per run, {rep.jobs} runs at a time on the dask engine): "
        f"{min(rtfs):.1f}x to {max(rtfs):.1f}x per run, {sim / rep.wall_time:.1f}x for "
        "the batch." if rtfs else "No run finished.",
    ])


def table3_markdown(rep: Table3Report) -> str:
    """The generated "table3" section of docs/results.md."""
    runs = rep.runs
    sim = sum(r.sim_time for r in runs)
    lines = [
        "## Table 3: energy and time, M1 / M2 / M3 / Eq. 12",
        "",
        f"Generated by `slipctl experiment table3 --write-docs` ({len(runs)} runs through "
        "the full ROS "
        f"graph: sim bridge in lockstep, controller nodes, path follower, recorder; "
        f"v_d = {rep.v_d:g} m/s; random-terrain seeds {rep.seeds}; metrics from the "
        f"bags alone, x0 from 1.5 m to 4 m). {sim:.0f} s simulated in "
        f"{rep.wall_time:.0f} s of wall time.",
        "",
        rep.table_markdown,
        "",
        "Chatter: the RMS of the wheel command's change from one control period to the "
        "next, and of the wheel effort's between joint-state samples, for the wheel where "
        "it is largest, over the window (`bag summary` reports it per wheel; "
        "[controller-core.md](controller-core.md#loop-analysis) explains the limit cycle "
        "it exposed).",
        "",
        "What the paper concludes, and what our runs say:",
        "",
    ]
    for f in rep.findings:
        lines.append(f"- {'holds' if f.holds else '**does not hold**'}: {f.statement} "
                     f"({f.numbers})")
    for terrain, rows in sorted(aggregate(runs).items()):
        if "M1" in rows and "M3" in rows:
            s_m1 = 1.0 - rows["M1"]["mean_speed"].mean / rep.v_d
            lines.append(
                f"- {terrain}: M1 loses {100 * s_m1:.1f} % of v_d to slip, so holding v_d "
                f"can shorten the traverse to {1.0 - s_m1:.3f} x M1's time at best (M3 "
                f"reaches {rows['M3']['time'].mean / rows['M1']['time'].mean:.3f}); the "
                "paper's M3/M1 time (0.72 bumped, 0.83 random) means its M1 lost 17-28 % of "
                "its speed to slip, a much softer soil or rougher terrain than ours "
                "(the severity study below places the paper's points).")
    lines += [
        "",
        "Why the numbers differ from the paper's: the rover mass (40 kg) and terrain "
        "layouts are assumptions and the soil is Ishigami's simulant with its rebound "
        "coefficient calibrated to Fig. 7 (config/), so absolute energies are not "
        "comparable; the ratios and the signs of the differences are what the "
        "reproduction tests. The Eq. 12 law (SLIP_FF) feeds the estimated slips back "
        "into the wheel speeds: the paper calls it not robust because the slips change "
        "periodically on rough terrain; compare its time and slip spread with M2's.",
    ]
    if rep.plots:
        lines += ["", *[f"![{k}]({v.name})" for k, v in rep.plots.items()]]
    failed = [r for r in runs if not r.ok]
    if failed:
        lines += ["", "Runs that did not finish: " + "; ".join(
            f"{r.spec.label} ({r.status} {r.error or ''})".rstrip() for r in failed)]
    return "\n".join(lines)
