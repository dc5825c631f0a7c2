"""Table 3 (and the runs behind Fig. 11-12): M1, M2, M3 and the Eq. 12 law on the
bumped unsymmetrical and the random rough terrain, measured from the bags.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from slipctl.experiments.engine.result import RunResult
from slipctl.experiments.engine.spec import RunSpec

TERRAINS = {"bumped": "bumped_unsymmetrical", "random": "random_rough"}
METHODS = ("M1", "M2", "M3", "SLIP_FF")
#: The paper's Table 3: (effective work [J], time [s]) for x0 from 1.5 m to 4 m.
PAPER = {
    "bumped_unsymmetrical": {"M1": (387.5, 13.26), "M2": (384.6, 13.06), "M3": (385.8, 9.52)},
    "random_rough": {"M1": (434.1, 15.91), "M2": (401.3, 15.14), "M3": (433.3, 13.18)},
}


def table3_specs(seeds: Sequence[int | None], bag_dir: Path, v_d: float = 0.2,
                 methods: Sequence[str] = METHODS,
                 terrains: Sequence[str] = tuple(TERRAINS.values())) -> list[RunSpec]:
    """One run per terrain, method and (random terrain) seed; bags under ``bag_dir``."""
    specs = []
    for terrain in terrains:
        for seed in (seeds if terrain == "random_rough" else [None]):
            for m in methods:
                s = RunSpec(terrain=terrain, method=m, seed=seed, v_d=v_d)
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
