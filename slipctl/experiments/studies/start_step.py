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
* ``step_down``, ``step_up``, ``stop``: each step's largest excess, the body speed past
  the new v_d in the step's direction anywhere in its phase, over the step size (a
  stop's: how far it goes below 0, over 0.2 m/s); on uneven ground this includes what
  the ground does to the speed at the new v_d;
* ``step_down_own``, ``step_up_own``: each step's own overshoot, the same excess
  measured against a *reference run* (:func:`reference_schedule`) instead of v_d: the
  same rover, law and ground at the step's new v_d from the start, its body speed taken
  at the same x (the ground's effect is locked to the position).  None without a
  reference, or where the reference did not cover the phase once settled;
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
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from slipctl.experiments.engine.schedule import ScheduleError, SpeedSchedule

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
#: A reference run settles once its body first reaches this fraction of its v_d.
REFERENCE_SETTLED = 0.95
#: A reference run's time past the x it must reach, at its v_d [s] (its start and rise).
REFERENCE_MARGIN = 3.0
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
    step_down_own: float | None = None
    step_up_own: float | None = None

    def passes(self, flat: bool) -> bool:
        """Whether the figures meet issue 28's targets: the start reaches 0.95 v_d, and
        once there stays above the floor (on flat ground only); each step's overshoot
        is its own (against the reference run) where measured, else its largest excess
        over v_d."""
        floor_ok = self.floor is not None and (not flat or self.floor >= FLOOR_MIN)
        down = self.step_down if self.step_down_own is None else self.step_down_own
        up = self.step_up if self.step_up_own is None else self.step_up_own
        return (self.peak <= PEAK_MAX and floor_ok and down <= STEP_MAX
                and up <= STEP_MAX and self.stop <= STEP_MAX and not self.reversal)


def _at(t: np.ndarray, ts: np.ndarray, vs: np.ndarray) -> np.ndarray:
    """``vs`` sampled at ``t``: the latest sample at or before each time (hold)."""
    i = np.clip(np.searchsorted(ts, t, side="right") - 1, 0, max(ts.size - 1, 0))
    return vs[i] if ts.size else np.full(t.shape, np.nan)


def reference_schedule(v_d: float) -> SpeedSchedule:
    """The schedule of a reference run: ``v_d`` [m/s] from standstill, held."""
    return SpeedSchedule(((0.0, v_d),))


def reference_duration(tr: Trace, v_d: float, schedule: SpeedSchedule = SCHEDULE) -> float:
    """How long [s] a reference run at ``v_d`` [m/s] must run to pass, from
    :data:`START_X`, the farthest x of ``tr``'s phases at that v_d, plus
    :data:`REFERENCE_MARGIN`.  Raises ScheduleError for a ``v_d`` of 0 or not finite (a
    standstill needs no reference run)."""
    if not (math.isfinite(v_d) and v_d != 0.0):
        raise ScheduleError(f"reference run: v_d {v_d!r} m/s; it must be finite and not 0")
    t = tr.t - tr.t[0]
    x_far = START_X
    for a, b, v in schedule.phases(float(t[-1]) + 1e-9):
        sel = (t >= a) & (t < b)
        if v == v_d and sel.any():
            x_far = max(x_far, float(np.max(tr.x[sel])))
    return (x_far - START_X) / abs(v_d) + REFERENCE_MARGIN


def _along(ref: Trace, v_d: float, x: np.ndarray) -> np.ndarray | None:
    """The reference run's body speed [m/s] at the positions ``x`` [m] (linear in x),
    from the samples after it settled (first at :data:`REFERENCE_SETTLED` v_d) on which
    its x still grew; None if ``x`` leaves that span."""
    settled = np.flatnonzero(ref.v_m * math.copysign(1.0, v_d)
                             >= REFERENCE_SETTLED * abs(v_d))
    if not settled.size:
        return None
    xs, vs = ref.x[settled[0]:], ref.v_m[settled[0]:]
    grows = np.concatenate([[True], xs[1:] > np.maximum.accumulate(xs)[:-1]])
    xs, vs = xs[grows], vs[grows]
    if xs.size < 2 or float(np.min(x)) < xs[0] or float(np.max(x)) > xs[-1]:
        return None
    return np.interp(x, xs, vs)


def figures(tr: Trace, schedule: SpeedSchedule = SCHEDULE,
            references: dict[float, Trace] | None = None) -> Figures:
    """The figures of ``tr`` under ``schedule`` (its first phase the start from
    standstill, each later one a step); ``references``: the reference runs by their
    v_d [m/s] (:func:`reference_schedule`), for each step's own overshoot."""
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
    over: list[float] = []
    own: list[float | None] = []
    for (_, _, v_before), (a, b, v_after) in itertools.pairwise(phases):
        sel = (t >= a) & (t < b)
        size = abs(v_after - v_before)
        if not sel.any() or size == 0.0:
            over.append(0.0)
            own.append(None)
            continue
        sign = math.copysign(1.0, v_after - v_before)
        over.append(max(0.0, float(np.max((tr.v_m[sel] - v_after) * sign))) / size)
        ref = (references or {}).get(v_after)
        v_ref = None if ref is None else _along(ref, v_after, tr.x[sel])
        own.append(None if v_ref is None
                   else max(0.0, float(np.max((tr.v_m[sel] - v_ref) * sign))) / size)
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
    down_own, up_own = [*own, None, None][:2]
    return Figures(peak=peak, floor=floor, rise=rise, step_down=down, step_up=up, stop=stop,
                   reversal=bool(np.max(back) > REVERSAL_DISTANCE) or wrong_way,
                   command_step_rms=rms, step_down_own=down_own, step_up_own=up_own)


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
    """One run of the study: rover, terrain, law, its figures and its trace, and the
    traces of its reference runs by their v_d [m/s] (none: not measured)."""

    rover: str
    terrain: str
    law: str
    figures: Figures
    trace: Trace
    references: Mapping[float, Trace] = field(default_factory=dict)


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


def with_references(row: Row, bags: Path, schedule: SpeedSchedule = SCHEDULE) -> Row:
    """``row`` with its steps' own overshoot: one reference run (:func:`run_one` under
    :func:`reference_schedule`) of the same rover, terrain and law per v_d a step goes
    to, long enough to pass that phase's ground (:func:`reference_duration`); a stop
    needs none.  The bags go to ``bags``."""
    refs: dict[float, Trace] = {}
    for v in sorted({v for _, v in schedule.steps[1:] if v != 0.0}):
        bag = bags / f"{Path(row.rover).stem}_{row.terrain}_{row.law}_ref_{v:g}.mcap"
        refs[v] = run_one(row.rover, row.terrain, row.law, bag, reference_schedule(v),
                          after=reference_duration(row.trace, v, schedule)).trace
    return Row(row.rover, row.terrain, row.law, figures(row.trace, schedule, refs),
               row.trace, refs)


def _pct(v: float | None) -> str:
    return "-" if v is None else f"{100.0 * v:.1f} %"


def _step(own: float | None, raw: float) -> str:
    return f"{_pct(own)} / {_pct(raw)}"


def table(rows: Sequence[Row]) -> str:
    """The figures as a Markdown table."""
    lines = ["| rover | terrain | law | peak / v_d | to 0.95 v_d [s] | floor after 0.95 v_d "
             "| step 0.2 -> 0.1: own / over v_d | step 0.1 -> 0.2: own / over v_d | stop "
             "| reversal | command step RMS "
             "[rad/s] | targets |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        f = r.figures
        flat = r.terrain == "flat"
        floor = "-" if f.floor is None else f"{f.floor:.3f}"
        rms = "-" if f.command_step_rms is None else f"{f.command_step_rms:.4f}"
        rise = "-" if f.rise is None else f"{f.rise:.2f}"
        lines.append(f"| {r.rover} | {r.terrain} | {r.law} | {f.peak:.3f} | {rise} | {floor} | "
                     f"{_step(f.step_down_own, f.step_down)} | "
                     f"{_step(f.step_up_own, f.step_up)} | {_pct(f.stop)} | "
                     f"{'yes' if f.reversal else 'no'} | {rms} | "
                     f"{'met' if f.passes(flat) else 'missed'} |")
    return "\n".join(lines)


def _plot_references(ax: Any, row: Row, colour: str) -> None:
    """Over each step's phase, the reference run's body speed at the x the run was at."""
    t = row.trace.t - row.trace.t[0]
    label = f"{row.law}: reference at the same x"
    for step in _step_phases(row):
        if step.v_ref is not None:
            ax.plot(t[step.sel], step.v_ref, color=colour, lw=0.8, alpha=0.45, label=label)
            label = "_"


@dataclass(frozen=True)
class _Step:
    """One step of a row, for the plot: its direction (+1, -1), size and new v_d [m/s],
    the run's samples in its phase, the reference's body speed there [m/s] (None: none)."""

    sign: float
    size: float
    v_d: float
    sel: np.ndarray
    v_ref: np.ndarray | None


def _step_phases(row: Row) -> list[_Step]:
    """The steps of ``row``'s schedule (a stop left out)."""
    t = row.trace.t - row.trace.t[0]
    out = []
    for (_, _, v0), (a, b, v) in itertools.pairwise(SCHEDULE.phases(float(t[-1]) + 1e-9)):
        sel = (t >= a) & (t < b)
        if v in (0.0, v0) or not sel.any():
            continue
        ref = row.references.get(v)
        out.append(_Step(math.copysign(1.0, v - v0), abs(v - v0), v, sel,
                         None if ref is None else _along(ref, v, row.trace.x[sel])))
    return out


def _plot_excess(ax: Any, rows: Sequence[Row]) -> None:
    """Each step's excess past its new v_d and past the reference at the same x [mm/s],
    in the step's direction, against the target (:data:`STEP_MAX` of the step)."""
    colours = {"before": "tab:red", "after": "tab:blue", "M1": "tab:gray"}
    seen: set[str] = set()

    def label(text: str) -> str:
        if text in seen:
            return "_"
        seen.add(text)
        return text

    for r in rows:
        t = r.trace.t - r.trace.t[0]
        c = colours.get(r.law, "black")
        for st in _step_phases(r):
            if st.v_ref is None:
                continue
            tt, vm = t[st.sel], r.trace.v_m[st.sel]
            ax.plot(tt, 1e3 * st.sign * (vm - st.v_d), color=c, lw=0.7, alpha=0.5,
                    label=label(f"{r.law}: over v_d"))
            ax.plot(tt, 1e3 * st.sign * (vm - st.v_ref), color=c, lw=1.3,
                    label=label(f"{r.law}: own"))
            ax.plot([tt[0], tt[-1]], [1e3 * STEP_MAX * st.size] * 2, color="black", lw=0.8,
                    ls="--")
    ax.set_ylim(-12.0, 12.0)
    ax.set_ylabel("excess [mm/s]")
    ax.grid(alpha=0.3)


def plot(rows: Sequence[Row], path: Path) -> Path:
    """Body speed, v_c and v_d over time, one panel per rover and terrain, each law a
    colour; where a run has reference runs, a second column: each step's excess past
    v_d and past the reference, with the target (matplotlib, Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = sorted({(r.rover, r.terrain) for r in rows})
    excess = any(r.references for r in rows)
    fig, axes = plt.subplots(len(keys), 2 if excess else 1,
                             figsize=(15 if excess else 10, 2.6 * len(keys)), squeeze=False,
                             sharex=True,
                             gridspec_kw={"width_ratios": [2, 1]} if excess else None)
    colours = {"before": "tab:red", "after": "tab:blue", "M1": "tab:gray"}
    for i, key in enumerate(keys):
        ax = axes[i, 0]
        mine = [r for r in rows if (r.rover, r.terrain) == key]
        for r in mine:
            tt = r.trace.t - r.trace.t[0]
            c = colours.get(r.law, "black")
            ax.plot(tt, r.trace.v_m, color=c, lw=1.2, label=f"{r.law}: body speed")
            if r.law != "M1":
                ax.plot(tt, r.trace.v_c, color=c, lw=0.7, ls=":", label=f"{r.law}: v_c")
            _plot_references(ax, r, c)
        first = mine[0]
        ax.plot(first.trace.t - first.trace.t[0], first.trace.v_d, color="black", lw=0.8,
                ls="--", label="v_d")
        ax.set_ylabel("[m/s]")
        ax.set_ylim(-0.1, 0.55)
        ax.set_title(f"{key[0]}, {key[1]}", fontsize=9)
        ax.grid(alpha=0.3)
        if excess:
            _plot_excess(axes[i, 1], mine)
            axes[i, 1].set_title(f"{key[0]}, {key[1]}: each step's excess (dashed: "
                                 "the target)", fontsize=9)
    axes[0, 0].legend(fontsize=7, ncol=3, loc="upper right")
    if excess:
        axes[0, 1].legend(fontsize=7, ncol=2, loc="lower right")
    for ax in axes[-1, :]:
        ax.set_xlabel("t [s]")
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
            "the travel. The body speed is the forward speed of /odom's twist, unfiltered. "
            "Each step's overshoot is given twice, over the step size: *own*, the largest "
            "excess of the body speed, in the step's direction, over a reference run's "
            "body speed at the same x (the same rover, ground and law at the step's new "
            "v_d from the start; its samples once it first reached "
            f"{REFERENCE_SETTLED:g} of that v_d); *over v_d*, its largest excess over the "
            "new v_d anywhere in the phase, which on uneven ground includes what the ground "
            "does to the speed at that v_d. The target is judged on the own overshoot "
            "where measured (-: no reference run), else on the excess over v_d.",
            "", table(rows)]
    if plot_path is not None:
        text += ["", f"![start, steps and stop: body speed, v_c and v_d of every run]"
                 f"({plot_path})"]
    return "\n".join(text)
