"""The live soil estimate against ``bag soil`` and across a soil change (issue 30's goals
"live agrees with offline on the same bag" and "after a soil change mid-run it converges
again within 3 m"; docs/soil.md).

:func:`replay` feeds a bag's ``/odom`` and ``/joint_states`` records, in the order they
were logged, through what the ``soil_estimator`` node runs between its subscriptions and
its publishers: the same converters of the serialized messages
(:func:`slipctl.ros.convert.odometry`, :func:`~slipctl.ros.convert.joint_arrays`), its
:class:`~slipctl.core.control.slip_tracking.SlipTracker` and
:class:`~slipctl.core.soil.tracking.SoilTracker`, and a fit every ``period`` seconds of
the bag's stamps (the node: every second of wall time).  What it leaves out is the
transport (and the node's worker thread: here the fit is synchronous).

The soil change: the bags of two runs on two soils, the second's stamps moved to follow
the first's, as one drive; the simulator's soil is one per run.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from slipctl.core.control.slip_estimation import SlipEstimate, SlipEstimatorParams
from slipctl.core.control.slip_tracking import SlipTracker, SlipTracking
from slipctl.core.errors import Problem
from slipctl.core.inputs.odometry import OdomSample
from slipctl.core.inputs.plausibility import InputLimits
from slipctl.core.rover.driven import DrivenRover
from slipctl.core.rover.rover_file import RoverModel
from slipctl.core.soil.live import (
    LIVE_SLIP_CELL,
    LiveEstimate,
    LiveSettings,
    LiveSoilEstimator,
    rover_loads,
    wheel_torque_limit,
)
from slipctl.core.soil.tracking import SoilTracker, TrackingSettings

#: (names, position, velocity, effort, stamp [s]) of one JointState.
Joints = tuple[tuple[str, ...], Sequence[float], Sequence[float], Sequence[float], float]


@dataclass(frozen=True)
class Segment:
    """One bag of a replayed drive and the soil it was recorded on (``truth``: phi [rad],
    K [m], ...)."""

    bag: Path
    truth: dict[str, float]


def recorded_segments(out: Path, names: Sequence[str], reuse: bool,
                      with_c: bool = False) -> list[Segment]:
    """The study cases ``names`` as the segments of one drive: each case's bag in
    ``out`` (recorded unless ``reuse`` finds it) and its true soil (phi [rad], K [m];
    with ``with_c`` also c [Pa])."""
    from slipctl.core.rover.rover_file import default_rover
    from slipctl.experiments.studies.soil_id import CASES, record, truth_soil

    soil = default_rover().soil
    segs = []
    for name in names:
        truth = truth_soil(soil, CASES[name])
        bag = out / f"soil_id_{name}.mcap"
        if not (reuse and bag.exists()):
            record(CASES[name], truth, bag)
        values = {"phi": truth.phi, "K": truth.K}
        if with_c:
            values["c"] = truth.c
        segs.append(Segment(bag, values))
    return segs


def bag_inputs(bag: Path, noise: float, rng: np.random.Generator, wheels: Sequence[str],
               shift: float = 0.0) -> Iterator[OdomSample | Joints]:
    """The odometry samples and joint states of ``bag`` in log order, stamps moved by
    ``shift`` [s], the wheels' efforts with ``noise`` relative Gaussian noise."""
    from slipctl.bag.container.reader import BagReader
    from slipctl.ros import topics
    from slipctl.ros.cdr import JointStateReader
    from slipctl.ros.convert import joint_arrays, odometry

    reader_js = JointStateReader()
    with BagReader(bag) as r:
        for m in r.messages([topics.ODOM, topics.JOINT_STATES]):
            if m.channel.topic == topics.ODOM:
                o = odometry(bytes(m.data))
                yield replace(o, stamp=o.stamp + shift,
                              stamp_ns=o.stamp_ns + round(shift * 1e9))
                continue
            names, pos, vel, eff, stamp = joint_arrays(bytes(m.data), reader_js)
            e = np.asarray(eff, float).copy()
            if e.size:
                for i, n in enumerate(names):
                    if n in wheels:
                        e[i] *= 1.0 + noise * rng.standard_normal()
            yield names, pos, vel, e.tolist(), stamp + shift


