"""The severity study: where the paper's Table 3 lives on our terrains.

Holding v_d, M3 traverses in about ``1 - s`` of M1's time, where ``s`` is M1's mean
slip: M1 turns its wheels at v_d / r_s and so moves at v_d (1 - s).  The paper's
M3/M1 times (0.72 bumped, 0.83 random) therefore place its terrains at slips of
0.28 and 0.17.  :func:`severity_study` runs ``config/sweeps/severity.yaml``
(terrain families of rising severity and grades, M1/M2/M3, seeds) and
:func:`analyse` pairs each M2 and M3 run with the M1 run of the same terrain and
seed: the ratios against M1's mean true slip, the runs at a wheel limit, and the
plain statements of the report.
"""

from __future__ import annotations

import itertools
import math
import time
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from sim_bridge.terrain_family import parse_terrain
from slipctl.experiments.engine.cluster import EngineOptions
from slipctl.experiments.engine.graph_params import graph_parameters
from slipctl.experiments.engine.outputs import Outputs
from slipctl.experiments.engine.progress import Progress
from slipctl.experiments.engine.result import RunResult
from slipctl.experiments.engine.spec import RunSpec
from slipctl.experiments.engine.sweep import Sweep, run_sweep
from slipctl.experiments.engine.table import ResultTable
from slipctl.experiments.studies.table3 import PAPER

#: A run counts as "at a wheel limit" above this share of its window's periods.
LIMIT_SHARE = 0.05
#: M3 "holds v_d" while its mean speed is within this share of v_d.
HOLD = 0.05


@dataclass(frozen=True)
class Condition:
    """One terrain and seed, its M1 slip and the M2, M3 ratios to M1 (None: missing)."""

    family: str                      # bumped, random, flat + grade ...
    terrain: str
    seed: int | None
    severity: dict[str, float]       # the terrain's family parameters
    slip: float                      # M1's mean true wheel slip over the window [-]
    time_m3: float | None            # M3 / M1 traverse time [-]
    work_m2: float | None            # M2 / M1 effective work [-]
    work_m3: float | None            # M3 / M1 effective work [-]
    speed_m3: float | None           # M3 mean speed / v_d [-]
    at_limit: tuple[str, ...]        # "M3 omega_max", "M1 t_max", "M2 stuck" ...


def family_of(terrain: str) -> str:
    """The family a terrain belongs to: its preset, ``+ grade`` when it is graded
    while the preset is not flat."""
    req = parse_terrain(terrain)
    params = dict(req.params)
    if req.preset != "flat" and params.get("grade_deg"):
        return f"{req.preset} + grade"
    return req.preset


def _limits(method: str, r: RunResult) -> list[str]:
    out = []
    if r.status != "ok":
        out.append(f"{method} {r.status}")
    m = r.metrics
    if (m.omega_limit_fraction or 0.0) > LIMIT_SHARE:
        out.append(f"{method} omega_max")
    if (m.torque_limit_fraction or 0.0) > LIMIT_SHARE:
        out.append(f"{method} t_max")
    return out


def _ratio(a: float | None, b: float | None) -> float | None:
    return a / b if a is not None and b else None


def _groups(runs: Sequence[RunResult]) -> list[dict[str, RunResult]]:
    """The runs by terrain and seed (every field but the method), method -> run."""
    groups: dict[str, dict[str, RunResult]] = defaultdict(dict)
    for r in runs:
        base = replace(r.spec, method="M1", bag=None, domain_id=0).key
        groups[base][r.spec.method] = r
    return list(groups.values())


def unfinished_m1(runs: Sequence[RunResult]) -> list[RunResult]:
    """M1 runs that did not reach the end: no time to compare with, left out of the study."""
    return [r for r in runs if r.spec.method == "M1" and not r.ok]


def conditions(runs: Sequence[RunResult]) -> list[Condition]:
    """Every terrain and seed whose M1 run finished, with the M2/M3 ratios to it."""
    out = []
    for by in _groups(runs):
        m1 = by.get("M1")
        if m1 is None or not m1.ok or m1.metrics.true_slip_mean is None:
            continue
        m2, m3 = by.get("M2"), by.get("M3")
        a = m1.metrics
        limits = [x for meth, r in by.items() for x in _limits(meth, r)]
        out.append(Condition(
            family=family_of(m1.spec.terrain), terrain=m1.spec.terrain, seed=m1.spec.seed,
            severity=dict(parse_terrain(m1.spec.terrain).params),
            slip=float(a.true_slip_mean or 0.0),
            time_m3=_ratio(m3.metrics.time, a.time) if m3 else None,
            work_m2=_ratio(m2.metrics.effective_work, a.effective_work) if m2 else None,
            work_m3=_ratio(m3.metrics.effective_work, a.effective_work) if m3 else None,
            speed_m3=(m3.metrics.mean_speed / m3.spec.v_d
                      if m3 and m3.metrics.mean_speed is not None else None),
            at_limit=tuple(sorted(limits))))
    return sorted(out, key=lambda c: (c.family, c.slip))


