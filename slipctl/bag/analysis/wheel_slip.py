"""``bag slip``: per-wheel slip of a recorded run, from its encoders and its motion.

The signals come from :func:`slipctl.bag.analysis.signals.load_run` (any joint-state and
motion topic, wheel speeds in rad/s, motor RPM or encoder ticks, poses
differentiated with glitches rejected); the maths is
:func:`slipctl.core.offline.wheel_slip.estimate_slip` (contact-point travel velocity
from the body twist and the wheel positions of the rover description, Eq. 3).
The report gives per-wheel median, IQR and 5-95 % range, the clock offset
between the motion and the encoders (estimated or given), the glitches and the
excluded windows with their reasons; the plot shows the slip over time with the
excluded windows shaded.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from slipctl.bag.analysis.signals import BagInputs, Run, Series, SignalError, load_run
from slipctl.bag.container.reader import BagReader
from slipctl.core.offline.wheel_slip import OfflineSlip, SlipSettings, estimate_slip


def capabilities(run: Run) -> str:
    """What can and cannot be computed from the run's signals (one sentence each)."""
    can = []
    if run.motion is not None:
        can.append("the track, path length and speed (bag summary, bag plot)")
    if run.velocity is not None:
        can.append("wheel speeds")
    if run.effort is not None and np.any(np.isfinite(run.effort.v)):
        can.append("effective work")
    cannot = []
    if run.velocity is None or run.motion is None:
        need = [w for w, ok in (("wheel speeds (a JointState topic with the wheel joints)",
                                 run.velocity is not None),
                                ("body motion (Odometry, PoseStamped, TransformStamped or "
                                 "TwistStamped)", run.motion is not None)) if not ok]
        cannot.append("slip (needs " + " and ".join(need) + ")")
    if run.effort is None or not np.any(np.isfinite(run.effort.v)):
        cannot.append("effective work (needs wheel efforts)")
    return ("can compute: " + ("; ".join(can) or "nothing") + ". cannot compute: "
            + ("; ".join(cannot) or "nothing") + ".")


def steering_at(run: Run, t: np.ndarray) -> np.ndarray | None:
    """Steering angles (n, k) [rad] interpolated at ``t``, or None (no steering joints)."""
    if run.steering is None:
        return None
    st = run.steering
    return np.stack([np.interp(t, st.t, st.v[:, j]) for j in range(st.v.shape[1])], axis=1)


def estimate_run(run: Run, settings: SlipSettings) -> OfflineSlip:
    """The offline slip estimate of a loaded run; SignalError says what is missing."""
    desc = run.description
    if run.gnss is not None:
        raise SignalError(f"{run.path}: per-wheel slip is not computed from "
                          f"{run.motion_topic} (a NavSatFix gives no attitude, and "
                          f"{run.gnss.sigma:.1f} m of noise); 'slipctl bag summary' gives the "
                          "odometry against the GNSS distance and the aggregate slip")
    if run.velocity is None or run.motion is None or desc is None:
        raise SignalError(f"{run.path}: cannot estimate slip; " + capabilities(run)
                          + (" (" + "; ".join(run.notes) + ")" if run.notes else ""))
    if desc.wheel_joints != run.wheel_joints:
        raise SignalError(f"{run.path}: the wheel joints {run.wheel_joints} are not the "
                          f"description's {desc.wheel_joints}")
    return estimate_slip(desc, run.velocity.t, run.velocity.v, run.motion,
                         steering_at(run, run.velocity.t), settings)


