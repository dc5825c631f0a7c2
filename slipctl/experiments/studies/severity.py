"""The severity study: where the paper's Table 3 lives on our terrains.

Holding v_d, M3 traverses in about ``1 - s`` of M1's time, where ``s`` is M1's mean
slip: M1 turns its wheels at v_d / r_s and so moves at v_d (1 - s).  The paper's
M3/M1 times (0.72 bumped, 0.83 random) therefore place its terrains at slips of
0.28 and 0.17.  :func:`slipctl.experiments.studies.severity_report.severity_study`
runs ``config/sweeps/severity.yaml`` (terrain families of rising severity and grades,
M1/M2/M3, seeds) and
:func:`analyse` pairs each M2 and M3 run with the M1 run of the same terrain and
seed: the ratios against M1's mean true slip, the runs at a wheel limit, and the
plain statements of the report.
"""

from __future__ import annotations

import itertools
import math
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from slipctl.core.terrain.family import parse_terrain
from slipctl.experiments.engine.graph_params import graph_parameters
from slipctl.experiments.engine.result import RunResult
from slipctl.experiments.engine.spec import RunSpec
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


PAPER_NAMES = {"bumped_unsymmetrical": "bumped", "random_rough": "random"}


def _families(lvls: Sequence[Level]) -> dict[str, list[Level]]:
    out: dict[str, list[Level]] = {}
    for lv in lvls:
        out.setdefault(lv.family, []).append(lv)
    return out


def _between(a: Level, b: Level, target: float) -> str:
    """``grade_deg 9.3`` when one parameter varies between the levels, else both labels."""
    keys = {k for k in (*a.severity, *b.severity)
            if a.severity.get(k, 0.0) != b.severity.get(k, 0.0)}
    if len(keys) == 1:
        k = keys.pop()
        f = (a.time_m3 - target) / (a.time_m3 - b.time_m3)
        v = a.severity.get(k, 0.0) + f * (b.severity.get(k, 0.0) - a.severity.get(k, 0.0))
        return f"{k} about {v:.3g}, between {a.label} and {b.label}"
    return f"between {a.label} and {b.label}"


def _where_paper(fams: dict[str, list[Level]]) -> list[str]:
    out = []
    for terrain, p in paper_points().items():
        target = p["time_m3"]
        name = PAPER_NAMES.get(terrain, terrain)
        hits, misses = [], []
        for fam, lvls in fams.items():
            c = crossing(lvls, target)
            if c is not None:
                s, a, b = c
                hits.append(f"{fam} at M1 slip {s:.2f} ({_between(a, b, target)})")
            else:
                best = min((lv for lv in lvls if not math.isnan(lv.time_m3)),
                           key=lambda lv: lv.time_m3, default=None)
                if best is not None:
                    misses.append(f"{fam} (lowest {best.time_m3:.3f}, at {best.label})")
        text = (f"The paper's {name} M3/M1 time {target:.2f} (so M1 slip "
                f"{p['slip']:.2f} if M3 holds v_d) appears on " + "; on ".join(hits)
                if hits else f"The paper's {name} M3/M1 time {target:.2f} appears on none "
                             "of the families")
        if misses:
            text += "; it is not reached on " + ", ".join(misses)
        out.append(text + ".")
    return out


def _closest(lvls: Sequence[Level]) -> list[str]:
    """The level nearest each paper row in (M3/M1 time, M2/M1 energy)."""
    out = []
    usable = [lv for lv in lvls if not (math.isnan(lv.time_m3) or math.isnan(lv.work_m2))]
    for terrain, p in paper_points().items():
        if not usable:
            break
        best = min(usable, key=lambda lv: abs(lv.time_m3 - p["time_m3"])
                   + abs(lv.work_m2 - p["work_m2"]))
        out.append(f"Closest to the paper's {PAPER_NAMES.get(terrain, terrain)} row (M3/M1 "
                   f"time {p['time_m3']:.3f}, M2/M1 energy {p['work_m2']:.3f}): {best.family} "
                   f"{best.label}, {best.time_m3:.3f} and {best.work_m2:.3f} at M1 slip "
                   f"{best.slip:.2f}.")
    return out


def _m2_energy(fams: dict[str, list[Level]]) -> list[str]:
    out = []
    paper = paper_points()["random_rough"]["work_m2"]
    for fam in ("random_rough", "random_rough + grade"):
        lvls = [lv for lv in fams.get(fam, []) if not math.isnan(lv.work_m2)]
        if len(lvls) < 2:
            continue
        first, last = lvls[0], lvls[-1]
        best = min(lvls, key=lambda lv: lv.work_m2)
        grows = last.work_m2 < first.work_m2 - 0.005
        out.append(
            f"M2's energy against M1's on {fam}: {first.work_m2:.3f} at {first.label} "
            f"(M1 slip {first.slip:.2f}) to {last.work_m2:.3f} at {last.label} (slip "
            f"{last.slip:.2f}), lowest {best.work_m2:.3f} at {best.label}: the saving "
            + ("grows with severity" if grows else "does not grow with severity")
            + (f", but stays above the paper's {paper:.3f}" if best.work_m2 > paper + 0.005
               else f", down to the paper's {paper:.3f} and below") + ".")
    return out


def p_law_speed(slip: float, kp: float) -> float:
    """M3's steady speed over v_d [-] with a proportional PID (k_i = 0) at slip ``slip``.

    The compensator commands v_c = v_d + k_p (v_d - v) and the slipping wheels give
    v = v_c (1 - s), so v / v_d = 1 - s / (1 + k_p (1 - s)).
    """
    return 1.0 - slip / (1.0 + kp * (1.0 - slip))