def replay(segments: Sequence[Segment], rover: RoverModel, settings: LiveSettings,  # noqa: PLR0913
           noise: float = 0.03, period: float = 2.0, seed: int = 1,
           tracking: TrackingSettings | None = None,
           out: dict[str, Any] | None = None,
           each: Callable[[OdomSample, SlipEstimate, SoilTracker], None] | None = None
           ) -> list[dict[str, Any]]:
    """The live estimates of the drive of ``segments`` (one after the other), one row
    every ``period`` s of stamps and one at the end: time, distance, segment, status and
    phi, K against the segment's truth; ``out`` (given) receives the ``estimator``;
    ``each(odometry, slip estimate, tracker)`` is called after every slip estimate the
    tracker took."""
    driven = DrivenRover.from_model(rover)
    joints = driven.wheel_joints
    from slipctl.ros.timeouts import RESTART_GAP

    d = SlipEstimatorParams(r_s=driven.r_s)       # the node's defaults
    slips = SlipTracker(driven, SlipTracking(
        tau=d.tau, v_min=d.v_min, sync_tolerance=0.02,
        rate_window=0.1, restart_gap=RESTART_GAP), InputLimits(), 1.0)
    fs = replace(settings.fit, saturation_torque=wheel_torque_limit(rover))
    est = LiveSoilEstimator(rover.wheel, rover.soil, rover_loads(rover, LIVE_SLIP_CELL), joints,
                            replace(settings, fit=fs), rover)
    tracker = SoilTracker(est, tracking)
    if out is not None:
        out["estimator"] = est
    rng = np.random.default_rng(seed)
    trace: list[tuple[float, float]] = [] if out is None else out.setdefault("trace", [])
    rows: list[dict[str, Any]] = []
    changes: list[float] = []                # distances [m] at which a change was seen
    last_est = est.estimate()
    shift, next_fit, change_at = 0.0, -math.inf, 0.0
    for k, seg in enumerate(segments):
        last = shift
        change_at = tracker.distance
        for item in bag_inputs(seg.bag, noise, rng, joints, shift):
            if isinstance(item, OdomSample):
                got = slips.add_odometry(item)
                last = max(last, item.stamp)
            else:
                est.add_joints(item[0], item[1], item[2], item[4])
                got = slips.add_joints(*item)
            for e in got:
                odom = slips.last_odometry
                if isinstance(e, Problem) or odom is None:
                    continue
                effort = slips.joints.pick(joints, "effort", odom.stamp, 0.02).values
                tracker.add(odom.stamp, odom.R, odom.v_body, e.slip, e.surface_speed,
                            e.valid, effort, odom.w_body)
                if out is not None:
                    trace.append((odom.stamp, tracker.distance))
                if each is not None:
                    each(odom, e, tracker)
                if odom.stamp >= next_fit:
                    next_fit = odom.stamp + period
                    if tracker.after_change(last_est) is not last_est:
                        changes.append(tracker.distance)
                    last_est = est.estimate()
                    rows.append(_row(last_est, odom.stamp, tracker.distance,
                                     tracker.distance - change_at, k, seg.truth))
                    rows[-1]["rough_spread"] = getattr(est, "rough", None)
        shift = last + 1.0
    if rows and rows[-1]["t"] < last:
        rows.append(_row(est.estimate(), last, tracker.distance,
                         tracker.distance - change_at, len(segments) - 1, segments[-1].truth))
    for r in rows:
        r["changes_seen"] = [c for c in changes if c <= r["distance"]]
    return rows


def _row(e: LiveEstimate, t: float, distance: float, since: float, segment: int,
         truth: dict[str, float]) -> dict[str, Any]:
    row: dict[str, Any] = {"t": t, "distance": distance, "since_change": since,
                           "segment": segment, "status": e.status, "message": e.message,
                           "instants": e.instants,
                           "torque_rms_relative": None if e.fit is None
                           else e.fit.torque_rms_relative}
    for n in [q for q in ("phi", "K", "c") if q in truth]:
        p = None if e.fit is None else e.fit.parameters[n]
        ok = bool(e.identified and p is not None and p.identified)
        row[n] = {"value": p.value if ok and p else None, "std": p.std if ok and p else None,
                  "identified": ok, "true": truth[n],
                  "error_relative": (p.value - truth[n]) / truth[n] if ok and p else None}
    return row


