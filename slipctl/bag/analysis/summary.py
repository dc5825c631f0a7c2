"""``bag summary``: the paper's run metrics from any rover's bag (no rclpy).

Table 3 of the paper compares methods by the effective work of the wheel motors
and the time taken to traverse an x range; with the slip coordination beside
them.  From the signals of :func:`slipctl.bag.analysis.signals.load_run`:

* window: the first times the motion's position x reaches ``x_from`` / ``x_to``
  (interpolated), else the whole run (the joint states' span, else the motion's);
* path length: along the track (:func:`slipctl.core.offline.trajectory.path_length`:
  the polyline of the recorded, or differentiated-and-smoothed, positions; the
  integral of the body speed where only twists exist); path speed = length / time;
* distance and mean speed: with an x window, the x range covered and its traverse
  speed (Table 3: the section is defined along x); without one, the path length
  and the path speed;
* effective work [J]: the integral of ``sum_i effort_i * velocity_i`` of the
  wheel joints that have efforts (:mod:`slipctl.bag.analysis.metrics`); not computed,
  and said so, where none has;
* chatter: the RMS of the period-to-period change of the wheel commands [rad/s] and of
  the sample-to-sample change of the wheel efforts [N*m] in the window, per wheel and
  the largest (:func:`slipctl.bag.analysis.metrics.step_rms`): a limit cycle at the
  control rate shows here when the means hide it;
* slip: a recorded slip topic (time means, spread), else estimated from the
  encoders and the motion (:mod:`slipctl.core.offline.wheel_slip`, medians), else why not;
* diagnostics: the WARN, ERROR and STALE periods of ``/diagnostics``
  (:mod:`slipctl.bag.analysis.health`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from slipctl.bag.analysis import metrics
from slipctl.bag.analysis.health import health_lines, health_report
from slipctl.bag.analysis.signals import SLIP_TOPICS, BagInputs, Run, SignalError, load_run
from slipctl.bag.container.reader import BagReader
from slipctl.core.errors import DomainError
from slipctl.core.offline.trajectory import path_length


def _gaps(t: np.ndarray, t0: float, t1: float, topic: str) -> list[str]:
    """Notes on sampling gaps (> 5 median periods and > 0.1 s) inside [t0, t1]."""
    if t.size < 3:
        return []
    dt = np.diff(t)
    lim = max(5.0 * float(np.median(dt)), 0.1)
    out = []
    for k in np.flatnonzero(dt > lim):
        if t[k + 1] > t0 and t[k] < t1:
            out.append(f"{topic} has a gap of {dt[k]:.3f} s at t = {t[k]:.3f} .. "
                       f"{t[k + 1]:.3f} s: values there are interpolated across it")
    return out


def _work(run: Run, w: metrics.Window, out: dict[str, Any]) -> None:
    assert run.effort is not None and run.velocity is not None
    eff_all = run.effort.v
    has = [bool(np.any(np.isfinite(eff_all[:, j]))) for j in range(eff_all.shape[1])]
    if not any(has):
        out["effective_work_J"] = out["positive_work_J"] = None
        out["work_per_wheel_J"] = dict.fromkeys(run.wheel_joints)
        run.notes.append(f"effective work not computed: {run.joint_topic} has no efforts "
                         "for the wheel joints " + ", ".join(run.wheel_joints))
        return
    t = run.effort.t
    vel = run.velocity.v
    if run.velocity.t.shape != t.shape or np.any(run.velocity.t != t):
        vel = np.stack([np.interp(t, run.velocity.t, vel[:, j]) for j in range(vel.shape[1])],
                       axis=1)
    sel = [j for j, h in enumerate(has) if h]
    eff = np.nan_to_num(eff_all[:, sel])
    total, positive, per = metrics.work(t, eff, np.nan_to_num(vel[:, sel]), w)
    per_all: list[float | None] = [None] * len(has)
    for j, v in zip(sel, per, strict=True):
        per_all[j] = v
    out["effective_work_J"], out["positive_work_J"] = total, positive
    out["work_per_wheel_J"] = dict(zip(run.wheel_joints, per_all, strict=True))
    if len(sel) < len(has):
        out["work_wheels"] = [run.wheel_joints[j] for j in sel]
        run.notes.append("effective work over the wheels with efforts only: "
                         + ", ".join(run.wheel_joints[j] for j in sel))
    run.notes.extend(_gaps(t, w.t_from, w.t_to, run.joint_topic or "joint states"))


def _chatter(run: Run, w: metrics.Window, inp: BagInputs) -> dict[str, Any]:
    """Step RMS of the wheel commands and efforts in the window (None where absent)."""
    out: dict[str, Any] = {"command_topic": inp.wheel_commands if run.command else None}

    def largest(v: list[float | None]) -> float | None:
        have = [x for x in v if x is not None]
        return max(have) if have else None

    for key, series in (("command", run.command), ("effort", run.effort)):
        if series is None or len(series) < 2:
            out[f"{key}_step_rms_per_wheel"], out[f"{key}_step_rms"] = None, None
            continue
        per = metrics.step_rms(series.t, series.v, w)
        out[f"{key}_step_rms_per_wheel"] = dict(zip(run.wheel_joints, per, strict=True))
        out[f"{key}_step_rms"] = largest(per)
    return out


def _estimated_slip(run: Run, inputs: BagInputs, w: metrics.Window) -> dict[str, Any] | None:
    from slipctl.bag.analysis.wheel_slip import estimate_run
    from slipctl.core.offline.wheel_slip import SlipSettings

    if run.velocity is None or run.motion is None or run.description is None:
        return None
    try:
        res = estimate_run(run, SlipSettings(window=inputs.window,
                                             clock_offset=inputs.clock_offset))
    except DomainError as exc:
        run.notes.append(f"slip not estimated: {exc}")
        return None
    inside = (res.t >= w.t_from) & (res.t <= w.t_to)
    med = {}
    for j, jn in enumerate(run.wheel_joints):
        s = res.slip[inside & res.kept[:, j], j]
        med[jn] = float(np.median(s)) if s.size else None
    run.notes.extend(res.notes)
    return {"topic": None, "estimated": True, "median_per_wheel": med,
            "clock_offset_s": res.clock_offset, "clock_offset_source": res.offset_source,
            "excluded_windows": len(res.excluded)}


def summary(reader: BagReader, x_from: float | None = None, x_to: float | None = None,
            inputs: BagInputs | None = None, run: Run | None = None) -> dict[str, Any]:
    """The metrics of a run as a dict (see the module docstring).

    Raises metrics.WindowError if the x range is not covered, SignalError if the
    bag has neither joint states nor motion, or (with an x range) no positions.
    """
    inp = inputs or BagInputs()
    run = run or load_run(reader, inp)
    if run.effort is not None and len(run.effort) >= 2:
        t_all = (float(run.effort.t[0]), float(run.effort.t[-1]))
    elif run.motion is not None:
        t_all = (float(run.motion.t[0]), float(run.motion.t[-1]))
    else:
        raise SignalError(f"{reader.path}: neither wheel joint states nor a motion topic: "
                          "nothing to summarise (" + "; ".join(run.notes) + ")")
    if (x_from is not None or x_to is not None) and run.x is None:
        raise SignalError(f"{reader.path}: an x range needs positions (Odometry, PoseStamped,"
                          " TransformStamped), which the bag lacks")
    if run.x is not None:
        w = metrics.window(run.x.t, run.x.v, x_from, x_to, t_all)
    else:
        w = metrics.Window(*t_all)
    out: dict[str, Any] = {
        "bag": run.path, "time_source": run.time_source,
        "window": {"x_from_m": x_from, "x_to_m": x_to, "t_from_s": w.t_from,
                   "t_to_s": w.t_to},
        "traverse_time_s": w.duration,
        "joint_states_topic": run.joint_topic, "motion_topic": run.motion_topic,
        "motion_type": run.motion_type,
        "description": {"name": run.description.name, "source": run.description.source}
        if run.description else None,
    }
    if run.effort is not None and run.velocity is not None and len(run.effort) >= 2:
        _work(run, w, out)
    else:
        out["effective_work_J"] = out["positive_work_J"] = None
        out["work_per_wheel_J"] = dict.fromkeys(run.wheel_joints)
        run.notes.append("effective work not computed: no wheel joint states")
    out["wheel_joints"] = list(run.wheel_joints)
    out["chatter"] = _chatter(run, w, inp)
    if run.motion is not None:
        length = path_length(run.motion, w.t_from, w.t_to)
        out["path_length_m"] = length
        out["path_speed_mps"] = length / w.duration
    if run.gnss is not None and run.motion is not None:
        from slipctl.bag.analysis.gnss import odometry_against_gnss

        out["gnss"] = {"text": run.gnss.describe(), "raw_polyline_m": run.gnss.raw_length,
                       "noise_m": run.gnss.sigma, "window_s": run.gnss.window}
        out["odometry_vs_gnss"] = odometry_against_gnss(reader, run.motion, w.t_from,
                                                        w.t_to)
    if run.x is not None and (x_from is not None or x_to is not None):
        dx = metrics.value_at(run.x.t, run.x.v, w.t_to) - metrics.value_at(
            run.x.t, run.x.v, w.t_from)
        out["distance_m"] = dx
        out["mean_speed_mps"] = dx / w.duration
        out["distance_along"] = "x"
    elif "path_length_m" in out:
        out["distance_m"] = out["path_length_m"]
        out["mean_speed_mps"] = out["path_speed_mps"]
        out["distance_along"] = "path"
    if run.v_body is not None:
        out["mean_body_velocity_mps"] = metrics.integrate(
            run.v_body.t, run.v_body.v, w.t_from, w.t_to) / w.duration
    if run.slip is not None and len(run.slip) >= 2:
        st = metrics.slip_stats(run.slip.t, run.slip.v, w)
        means = list(st["mean_per_wheel"])  # type: ignore[call-overload]
        out["slip"] = {"topic": run.slip_topic, **st,
                       "mean_per_wheel": dict(zip(run.wheel_joints, means, strict=True))}
    else:
        out["slip"] = _estimated_slip(run, inp, w)
        if out["slip"] is None:
            run.notes.append("no slip topic (" + " or ".join(SLIP_TOPICS) + ") and no slip "
                             "estimate (needs wheel speeds and motion): slip not reported")
    if run.sim_work is not None and len(run.sim_work) >= 1:
        truth = metrics.value_at(run.sim_work.t, run.sim_work.v, w.t_to) - metrics.value_at(
            run.sim_work.t, run.sim_work.v, w.t_from)
        out["sim_effective_work_J"] = truth
        total = out["effective_work_J"]
        out["work_rel_error"] = (total - truth) / truth if truth and total is not None else None
    out["diagnostics"] = health_report(reader)
    out["notes"] = run.notes
    out["problems"] = list(reader.problems) + reader.undecodable_lines()
    return out


def _f(v: float | None, fmt: str) -> str:
    return "-" if v is None else format(v, fmt)


def format_summary(d: dict[str, Any]) -> str:
    """Human-readable text of :func:`summary`'s dict."""
    w = d["window"]
    rng = ("whole run" if w["x_from_m"] is None and w["x_to_m"] is None else
           f"x {w['x_from_m'] if w['x_from_m'] is not None else '-'} .. "
           f"{w['x_to_m'] if w['x_to_m'] is not None else '-'} m")
    lines = [f"bag:                 {d['bag']}",
             f"window:              {rng}: t = {w['t_from_s']:.3f} .. {w['t_to_s']:.3f} s",
             f"traverse time:       {d['traverse_time_s']:.3f} s"]
    if d.get("distance_along") == "x":
        lines.append(f"distance (along x):  {d['distance_m']:.3f} m")
        lines.append(f"mean speed (x):      {d['mean_speed_mps']:.4f} m/s")
    if d.get("gnss"):
        lines.append(f"gnss:                {d['gnss']['text']}")
    og = d.get("odometry_vs_gnss")
    if og:
        agg = og["aggregate_slip"]
        lines.append(f"odometry vs gnss:    {og['odometry_topic']} {og['odometry_m']:.2f} m "
                     f"against {og['gnss_m']:.2f} m: aggregate slip "
                     + ("-" if agg is None else f"{agg:.3f}"))
    if "path_length_m" in d:
        lines.append(f"path length:         {d['path_length_m']:.3f} m (along the track of "
                     f"{d.get('motion_topic')})")
        lines.append(f"mean speed (path):   {d['path_speed_mps']:.4f} m/s")
    if "mean_body_velocity_mps" in d:
        lines.append(f"mean body velocity:  {d['mean_body_velocity_mps']:.4f} m/s "
                     f"({d.get('motion_topic')} body x)")
    if d["effective_work_J"] is None:
        lines.append("effective work:      not computed (no wheel efforts recorded)")
    else:
        lines.append(f"effective work:      {d['effective_work_J']:.2f} J "
                     f"(positive power only: {d['positive_work_J']:.2f} J)")
        lines.append("  per wheel:         " + ", ".join(
            f"{k} {_f(v, '.2f')} J" for k, v in d["work_per_wheel_J"].items()))
    if "sim_effective_work_J" in d:
        err = d.get("work_rel_error")
        lines.append(f"sim truth work:      {d['sim_effective_work_J']:.2f} J"
                     + (f" (recorded vs truth {100 * err:+.2f} %)" if err is not None else ""))
    c = d.get("chatter") or {}
    if c.get("command_step_rms") is not None or c.get("effort_step_rms") is not None:
        lines.append(f"chatter (step RMS):  wheel command {_f(c.get('command_step_rms'), '.4f')}"
                     f" rad/s, effort {_f(c.get('effort_step_rms'), '.4f')} N*m (largest "
                     "wheel; change from one period / sample to the next)")
    s = d.get("slip")
    if s and s.get("estimated"):
        lines.append(f"slip (estimated from encoders and motion; clock offset "
                     f"{s['clock_offset_s']:+.3f} s, {s['clock_offset_source']}):")
        lines.append("  median per wheel:  " + ", ".join(
            f"{k} {_f(v, '.4f')}" for k, v in s["median_per_wheel"].items())
            + "   (details: slipctl bag slip)")
    elif s:
        lines.append(f"slip ({s['topic']}):")
        lines.append("  mean per wheel:    " + ", ".join(
            f"{k} {v:.4f}" for k, v in s["mean_per_wheel"].items()))
        lines.append(f"  spread (max-min):  {s['spread_mean']:.4f}   "
                     f"across-wheel std: {s['std_mean']:.4f}")
    lines.extend(health_lines(d.get("diagnostics")))
    lines.append(f"time source:         {d['time_source']}")
    lines.extend(f"note:                {n}" for n in d["notes"])
    lines.extend(f"problem:             {p}" for p in d["problems"])
    return "\n".join(lines)
