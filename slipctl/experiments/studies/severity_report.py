"""The severity study's plain statements, its docs/results.md section and its plot."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from slipctl.experiments.engine.result import RunResult
from slipctl.experiments.engine.sweep import Sweep
from slipctl.experiments.studies.severity import (
    HOLD,
    LIMIT_SHARE,
    Condition,
    Level,
    SeverityReport,
    crossing,
    paper_points,
)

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


def _f(v: float, d: int = 3) -> str:
    return "n/a" if math.isnan(v) else f"{v:.{d}f}"


def severity_markdown(rep: SeverityReport, sweep: Sweep) -> str:
    """The generated "severity" section of docs/results.md."""
    sim = sum(r.sim_time for r in rep.runs)
    failed = [r for r in rep.runs if r.status not in ("ok", "stuck", "time_limit")]
    lines = [
        "## Where the paper's Table 3 lives: the severity study",
        "",
        f"Generated by `slipctl experiment severity --write-docs` (config/sweeps/severity.yaml: "
        f"{len(sweep.runs)} runs, {len(rep.runs)} in the table, {sim:.0f} s simulated; "
        "every run through the full ROS graph on the dask engine, metrics over x0 = "
        "1.5-4 m). Terrain families of rising severity (bump height, RMS roughness, an "
        "uphill grade on flat ground, grades on the two paper terrains), M1, M2 and M3 "
        "at v_d = 0.2 m/s; the random family over seeds 1-3, the deterministic terrains "
        "once. Each M2 and M3 run is compared with the M1 run of the same terrain and "
        "seed; the x axis is M1's mean true wheel slip. The paper's Table 3 points sit at "
        "the slip their time ratio implies (s = 1 - t_M3/t_M1).",
        "",
        *[f"- {s}" for s in rep.statements],
        "",
        "| family | severity | seeds | M1 slip | M3/M1 time | 1 - s | M2/M1 energy | "
        "M3/M1 energy | M3 speed / v_d | at a limit |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for lv in rep.levels:
        lines.append(f"| {lv.family} | {lv.label} | {lv.n} | {_f(lv.slip)} | "
                     f"{_f(lv.time_m3)} | {_f(1.0 - lv.slip)} | {_f(lv.work_m2)} | "
                     f"{_f(lv.work_m3)} | {_f(lv.speed_m3)} | "
                     f"{', '.join(lv.at_limit) or '-'} |")
    p = paper_points()
    lines += ["", "Paper (Table 3): " + "; ".join(
        f"{PAPER_NAMES.get(t, t)} M3/M1 time {v['time_m3']:.3f} (slip {v['slip']:.3f}), "
        f"M2/M1 energy {v['work_m2']:.3f}, M3/M1 energy {v['work_m3']:.3f}"
        for t, v in p.items()) + ".",
        f"\"At a limit\": a wheel at 98 % of omega_max or t_max in more than "
        f"{100 * LIMIT_SHARE:.0f} % of the window's control periods, or a run that did "
        "not reach the end (stuck, time limit)."]
    if failed:
        lines += ["", "Runs that failed: " + "; ".join(
            f"{r.spec.label} ({r.status}: {(r.error or '').splitlines()[0][:80]})"
            for r in failed)]
    if rep.plots:
        lines += ["", *[f"![severity study]({p.name})" for p in rep.plots]]
    return "\n".join(lines)


def plot_severity(rep: SeverityReport, out: Path) -> None:
    """M3/M1 time, M3 speed, M2/M1 and M3/M1 energy against M1's mean slip."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, axes = plt.subplots(2, 2, figsize=(12, 9.5))
    panels = [("time_m3", "M3 / M1 traverse time [-]"), ("speed_m3", "M3 mean speed / v_d [-]"),
              ("work_m2", "M2 / M1 effective work [-]"),
              ("work_m3", "M3 / M1 effective work [-]")]
    fams = sorted({c.family for c in rep.conditions})
    colour = {f: f"C{i}" for i, f in enumerate(fams)}
    slips = [c.slip for c in rep.conditions] or [0.0, 0.4]
    xs = np.linspace(0.0, max(*slips, 0.35) * 1.05, 50)
    for ax, (attr, label) in zip(axes.ravel(), panels, strict=True):
        methods = ("M1", "M2") if attr == "work_m2" else ("M1", "M3")

        def at_limit(c: Condition, methods: tuple[str, ...] = methods) -> bool:
            return any(x.split(" ")[0] in methods for x in c.at_limit)

        for fam in fams:
            labelled = False
            for limit in (False, True):
                cs = [c for c in rep.conditions if c.family == fam
                      and at_limit(c) == limit and getattr(c, attr) is not None]
                if not cs:
                    continue
                ax.scatter([c.slip for c in cs], [getattr(c, attr) for c in cs],
                           s=36, color=colour[fam], marker="o",
                           facecolors="none" if limit else colour[fam],
                           label=None if labelled else fam)
                labelled = True
        if attr == "time_m3":
            ax.plot(xs, 1.0 - xs, "k--", lw=1, label="1 - s (M3 holds v_d)")
        if attr == "speed_m3":
            ax.axhline(1.0 - HOLD, color="0.5", ls=":", lw=1, label=f"{1 - HOLD:g} v_d")
        ax.axvline(rep.slip_limit, color="C3", ls=":", lw=1,
                   label=f"s = {rep.slip_limit:.2f}: omega_max for v_d")
        if attr != "speed_m3":
            for terrain, p in paper_points().items():
                ax.scatter([p["slip"]], [p[attr]], marker="*", s=180, color="k",
                           zorder=5)
                ax.annotate(f"paper {PAPER_NAMES.get(terrain, terrain)}",
                            (p["slip"], p[attr]), textcoords="offset points",
                            xytext=(6, 6), fontsize=8)
        ax.set_xlabel("M1 mean slip over x0 = 1.5-4 m [-]")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0, 0].scatter([], [], s=36, marker="o", facecolors="none", color="0.3",
                       label="hollow: a wheel of the compared runs at omega_max or t_max, "
                             "or a run stuck")
    axes[0, 1].scatter([], [], marker="*", s=120, color="k", label="the paper's Table 3")
    handles: dict[str, Any] = {}
    for ax in axes.ravel():
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(lab, h)
    fig.legend(list(handles.values()), list(handles), loc="lower center", ncol=3,
               fontsize=8, frameon=False)
    fig.suptitle("Severity study: M1 / M2 / M3 against M1's slip (paper's Table 3: stars)")
    fig.tight_layout(rect=(0.0, 0.08, 1.0, 1.0))
    fig.savefig(out, dpi=110)
    plt.close(fig)