def converged_since(rows: list[dict[str, Any]], segment: int, goals: dict[str, float]
                    ) -> float | None:
    """The distance [m] into ``segment`` from which phi and K are identified within the
    goals in every later row of it (None: never)."""
    from slipctl.experiments.studies.soil_id import converged_at

    return converged_at([r for r in rows if r["segment"] == segment], goals, "since_change")


def _fit_row(fit: Any, truth: dict[str, float]) -> dict[str, Any]:
    """phi, K (value, std, error against ``truth``), torque RMS and what was identified
    of a SoilFit."""
    row: dict[str, Any] = {"torque_rms_relative": fit.torque_rms_relative,
                           "identified": list(fit.identified()), "message": fit.message}
    for n in ("phi", "K"):
        p = fit.parameters[n]
        row[n] = {"value": p.value, "std": p.std, "identified": p.identified,
                  "true": truth[n], "error_relative": (p.value - truth[n]) / truth[n]}
    return row


def rough_agreement(bag: Path, rover: RoverModel, truth: dict[str, float], noise: float,
                    window_distance: float, period: float = 5.0) -> dict[str, Any]:
    """Live against ``bag soil`` on a rough-ground bag: the live estimates with the
    node's ``window_distance`` [m] over the drive; the live estimate of the whole run
    (its window the whole drive, as ``bag soil``'s) and ``bag soil``'s, and their chain
    slips at the same instants (the live instants' odometry stamps matched to ``bag
    soil``'s joint stamps within 3 ms; RMS of the difference over the wheel samples
    both keep)."""
    from slipctl.experiments.studies.soil_id import identify_bag

    seg = [Segment(bag, truth)]
    rows = replay(seg, rover, live_settings(window_distance), noise, period)
    held: dict[str, Any] = {}
    whole = replay(seg, rover, live_settings(1e4), noise, 1e9, out=held)
    est: LiveSoilEstimator = held["estimator"]
    window = est.window_samples()
    rough = None if window is None else est.rough_drive(window)
    data, ident = identify_bag(bag, noise)
    apart, matched = math.nan, 0
    if rough is not None and getattr(window, "motion", None) is not None:
        t_live = window.motion.t                         # type: ignore[union-attr]
        t_off = data.slip.t
        j = np.clip(np.searchsorted(t_off, t_live), 1, len(t_off) - 1)
        j = np.where(np.abs(t_off[j - 1] - t_live) < np.abs(t_off[j] - t_live), j - 1, j)
        both = rough.kept & data.drive.kept[j] & (np.abs(t_off[j] - t_live) < 3e-3)[:, None]
        matched = int(np.count_nonzero(both))
        if matched:
            d = rough.slip[both] - data.drive.slip[j][both]
            apart = float(np.sqrt(np.mean(d ** 2)))
    fit = est.estimate_of(window).fit
    first = next((r for r in rows if r["status"] == "identified"), None)
    return {"bag": str(bag), "window_distance": window_distance, "live": rows,
            "identified_from_m": None if first is None else first["distance"],
            "whole": None if fit is None else _fit_row(fit, truth),
            "whole_distance_m": whole[-1]["distance"], "whole_instants": whole[-1]["instants"],
            "offline": _fit_row(ident.fit, truth), "slips_rms_apart": apart,
            "matched_wheel_samples": matched,
            "live_kept": 0 if rough is None else int(np.count_nonzero(rough.kept)),
            "offline_kept": int(np.count_nonzero(data.drive.kept))}