def slip_report(reader: BagReader, inputs: BagInputs, settings: SlipSettings
                ) -> tuple[dict[str, Any], OfflineSlip, Run]:
    """(report dict, estimate, run) of a bag; SignalError when slip cannot be estimated."""
    run = load_run(reader, inputs)
    res = estimate_run(run, settings)
    desc = run.description
    assert desc is not None and run.motion is not None
    t0 = float(res.t[0])
    reasons: dict[str, float] = {}
    for e in res.excluded:
        reasons[e.reason] = reasons.get(e.reason, 0.0) + (e.t_to - e.t_from)
    g = run.motion.glitches
    ws = inputs.wheel_speed
    d: dict[str, Any] = {
        "bag": str(reader.path),
        "description": {**desc.to_dict()},
        "joint_states_topic": run.joint_topic, "motion_topic": run.motion_topic,
        "motion_type": run.motion_type,
        "wheel_speed": {"unit": ws.unit, "gear_ratio": ws.gear_ratio,
                        "ticks_per_rev": ws.ticks_per_rev, "from": inputs.wheel_speed_from,
                        "rad_s_per_unit": ws.factor},
        "settings": {"window_s": settings.window, "v_min_mps": settings.v_min,
                     "min_turn_radius_m": settings.min_turn_radius
                     if settings.min_turn_radius is not None else desc.half_track,
                     "max_gap_s": settings.max_gap},
        "clock_offset": {"value_s": res.clock_offset, "source": res.offset_source,
                         "correlation": res.offset_correlation,
                         "meaning": "motion clock minus encoder clock [s]"},
        "time_rules": dict(run.time_rules),
        "timing": {t: st.to_dict() for t, st in run.timing.items()},
        "timing_text": {t: st.describe() for t, st in run.timing.items()},
        "trust": res.trust.to_dict() if res.trust else None,
        "warning": res.trust.warning_line() if res.trust else "",
        "glitches": {"count": g.count if g else 0,
                     "rejected_samples": len(g.rejected_times) if g else 0,
                     "jumps": len(g.jump_times) if g else 0,
                     "rejected_times_s": list(g.rejected_times) if g else [],
                     "jump_times_s": list(g.jump_times) if g else [],
                     "text": g.describe() if g else "not checked (twist or odometry input)"},
        "holds": {**run.motion.holds.to_dict(), "text": run.motion.holds.describe()}
        if run.motion.holds is not None else None,
        "t0_s": t0, "duration_s": float(res.t[-1] - t0),
        "wheels": {s.joint: {"median": s.median, "q25": s.q25, "q75": s.q75, "iqr": s.iqr,
                             "p05": s.p05, "p95": s.p95, "mean": s.mean,
                             "samples": s.samples} for s in res.stats},
        "samples": len(res.t),
        "excluded": [{"t_from_s": e.t_from, "t_to_s": e.t_to,
                      "duration_s": e.t_to - e.t_from, "reason": e.reason}
                     for e in res.excluded],
        "excluded_seconds": reasons,
        "notes": list(run.notes) + list(res.notes),
        "problems": list(reader.problems) + reader.undecodable_lines(),
    }
    return d, res, run


def _f(v: float | None) -> str:
    return "-" if v is None or not np.isfinite(v) else f"{v:.4f}"


