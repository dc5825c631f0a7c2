"""Start, step and stop of M3 on every shipped rover (issue 28, "a start without a lurch").

One scheduled run per rover, terrain and law through the whole ROS graph
(:func:`slipctl.experiments.engine.runner.run_closed_loop` with a
:class:`~slipctl.experiments.engine.schedule.SpeedSchedule`): v_d 0.2 m/s from
standstill, 0.1 m/s at 6 s, 0.2 m/s at 10 s, a stop at 14 s, 2.5 s more.  The runs
start at x = 1.2 m, so on the bumped terrain the step, the step back and the stop
happen on the bumps.  From each bag (:func:`trace`), :func:`figures` gives:

* ``peak``: the largest body speed of the first phase over v_d;
* ``floor``: after the body first reached 0.95 v_d, its lowest speed of that phase over
  v_d (the dip after a lurch); ``rise``: the time [s] it took to get there;
* ``step_down``, ``step_up``, ``stop``: each step's overshoot, the body speed past the
  new v_d in the step's direction over the step size (a stop's: how far it goes below
  0, over 0.2 m/s);
* ``reversal``: the body went back by more than :data:`REVERSAL_DISTANCE` (its x below
  its running maximum), or a wheel command turned against the travel;
* ``command_step_rms``: the wheel commands' period-to-period change [rad/s] over the
  last :data:`STEADY_SPAN` of the first phase (issue 23's chatter figure).

The laws: ``after`` (the defaults), ``before`` (the law before issue 28:
``filter_reference: false``, ``ramp_rate: 0``) and ``M1``.  The benchmark
``python -m benchmarks.start_step`` prints the table and, with ``--write-docs``,
rewrites the section ``start-step`` of docs/controller-core.md.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from slipctl.experiments.engine.schedule import SpeedSchedule

#: v_d steps [s, m/s]: a start, a step down and back up, a stop.
SCHEDULE = SpeedSchedule(((0.0, 0.2), (6.0, 0.1), (10.0, 0.2), (14.0, 0.0)))
#: Simulated time after the stop [s].
AFTER_STOP = 2.5
#: Start position [m]: the bumped terrain's first bump is met in the first phase.
START_X = 1.2
TERRAINS = ("flat", "bumped_unsymmetrical")
#: A move back by more than this [m] is a reversal (the suspension's rock is less).
REVERSAL_DISTANCE = 0.005
#: The chatter window: the last seconds of the first phase [s].
STEADY_SPAN = 2.5
#: The targets of issue 28.
PEAK_MAX, FLOOR_MIN, STEP_MAX = 1.05, 0.85, 0.05
#: Laws: name -> (method, compensator overrides).
LAWS: dict[str, tuple[str, tuple[tuple[str, Any], ...]]] = {
    "after": ("M3", ()),
    "before": ("M3", (("velocity_compensator.filter_reference", False),
                      ("velocity_compensator.ramp_rate", 0.0))),
    "M1": ("M1", ()),
}
SECTION = "start-step"


@dataclass(frozen=True)
class Trace:
    """A run's signals on the simulated clock [s]: v_d, v_c and the body speed [m/s],
    the body x [m], the wheel commands (n, k) [rad/s] with their times."""

    t: np.ndarray
    v_d: np.ndarray
    v_c: np.ndarray
    v_m: np.ndarray
    x: np.ndarray
    t_cmd: np.ndarray
    commands: np.ndarray


@dataclass(frozen=True)
class Figures:
    """The start, step and stop figures of one run (module docstring); ratios [-],
    ``command_step_rms`` [rad/s]; None where the run did not get there."""

    peak: float
    floor: float | None
    rise: float | None
    step_down: float
    step_up: float
    stop: float
    reversal: bool
    command_step_rms: float | None

    def passes(self, flat: bool) -> bool:
        """Whether the figures meet issue 28's targets: the start reaches 0.95 v_d, and
        once there stays above the floor (on flat ground only)."""
        floor_ok = self.floor is not None and (not flat or self.floor >= FLOOR_MIN)
        return (self.peak <= PEAK_MAX and floor_ok and self.step_down <= STEP_MAX
                and self.step_up <= STEP_MAX and self.stop <= STEP_MAX and not self.reversal)


def _at(t: np.ndarray, ts: np.ndarray, vs: np.ndarray) -> np.ndarray:
    """``vs`` sampled at ``t``: the latest sample at or before each time (hold)."""
    i = np.clip(np.searchsorted(ts, t, side="right") - 1, 0, max(ts.size - 1, 0))
    return vs[i] if ts.size else np.full(t.shape, np.nan)


def figures(tr: Trace, schedule: SpeedSchedule = SCHEDULE) -> Figures:
    """The figures of ``tr`` under ``schedule`` (its first phase the start from
    standstill, each later one a step)."""
    t0 = float(tr.t[0])
    t = tr.t - t0
    phases = schedule.phases(float(t[-1]) + 1e-9)
    v0 = phases[0][2]
    first = (t >= phases[0][0]) & (t < phases[0][1])
    vm = tr.v_m[first]
    peak = float(np.max(vm)) / v0
    reached = np.flatnonzero(vm >= 0.95 * v0)
    floor = float(np.min(vm[reached[0]:])) / v0 if reached.size else None
    rise = float(t[first][reached[0]] - phases[0][0]) if reached.size else None
    over = []
    for (_, _, v_before), (a, b, v_after) in itertools.pairwise(phases):
        sel = (t >= a) & (t < b)
        size = abs(v_after - v_before)
        if not sel.any() or size == 0.0:
            over.append(0.0)
            continue
        past = (tr.v_m[sel] - v_after) * math.copysign(1.0, v_after - v_before)
        over.append(max(0.0, float(np.max(past))) / size)
    back = np.maximum.accumulate(tr.x) - tr.x
    travel = math.copysign(1.0, v0)
    tc = tr.t_cmd - t0
    wrong_way = bool(np.any(tr.commands * travel < -1e-9)) if tr.commands.size else False
    steady = (tc >= phases[0][1] - STEADY_SPAN) & (tc < phases[0][1])
    rms = None
    if steady.sum() >= 2:
        d = np.diff(tr.commands[steady], axis=0)
        rms = float(np.max(np.sqrt(np.mean(d * d, axis=0))))
    down, up, stop = [*over, 0.0, 0.0, 0.0][:3]
    return Figures(peak=peak, floor=floor, rise=rise, step_down=down, step_up=up, stop=stop,
                   reversal=bool(np.max(back) > REVERSAL_DISTANCE) or wrong_way,
                   command_step_rms=rms)


def trace(bag: str | Path, rover: str | None) -> Trace:
    """The signals of a scheduled run's bag (odometry, /cmd_vel, /cmd_vel_compensated,
    the wheel commands) on the simulated clock."""
    from slipctl.bag.analysis.inspect import load_run
    from slipctl.bag.container.reader import BagReader
    from slipctl.experiments.engine.rover import bag_inputs

    with BagReader(bag) as reader:
        run = load_run(reader, bag_inputs(rover))
        t_vc, v_c = [], []
        for _, m in reader.decoded(["/cmd_vel_compensated"]):
            st = m["header"]["stamp"]
            t_vc.append(st["sec"] + 1e-9 * st["nanosec"])
            v_c.append(m["twist"]["linear"]["x"])
    assert run.v_body is not None and run.x is not None and run.v_d is not None
    t = run.v_body.t
    cmd = run.command
    return Trace(t=t, v_d=_at(t, run.v_d.t, run.v_d.v), v_c=_at(t, np.asarray(t_vc),
                 np.asarray(v_c)), v_m=run.v_body.v, x=_at(t, run.x.t, run.x.v),
                 t_cmd=cmd.t if cmd is not None else np.zeros(0),
                 commands=cmd.v if cmd is not None else np.zeros((0, 1)))


@dataclass(frozen=True)
class Row:
    """One run of the study: rover, terrain, law, its figures and its trace."""

    rover: str
    terrain: str
    law: str
    figures: Figures
    trace: Trace


def run_one(rover: str | None, terrain: str, law: str, bag: Path,
            schedule: SpeedSchedule = SCHEDULE, after: float = AFTER_STOP) -> Row:
    """One scheduled run through the graph, in a ROS domain of its own, ``after`` [s]
    past the schedule's last step; ``rover`` None: the default rover, El-Dorado II
    (config/rovers/eldorado2.yaml)."""
    from slipctl.domains import claim_domain
    from slipctl.experiments.engine.runner import run_closed_loop
    from slipctl.experiments.engine.spec import RunSpec

    method, overrides = LAWS[law]
    with claim_domain() as claim:
        spec = RunSpec(terrain=terrain, method=method, rover=rover,
                       v_d=max(v for _, v in schedule.steps), x_end=50.0,
                       t_limit=schedule.last + after, start_x=START_X,
                       overrides=overrides, bag=str(bag), domain_id=claim.domain)
        run_closed_loop(spec, schedule=schedule)
    tr = trace(bag, rover)
    return Row(rover or "eldorado2", terrain, law, figures(tr, schedule), tr)


def _pct(v: float | None) -> str:
    return "-" if v is None else f"{100.0 * v:.1f} %"


def table(rows: Sequence[Row]) -> str:
    """The figures as a Markdown table."""
    lines = ["| rover | terrain | law | peak / v_d | to 0.95 v_d [s] | floor after 0.95 v_d "
             "| step 0.2 -> 0.1 | step 0.1 -> 0.2 | stop | reversal | command step RMS "
             "[rad/s] | targets |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        f = r.figures
        flat = r.terrain == "flat"
        floor = "-" if f.floor is None else f"{f.floor:.3f}"
        rms = "-" if f.command_step_rms is None else f"{f.command_step_rms:.4f}"
        rise = "-" if f.rise is None else f"{f.rise:.2f}"
        lines.append(f"| {r.rover} | {r.terrain} | {r.law} | {f.peak:.3f} | {rise} | {floor} | "
                     f"{_pct(f.step_down)} | {_pct(f.step_up)} | {_pct(f.stop)} | "
                     f"{'yes' if f.reversal else 'no'} | {rms} | "
                     f"{'met' if f.passes(flat) else 'missed'} |")
    return "\n".join(lines)


def plot(rows: Sequence[Row], path: Path) -> Path:
    """Body speed, v_c and v_d over time, one panel per rover and terrain, each law a
    colour (matplotlib, Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = sorted({(r.rover, r.terrain) for r in rows})
    fig, axes = plt.subplots(len(keys), 1, figsize=(10, 2.6 * len(keys)), squeeze=False,
                             sharex=True)
    colours = {"before": "tab:red", "after": "tab:blue", "M1": "tab:gray"}
    for ax, key in zip(axes[:, 0], keys, strict=True):
        for r in rows:
            if (r.rover, r.terrain) != key:
                continue
            tt = r.trace.t - r.trace.t[0]
            c = colours.get(r.law, "black")
            ax.plot(tt, r.trace.v_m, color=c, lw=1.2, label=f"{r.law}: body speed")
            if r.law != "M1":
                ax.plot(tt, r.trace.v_c, color=c, lw=0.7, ls=":", label=f"{r.law}: v_c")
        first = next(r for r in rows if (r.rover, r.terrain) == key)
        ax.plot(first.trace.t - first.trace.t[0], first.trace.v_d, color="black", lw=0.8,
                ls="--", label="v_d")
        ax.set_ylabel("[m/s]")
        ax.set_ylim(-0.1, 0.55)
        ax.set_title(f"{key[0]}, {key[1]}", fontsize=9)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, ncol=3, loc="upper right")
    axes[-1, 0].set_xlabel("t [s]")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def markdown(rows: Sequence[Row], plot_path: Path | None = None) -> str:
    """The generated section of docs/controller-core.md."""
    steps = ", ".join(f"{v:g} m/s at {t:g} s" for t, v in SCHEDULE.steps)
    text = [f"Measured by `python -m benchmarks.start_step` (the whole ROS graph, lockstep; "
            f"v_d {steps}, {AFTER_STOP:g} s more; start at x = {START_X:g} m). Targets: "
            f"peak at most {PEAK_MAX:g} v_d; after 0.95 v_d never below {FLOOR_MIN:g} v_d "
            f"(flat); each step's overshoot at most {100 * STEP_MAX:g} % of the step; no "
            f"move back over {1000 * REVERSAL_DISTANCE:g} mm and no wheel command against "
            "the travel.", "", table(rows)]
    if plot_path is not None:
        text += ["", f"![start, steps and stop: body speed, v_c and v_d of every run]"
                 f"({plot_path})"]
    return "\n".join(text)