def patch_rows(rows: list[dict[str, Any]], trace: Sequence[tuple[float, float]],
               crossings: tuple[float | None, float | None], truth: dict[str, float]
               ) -> tuple[list[dict[str, Any]], float, float]:
    """The rows of a one-bag drive whose soil changes (a patch case): from the distance
    at which the first wheel stood on the new soil (``crossings``' first stamp [s], its
    distance from ``trace``'s (stamp, distance) pairs) the rows are segment 1, their
    ``since_change`` counted from there and their errors against ``truth``, the new
    soil; also (that distance, the last wheel's) [m]."""
    t, dist = np.array(trace, float).T
    first, last = crossings
    if first is None:
        return rows, math.nan, math.nan
    d1 = float(np.interp(first, t, dist))
    d2 = float(np.interp(last, t, dist)) if last is not None else math.nan
    for r in rows:
        if r["distance"] < d1:
            continue
        r["segment"], r["since_change"] = 1, r["distance"] - d1
        for n, v in truth.items():
            p = r[n]
            p["true"] = v
            if p["value"] is not None:
                p["error_relative"] = (p["value"] - v) / v
    return rows, d1, d2


def converged_all(rows: list[dict[str, Any]], goals: dict[str, float], segment: int = 1
                  ) -> float | None:
    """The distance after the change [m] from which phi and K are identified within the
    goals and the torque RMS within its goal in every later row of ``segment`` (1: the
    new soil; 0 of a one-soil drive: from its start) (None: never)."""
    new = [r for r in rows if r["segment"] == segment]

    def good(r: dict[str, Any]) -> bool:
        tq = r["torque_rms_relative"]
        return (tq is not None and tq < goals["torque"] and r["status"] == "identified"
                and all(r[n]["identified"] and abs(r[n]["error_relative"]) < goals[n]
                        for n in ("phi", "K")))

    for i, r in enumerate(new):
        if all(good(q) for q in new[i:]):
            return float(r["since_change"])
    return None


def _change_drive(out: Path, noise: float, window_distance: float, reuse: bool, seed: int,
                  period: float, joined: bool, case: str = "rough_patch"
                  ) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The live rows of a soil change for one noise seed and what the drive is:
    ``joined`` the ``rough`` and ``rough_b`` bags one after the other, else the one
    drive of the patch ``case`` (``rough_patch``: its soil changing at x = 5 m in the
    simulator; ``slope_patch``: at x = 2 m on the climb)."""
    from slipctl.core.rover.rover_file import default_rover
    from slipctl.experiments.studies.soil_id import CASES, soil_crossings, truth_soil

    rover = default_rover()
    settings = live_settings(window_distance)
    if joined:
        segs = recorded_segments(out, ("rough", "rough_b"), reuse, with_c=True)
        rows = replay(segs, rover, settings, noise, period, seed)
        return rows, {"drive": "rough, rough_b (two bags joined)",
                      "truth": [s.truth for s in segs]}
    seg = recorded_segments(out, (case,), reuse, with_c=True)[0]
    b = truth_soil(rover.soil, CASES[str(CASES[case].patch)])
    new = {"phi": b.phi, "K": b.K, "c": b.c}
    held: dict[str, Any] = {}
    rows = replay([seg], rover, settings, noise, period, seed, out=held)
    crossings = soil_crossings(seg.bag)
    rows, d1, d2 = patch_rows(rows, held["trace"], crossings, new)
    for r in rows:
        r["changes_seen"] = list(r["changes_seen"])
    return rows, {"drive": f"{case} (one drive on {CASES[case].terrain}, the soil "
                           f"changing at x = {CASES[case].patch_x:g} m)",
                  "truth": [seg.truth, new], "first_wheel_at_m": d1, "last_wheel_at_m": d2,
                  "crossing_stamps": crossings}


def rough_change(out: Path, noise: float, window_distance: float, reuse: bool,  # noqa: PLR0913
                 seeds: Sequence[int] = (1, 2, 3), period: float = 5.0,
                 at: float = 3.0, joined: bool = False, case: str = "rough_patch"
                 ) -> dict[str, Any]:
    """A soil change, replayed once per noise seed: the drive of the patch ``case``
    (``rough_patch``: one run on rough ground whose soil changes at x = 5 m;
    ``slope_patch``: the climb, at x = 2 m; ``joined``: the ``rough`` then ``rough_b``
    bags as one drive), recorded unless ``reuse`` finds its bags in ``out``:
    where the change was seen, the distance after it [m] from which phi and K (and
    the torque) are within the goals, the first estimate identified again and the first
    at least ``at`` m after the change (phi, K, c against the new soil, torque RMS).
    The change is at the first wheel's crossing of the boundary (the one drive)."""
    from slipctl.experiments.studies.soil_id import GOALS

    runs = []
    what: dict[str, Any] = {}
    for seed in seeds:
        rows, what = _change_drive(out, noise, window_distance, reuse, seed, period, joined,
                                   case)
        new = [r for r in rows if r["segment"] == 1]
        start = new[0]["distance"] - new[0]["since_change"] if new else math.nan
        first = next((r for r in new if r["status"] == "identified"
                      and r["phi"]["identified"] and r["K"]["identified"]), None)
        near = next((r for r in new if r["since_change"] >= at), new[-1] if new else None)
        runs.append({"seed": seed, "rows": rows, "change_at_m": start,
                     "seen_after_m": [c - start for c in rows[-1]["changes_seen"]
                                      if c > start - 1e-9] if rows else [],
                     "false_changes": [c for c in rows[-1]["changes_seen"]
                                       if c < start - 1e-9] if rows else [],
                     "converged_after_m": converged_since(rows, 1, GOALS),
                     "all_goals_after_m": converged_all(rows, GOALS),
                     "first_identified": first, "at": near})
    return {"noise": noise, "window_distance": window_distance, "at_m": at,
            "period_s": period, **what, "runs": runs}