def _m3_holds(fams: dict[str, list[Level]], slip_limit: float, v_d: float,
              omega_max: float, gains: tuple[float, float]) -> list[str]:
    kp, ki = gains
    out = [f"Holding v_d = {v_d:g} m/s at slip s needs omega = v_d / (r_s (1 - s)): with "
           f"omega_max = {omega_max:g} rad/s M3 can hold v_d only up to s = "
           f"{slip_limit:.3f}."]
    if ki == 0.0:
        out.append(f"With the paper's gains (k_p = {kp:g}, k_i = 0) M3 never quite holds "
                   "v_d: the compensator commands v_d + k_p (v_d - v) and the slipping "
                   "wheels give v = (1 - s) times that, so v / v_d = 1 - s / (1 + k_p (1 - s)),"
                   f" {p_law_speed(0.08, kp):.3f} at s = 0.08 and {p_law_speed(0.3, kp):.3f} "
                   "at s = 0.3.")
    for fam, lvls in fams.items():
        lost = next((lv for lv in lvls if not math.isnan(lv.speed_m3)
                     and lv.speed_m3 < 1.0 - HOLD), None)
        held = [lv for lv in lvls if lv is not lost and not math.isnan(lv.speed_m3)
                and lv.speed_m3 >= 1.0 - HOLD and (lost is None or lv.slip < lost.slip)]
        if lost is None:
            finite = [lv for lv in lvls if not math.isnan(lv.speed_m3)]
            if not finite:
                continue
            top = finite[-1]
            out.append(f"On {fam} M3 holds v_d within {100 * HOLD:.0f} % at every severity "
                       f"(up to {top.label}, M1 slip {top.slip:.2f}, M3 at "
                       f"{top.speed_m3:.3f} v_d).")
            continue
        why = [x for x in lost.at_limit if x.startswith("M3")]
        reason = (", its wheels at " + " and ".join(x.split(" ", 1)[1] for x in why)
                  if why else ", no wheel at a limit: the proportional law alone predicts "
                              f"{p_law_speed(lost.slip, kp):.3f} v_d there")
        up_to = f" (it holds up to {held[-1].label}, slip {held[-1].slip:.2f})" if held else ""
        out.append(f"On {fam} M3 stops holding v_d at {lost.label} (M1 slip "
                   f"{lost.slip:.2f}): {lost.speed_m3:.3f} v_d{reason}{up_to}.")
    return out


def _one_minus_s(lvls: Sequence[Level]) -> list[str]:
    held = [lv for lv in lvls if not math.isnan(lv.time_m3) and lv.speed_m3 >= 1.0 - HOLD]
    if not held:
        return []
    err = [abs(lv.time_m3 - (1.0 - lv.slip)) for lv in held]
    worst = max(held, key=lambda lv: abs(lv.time_m3 - (1.0 - lv.slip)))
    return [f"Where M3 holds v_d (within {100 * HOLD:.0f} %), its time over M1's is 1 - s "
            f"with s M1's mean slip: within {max(err):.3f} over {len(held)} severities "
            f"(mean {sum(err) / len(err):.3f}; worst {worst.family} {worst.label}). So "
            "M3/M1 time measures the slip of the terrain, and the paper's 0.72 and 0.83 say "
            "its M1 slipped 0.28 and 0.17."]


def _left_out(unfinished: Sequence[RunResult]) -> list[str]:
    if not unfinished:
        return []
    return ["Left out (M1 did not reach the end, so there is no time to compare): "
            + "; ".join(f"{r.spec.terrain} seed {r.spec.seed} ({r.status} at x = "
                        f"{r.final_x or 0.0:.2f} m)" for r in unfinished) + "."]


def statements(lvls: Sequence[Level], slip_limit: float, v_d: float, omega_max: float,
               gains: tuple[float, float], unfinished: Sequence[RunResult] = ()
               ) -> list[str]:
    """The plain statements of the report, from the levels of the study.

    ``gains``: the velocity compensator's (k_p, k_i) of the runs."""
    fams = _families(lvls)
    return [*_one_minus_s(lvls), *_where_paper(fams), *_closest(lvls), *_m2_energy(fams),
            *_m3_holds(fams, slip_limit, v_d, omega_max, gains), *_left_out(unfinished)]


def analyse(runs: Sequence[RunResult], wall_time: float = 0.0) -> SeverityReport:
    """Conditions, levels and the plain statements of the study's runs."""
    from slipctl.core.rover.rover_file import default_rover
    from slipctl.core.terramechanics.slip import slip_ratio
    from slipctl.experiments.engine.rover import rover_model

    probe = runs[0].spec if runs else RunSpec(terrain="flat", method="M3")
    v_d = probe.v_d
    params = graph_parameters(replace(probe, method="M3"))
    pid = params["velocity_compensator"]
    gains = (float(pid["kp"]), float(pid.get("ki", 0.0)))
    # the run's rover (None: El-Dorado II): its mux's wheel speed limit, its wheels
    omega_max = float(params["wheel_command_mux"]["omega_max"])
    r_s = (default_rover() if probe.rover is None else rover_model(probe.rover)).wheel.r_s
    # the slip at which M3 needs omega_max to hold v_d (Eq. 3)
    slip_limit = float(slip_ratio(v_d, omega_max, r_s))
    conds = conditions(runs)
    lvls = levels(conds)
    return SeverityReport(runs=list(runs), conditions=conds, levels=lvls,
                          statements=statements(lvls, slip_limit, v_d, omega_max,
                                                gains, unfinished_m1(runs)),
                          slip_limit=slip_limit, wall_time=wall_time)