def paper_points() -> dict[str, dict[str, float]]:
    """The paper's Table 3 ratios at the slip their time ratio implies (s = 1 - t3/t1)."""
    out = {}
    for terrain, rows in PAPER.items():
        (w1, t1), (w2, _), (w3, t3) = rows["M1"], rows["M2"], rows["M3"]
        out[terrain] = {"slip": 1.0 - t3 / t1, "time_m3": t3 / t1, "work_m2": w2 / w1,
                        "work_m3": w3 / w1}
    return out


@dataclass(frozen=True)
class Level:
    """One severity of a family: the means over its seeds."""

    family: str
    severity: dict[str, float]
    n: int
    slip: float
    time_m3: float
    work_m2: float
    work_m3: float
    speed_m3: float
    at_limit: tuple[str, ...]

    @property
    def label(self) -> str:
        """``h_scale 2, grade_deg 4`` (or ``preset``)."""
        return ", ".join(f"{k} {v:g}" for k, v in sorted(self.severity.items())) or "preset"


def _mean(values: list[float | None]) -> float:
    v = [x for x in values if x is not None]
    return float(np.mean(v)) if v else math.nan


def levels(conds: Sequence[Condition]) -> list[Level]:
    """The conditions averaged over seeds, per family and severity, by rising slip."""
    groups: dict[tuple[str, str], list[Condition]] = defaultdict(list)
    for c in conds:
        groups[(c.family, c.terrain)].append(c)
    out = [Level(family=cs[0].family, severity=cs[0].severity, n=len(cs),
                 slip=_mean([c.slip for c in cs]), time_m3=_mean([c.time_m3 for c in cs]),
                 work_m2=_mean([c.work_m2 for c in cs]), work_m3=_mean([c.work_m3 for c in cs]),
                 speed_m3=_mean([c.speed_m3 for c in cs]),
                 at_limit=tuple(sorted({x for c in cs for x in c.at_limit})))
           for cs in groups.values()]
    return sorted(out, key=lambda lv: (lv.family, lv.slip))


def crossing(lvls: Sequence[Level], target: float) -> tuple[float, Level, Level] | None:
    """Where a family's M3/M1 time (falling with slip) first reaches ``target``:
    (the M1 slip there, linearly interpolated, and the two levels around it)."""
    for a, b in itertools.pairwise(lvls):
        if math.isnan(a.time_m3) or math.isnan(b.time_m3):
            continue
        if a.time_m3 >= target >= b.time_m3 and a.time_m3 != b.time_m3:
            f = (a.time_m3 - target) / (a.time_m3 - b.time_m3)
            return a.slip + f * (b.slip - a.slip), a, b
    return None


@dataclass
class SeverityReport:
    """The study's runs, conditions, levels, statements and plots."""

    runs: list[RunResult]
    conditions: list[Condition]
    levels: list[Level]
    statements: list[str]
    slip_limit: float                # the slip above which M3 cannot hold v_d [-]
    wall_time: float
    markdown: str = ""
    plots: list[Path] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        """Plain data for ``--json``."""
        return {"runs": len(self.runs), "wall_time": self.wall_time,
                "slip_limit": self.slip_limit, "statements": self.statements,
                "levels": [{**lv.__dict__, "label": lv.label} for lv in self.levels],
                "plots": [str(p) for p in self.plots]}


def severity_study(*, sweep: Sweep, out: Path, docs: Path | None, engine: EngineOptions,
                   resume: bool = False, fresh: bool = False, run: bool = True,
                   progress: Progress | None = None) -> SeverityReport:
    """Run (or, with ``run`` False, read back) the study; write its report and plots."""
    from slipctl.experiments.studies.severity_report import plot_severity, severity_markdown

    t0 = time.monotonic()
    if run:
        runs = run_sweep(sweep, out=out, engine=engine, resume=resume, fresh=fresh,
                         progress=progress)
    else:
        keys = {s.key for s in sweep.runs}
        runs = [r for r in ResultTable(out).results() if r.spec.key in keys]
    rep = analyse(runs, wall_time=time.monotonic() - t0)
    outputs = Outputs(out, docs)
    plot = outputs.path("severity.png")
    plot_severity(rep, plot)
    rep.plots = [plot]
    rep.markdown = severity_markdown(rep, sweep)
    outputs.report("severity", "severity", rep.markdown, tuple(rep.plots))
    return rep


def analyse(runs: Sequence[RunResult], wall_time: float = 0.0) -> SeverityReport:
    """Conditions, levels and the plain statements of the study's runs."""
    from slipctl.core.rover.preset import load_rover
    from slipctl.core.terramechanics.slip import slip_ratio
    from slipctl.experiments.studies.severity_report import statements

    rover = load_rover()
    probe = runs[0].spec if runs else RunSpec(terrain="flat", method="M3")
    v_d = probe.v_d
    pid = graph_parameters(replace(probe, method="M3"))["velocity_compensator"]
    gains = (float(pid["kp"]), float(pid.get("ki", 0.0)))
    # the slip at which M3 needs omega_max to hold v_d (Eq. 3)
    slip_limit = float(slip_ratio(v_d, rover.omega_max, rover.wheel.r_s))
    conds = conditions(runs)
    lvls = levels(conds)
    return SeverityReport(runs=list(runs), conditions=conds, levels=lvls,
                          statements=statements(lvls, slip_limit, v_d, rover.omega_max,
                                                gains, unfinished_m1(runs)),
                          slip_limit=slip_limit, wall_time=wall_time)