def fresh_drive(out: Path, case: str, noise: float, window_distance: float, reuse: bool,
                seeds: Sequence[int] = (1, 2, 3), period: float = 2.5) -> dict[str, Any]:
    """The live estimate from the start of the one-soil ``case``'s drive (recorded unless
    ``reuse`` finds its bag in ``out``), once per noise seed: the distance [m] from which
    phi and K (and the torque) are within the goals at every later estimate, and the
    estimates (the check that a soil is identifiable before it is a change's new soil)."""
    from slipctl.core.rover.rover_file import default_rover
    from slipctl.experiments.studies.soil_id import GOALS

    seg = recorded_segments(out, (case,), reuse, with_c=True)[0]
    runs = []
    for seed in seeds:
        rows = replay([seg], default_rover(), live_settings(window_distance), noise, period,
                      seed)
        first = next((r for r in rows if r["status"] == "identified"
                      and r["phi"]["identified"] and r["K"]["identified"]), None)
        runs.append({"seed": seed, "rows": rows,
                     "identified_from_m": None if first is None else first["distance"],
                     "converged_at_m": converged_since(rows, 0, GOALS),
                     "all_goals_at_m": converged_all(rows, GOALS, 0)})
    return {"case": case, "noise": noise, "window_distance": window_distance,
            "period_s": period, "truth": seg.truth, "runs": runs}


def fresh_table(d: dict[str, Any]) -> str:
    """The Markdown table of :func:`fresh_drive`: per seed and estimate, phi, K, torque."""
    def pct(p: dict[str, Any]) -> str:
        return f"{100 * p['error_relative']:+.1f} %" if p["identified"] else "-"

    def at(v: float | None) -> str:
        return "never" if v is None else f"{v:.2f} m"

    lines = [f"Fresh drive, case {d['case']}, live, {100 * d['noise']:g} % effort noise, "
             f"window {d['window_distance']:g} m, a fit every {d['period_s']:g} s", ""]
    for r in d["runs"]:
        lines += [f"- seed {r['seed']}: identified from {at(r['identified_from_m'])}; phi, K "
                  f"within the goals from {at(r['converged_at_m'])}; phi, K and torque from "
                  f"{at(r['all_goals_at_m'])}"]
    lines += ["", "| seed | m | status | phi | K | torque RMS |", "|---|---|---|---|---|---|"]
    for r in d["runs"]:
        for q in r["rows"]:
            tq = q["torque_rms_relative"]
            lines.append(f"| {r['seed']} | {q['distance']:.2f} | {q['status']} | "
                         f"{pct(q['phi'])} | {pct(q['K'])} | "
                         + ("-" if tq is None else f"{100 * tq:.1f} %") + " |")
    return "\n".join(lines)