def format_slip(d: dict[str, Any]) -> str:
    """Human-readable text of :func:`slip_report`'s dict."""
    c = d["clock_offset"]
    corr = (f", speed fit {c['correlation']:.3f}" if c["correlation"] is not None
            and np.isfinite(c["correlation"]) else "")
    ws = d["wheel_speed"]
    lines = [f"bag:            {d['bag']}",
             f"rover:          {d['description']['name']} ({d['description']['source']}), "
             f"r_s = {d['description']['shearing_radius']:g} m",
             f"encoders:       {d['joint_states_topic']} ({ws['unit']}"
             + (f", gear {ws['gear_ratio']:g}" if ws["gear_ratio"] != 1 else "")
             + (f", {ws['ticks_per_rev']:g} ticks/rev" if ws["ticks_per_rev"] else "")
             + f", from {ws['from']})",
             f"motion:         {d['motion_topic']} ({d['motion_type']})",
             f"clock offset:   {c['value_s']:+.4f} s (motion minus encoders, {c['source']}"
             f"{corr})",
             *(f"time:           {topic}: {rule}; {d['timing_text'].get(topic, '')}"
               for topic, rule in d["time_rules"].items()),
             f"glitches:       {d['glitches']['text']}",
             f"samples:        {d['samples']} over {d['duration_s']:.1f} s",
             "slip per wheel  median     IQR (q25 .. q75)        5 .. 95 %          samples"]
    for joint, s in d["wheels"].items():
        lines.append(f"  {joint:<14}{_f(s['median']):>7}   {_f(s['iqr']):>7} ({_f(s['q25'])} .. "
                     f"{_f(s['q75'])})   {_f(s['p05'])} .. {_f(s['p95'])}   {s['samples']}")
    if d["excluded"]:
        lines.append("excluded:       " + ", ".join(
            f"{r} {sec:.1f} s" for r, sec in sorted(d["excluded_seconds"].items())))
        for e in d["excluded"][:20]:
            lines.append(f"  t = {e['t_from_s'] - d['t0_s']:8.3f} .. "
                         f"{e['t_to_s'] - d['t0_s']:8.3f} s  {e['reason']}")
        if len(d["excluded"]) > 20:
            lines.append(f"  ... {len(d['excluded']) - 20} more (--json lists all)")
    tr = d.get("trust")
    if tr:
        why = ", ".join(f"{r} {100 * f:.0f} %" for r, f in
                        tr["excluded_fraction_by_reason"].items())
        lines.append(f"trust:          speed fit {tr['correlation']:.3f}, excluded "
                     f"{100 * tr['excluded_fraction']:.0f} %" + (f" ({why})" if why else "")
                     + f", residual {tr['residual_mps']:.3f} m/s "
                     f"({100 * tr['relative_residual']:.0f} % of the driven speed), "
                     f"track splits {tr['track_splits_per_minute']:.1f}/min")
    if d.get("warning"):
        lines.append(d["warning"])
    if tr and tr.get("slip_blind"):
        lines.append("warning: " + tr["slip_blind"])
    lines.extend(f"note:           {n}" for n in d["notes"])
    lines.extend(f"problem:        {p}" for p in d["problems"])
    return "\n".join(lines)


_SHADE = {"standstill": "0.85", "turning in place": "#f4d03f", "motion gap": "#e74c3c",
          "encoder gap": "#8e44ad", "outside motion": "0.6"}


def plot_slip(res: OfflineSlip, run: Run, out: str | Path, title: str = "") -> Path:
    """Slip per wheel over time, excluded windows shaded by reason (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t0 = float(res.t[0])
    fig, (ax, av) = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True,
                                 gridspec_kw={"height_ratios": [2, 1]})
    for j, jn in enumerate(run.wheel_joints):
        s = np.where(res.kept[:, j], res.slip[:, j], np.nan)
        ax.plot(res.t - t0, s, lw=0.9, label=jn)
    av.plot(res.t - t0, res.v_lon.mean(axis=1), lw=0.9, label="mean wheel travel v_lon")
    av.plot(res.t - t0, res.surface_speed.mean(axis=1), lw=0.9, ls="--",
            label="mean r_s * omega")
    seen: set[str] = set()
    for e in res.excluded:
        for a in (ax, av):
            a.axvspan(e.t_from - t0, e.t_to - t0, color=_SHADE.get(e.reason, "0.7"), alpha=0.35,
                      lw=0, label=None if e.reason in seen or a is av else e.reason)
        seen.add(e.reason)
    ax.set_ylabel("slip ratio [-] (Eq. 3)")
    av.set_ylabel("speed [m/s]")
    av.set_xlabel(f"t [s] since {t0:.3f} s")
    for a in (ax, av):
        a.grid(True, alpha=0.3)
        a.legend(fontsize=7, ncol=4, loc="best")
    fig.suptitle(title or Path(run.path).name)
    fig.tight_layout()
    p = Path(out)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p


def slip_series(res: OfflineSlip) -> Series:
    """The kept slip samples as a Series (NaN where excluded), for the run plots."""
    return Series(res.t, np.where(res.kept, res.slip, np.nan))