def rough_change_table(d: dict[str, Any]) -> str:
    """The Markdown table of :func:`rough_change`."""
    def cell(r: dict[str, Any] | None, n: str) -> str:
        if r is None:
            return "-"
        p = r[n]
        return f"{100 * p['error_relative']:+.1f} %" if p["identified"] else "not identified"

    def tq(r: dict[str, Any] | None) -> str:
        v = None if r is None else r["torque_rms_relative"]
        return "-" if v is None else f"{100 * v:.1f} %"

    drive = d.get("drive", "rough, rough_b (two bags joined)")
    lines = [f"Soil change: {drive}, live, "
             f"{100 * d['noise']:g} % effort noise, window {d['window_distance']:g} m, "
             f"a fit every {d.get('period_s', 5.0):g} s", ""]
    if "first_wheel_at_m" in d:
        lines += [f"The first wheel on the new soil at {d['first_wheel_at_m']:.2f} m driven, "
                  f"the last at {d['last_wheel_at_m']:.2f} m (the simulator's "
                  "/sim/soil_region); distances after the change from the first.", ""]
    lines += ["| seed | change at | seen after | false changes | phi, K within goals "
              "after | phi, K, torque within goals after | "
              "identified again after | phi | K | c | torque RMS | at (m after) | phi | K "
              "| c | torque RMS |", "|" + "---|" * 16]
    for r in d["runs"]:
        f, a = r["first_identified"], r["at"]
        conv, every = r["converged_after_m"], r.get("all_goals_after_m")
        lines.append(
            f"| {r['seed']} | {r['change_at_m']:.2f} m | "
            + (", ".join(f"{x:.2f} m" for x in r["seen_after_m"]) or "-") + " | "
            + (", ".join(f"{x:.2f} m" for x in r["false_changes"]) or "-") + " | "
            + ("never" if conv is None else f"{conv:.2f} m") + " | "
            + ("never" if every is None else f"{every:.2f} m") + " | "
            + ("never" if f is None else f"{f['since_change']:.2f} m") + " | "
            + " | ".join(cell(f, n) for n in ("phi", "K", "c")) + f" | {tq(f)} | "
            + ("-" if a is None else f"{a['since_change']:.2f} m ({a['status']})") + " | "
            + " | ".join(cell(a, n) for n in ("phi", "K", "c")) + f" | {tq(a)} |")
    return "\n".join(lines)


def live_settings(window_distance: float) -> LiveSettings:
    """The node's defaults with ``window_distance`` [m]."""
    return LiveSettings(window_distance=window_distance)


def study_live(out: Path, noise: float, window_distance: float, reuse: bool,
               period: float = 5.0) -> dict[str, Any]:
    """The two goals on the ``slope`` and ``slope_b`` bags (recorded unless ``reuse``
    finds them in ``out``): the live estimate of ``slope`` against its ``bag soil``, and
    ``slope`` then ``slope_b`` as one drive."""
    from slipctl.core.rover.rover_file import default_rover
    from slipctl.experiments.studies.soil_id import (
        CASES,
        GOALS,
        identify_bag,
        record,
        truth_soil,
    )

    rover = default_rover()
    segs = recorded_segments(out, ("slope", "slope_b"), reuse)
    settings = live_settings(window_distance)
    same = replay(segs[:1], rover, settings, noise, period)
    _, ident = identify_bag(segs[0].bag, noise)
    offline = {n: {"value": ident.fit.parameters[n].value,
                   "std": ident.fit.parameters[n].std,
                   "identified": ident.fit.parameters[n].identified} for n in ("phi", "K")}
    change = replay(segs, rover, settings, noise, period)
    rough_truth = truth_soil(rover.soil, CASES["rough"])
    rough_bag = out / "soil_id_rough.mcap"
    if not (reuse and rough_bag.exists()):
        record(CASES["rough"], rough_truth, rough_bag)
    rough = rough_agreement(rough_bag, rover, {"phi": rough_truth.phi, "K": rough_truth.K},
                            noise, window_distance, period)
    return {"noise": noise, "rough": rough, "window_distance": window_distance,
            "truth": [s.truth for s in segs],
            "offline": offline, "offline_torque_rms": ident.fit.torque_rms_relative,
            "live": same, "live_converged_at_m": converged_since(same, 0, GOALS),
            "change": change, "change_converged_after_m": converged_since(change, 1, GOALS),
            "change_at_m": next((r["distance"] - r["since_change"] for r in change
                                 if r["segment"] == 1), None)}


def live_table(d: dict[str, Any]) -> str:
    """The Markdown table of the two goals."""
    last = d["live"][-1]
    lines = [f"Live soil estimate (soil_estimator's logic over the bags), "
             f"{100 * d['noise']:g} % effort noise, window {d['window_distance']:g} m",
             "", "| drive | parameter | true | live | live std | bag soil | bag soil std |",
             "|---|---|---|---|---|---|---|"]
    for n in ("phi", "K"):
        lv, off = last[n], d["offline"][n]
        shown = f"{lv['value']:.4g}" if lv["identified"] else "not identified"
        lines.append(f"| slope, end ({last['distance']:.1f} m) | {n} | {lv['true']:.4g} | "
                     f"{shown} | " + (f"{lv['std']:.2g}" if lv["identified"] else "-")
                     + f" | {off['value']:.4g} | {off['std']:.2g} |")
    conv = d["live_converged_at_m"]
    after = d["change_converged_after_m"]
    lines += ["", "- live on slope: phi and K within the goals from "
              + (f"{conv:.1f} m" if conv is not None else "- (never)"),
              f"- soil change at {d['change_at_m'] or 0.0:.1f} m (slope -> slope_b): "
              "phi and K within the goals of the new soil from "
              + (f"{after:.1f} m after the change" if after is not None else "- (never)")]
    seen = d["change"][-1].get("changes_seen", [])
    lines.append("- change seen at " + (", ".join(f"{c:.2f} m" for c in seen) or "-"))
    first = next((r for r in d["change"] if r["segment"] == 1 and r["phi"]["identified"]
                  and r["K"]["identified"]), None)
    if first is not None:
        lines.append(f"- identified again {first['since_change']:.2f} m after the change: "
                     f"phi {100 * first['phi']['error_relative']:+.1f} %, "
                     f"K {100 * first['K']['error_relative']:+.1f} %")
    lines += _rough_lines(d["rough"]) if d.get("rough") else []
    return "\n".join(lines)


def _rough_lines(r: dict[str, Any]) -> list[str]:
    """The rough-ground comparison's table (:func:`rough_agreement`)."""
    def cell(p: dict[str, Any]) -> str:
        return (f"{p['value']:.4g} +- {p['std']:.2g} ({100 * p['error_relative']:+.1f} %)"
                if p["identified"] else "not identified")

    last = r["live"][-1]
    out = ["", f"Rough ground ({Path(r['bag']).name}): live against bag soil", "",
           "| estimate | phi | K | torque RMS | identified |", "|---|---|---|---|---|"]
    for name, f in ((f"live, whole run ({r['whole_distance_m']:.1f} m, "
                     f"{r['whole_instants']} instants)", r["whole"]),
                    ("bag soil (same bag, same noise)", r["offline"])):
        if f is not None:
            out.append(f"| {name} | {cell(f['phi'])} | {cell(f['K'])} | "
                       f"{100 * f['torque_rms_relative']:.1f} % | {', '.join(f['identified'])} |")
    shown = {n: (f"{last[n]['value']:.4g} ({100 * last[n]['error_relative']:+.1f} %)"
                 if last[n]["identified"] else "not identified") for n in ("phi", "K")}
    tq = last["torque_rms_relative"]
    out.append(f"| live, {r['window_distance']:g} m window, end ({last['distance']:.1f} m) | "
               f"{shown['phi']} | {shown['K']} | "
               + ("-" if tq is None else f"{100 * tq:.1f} %") + f" | {last['status']} |")
    frm = r["identified_from_m"]
    out += ["", f"- {r['window_distance']:g} m window: identified from "
            + (f"{frm:.2f} m" if frm is not None else "- (never)"),
            f"- chain slips, live against bag soil: {r['slips_rms_apart']:.4f} RMS apart over "
            f"{r['matched_wheel_samples']} wheel samples both keep (kept: live "
            f"{r['live_kept']}, bag soil {r['offline_kept']})"]
    return out


def live_plot(d: dict[str, Any], png: Path) -> Path:
    """phi and K live against true over distance, across the soil change."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    rows = d["change"]
    dist = np.array([r["distance"] for r in rows])
    for ax, n, unit, scale in ((axes[0], "phi", "deg", math.degrees(1.0)),
                               (axes[1], "K", "mm", 1e3)):
        ok = np.array([r[n]["identified"] for r in rows])
        v = np.array([r[n]["value"] if r[n]["identified"] else np.nan for r in rows]) * scale
        sd = np.array([r[n]["std"] if r[n]["identified"] else np.nan for r in rows]) * scale
        true = np.array([r[n]["true"] for r in rows]) * scale
        ax.errorbar(dist[ok], v[ok], sd[ok], fmt="o", ms=3, label="live (1 std)")
        ax.plot(dist[~ok], np.full((~ok).sum(), np.nanmin(true)), "x", color="grey",
                label="not identifiable yet")
        ax.step(dist, true, "k--", where="pre", label="true")
        if d["change_at_m"] is not None:
            ax.axvline(d["change_at_m"], color="r", lw=0.8, label="soil change")
        ax.set_xlabel("distance driven [m]")
        ax.set_ylabel(f"{n} [{unit}]")
        ax.legend(fontsize=8)
    from slipctl.experiments.studies.soil_id import saved_figure

    return saved_figure(fig, png)


def rough_change_plot(d: dict[str, Any], png: Path) -> Path:
    """phi, K and the torque RMS live against true over distance, one line per seed,
    across the rough-ground soil change (:func:`rough_change`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(14, 3.8))
    for run in d["runs"]:
        rows = run["rows"]
        dist = np.array([r["distance"] for r in rows])
        for ax, n, scale in ((axes[0], "phi", math.degrees(1.0)), (axes[1], "K", 1e3)):
            v = np.array([r[n]["value"] if r[n]["identified"] else np.nan
                          for r in rows], float) * scale
            ax.plot(dist, v, "o-", ms=3, label=f"live, seed {run['seed']}")
        tq = np.array([np.nan if r["torque_rms_relative"] is None
                       or r["status"] != "identified" else 100 * r["torque_rms_relative"]
                       for r in rows], float)
        axes[2].plot(dist, tq, "o-", ms=3, label=f"seed {run['seed']}")
    rows = d["runs"][0]["rows"] if d["runs"] else []
    start = d["runs"][0]["change_at_m"] if d["runs"] else math.nan
    end = max((r["distance"] for r in rows), default=0.0)
    for ax, n, unit, scale in ((axes[0], "phi", "deg", math.degrees(1.0)),
                               (axes[1], "K", "mm", 1e3)):
        goal = 0.05 if n == "phi" else 0.15
        # the truth by segment, the change at the first wheel's crossing
        for seg, lo, hi in ((0, 0.0, start), (1, start, end)):
            true = next((r[n]["true"] * scale for r in rows if r["segment"] == seg), None)
            if true is None or not hi > lo:
                continue
            ax.plot([lo, hi], [true, true], "k--", label="true" if seg == 0 else None)
            ax.fill_between([lo, hi], true * (1 - goal), true * (1 + goal), color="k",
                            alpha=0.1, label="goal" if seg == 0 else None)
        ax.set_ylabel(f"{n} [{unit}] (identified only)")
    axes[2].axhline(5.0, color="k", ls="--", label="goal")
    axes[2].set_ylabel("torque RMS [%] (identified only)")
    for ax in axes:
        if math.isfinite(start):
            ax.axvline(start, color="r", lw=0.8, label="soil change")
            ax.axvline(start + 3.0, color="r", lw=0.8, ls=":", label="3 m after")
        ax.set_xlabel("distance driven [m]")
        ax.legend(fontsize=7)
    from slipctl.experiments.studies.soil_id import saved_figure

    return saved_figure(fig, png)
