"""Soil identification against a known soil (issue 30's goals; docs/soil.md).

Each case records one closed-loop run of El-Dorado II (``RATIO``: a fixed front/rear
wheel-speed ratio, so the axles slip differently) on a soil that is not a preset: the
default rover file's soil with phi, K, c and k changed (:data:`CASES`), given to the
simulator inline in a copy of the rover file (``slipctl experiment run --rover``).  The
bag is identified by ``bag soil``'s pipeline with the shipped rover file (its soil the
prior) and ``noise`` relative Gaussian noise on every effort; then refitted on the first
d metres for growing d (identified against true over distance).  The report: a table,
``soil_id.png`` and ``soil_id.json`` under ``out``.
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from slipctl.core.rover.params import SoilParams

#: Goals of issue 30 (relative errors) and the parameters they concern.
GOALS = {"phi": 0.05, "K": 0.15, "torque": 0.05}
REPORTED = ("phi", "K", "c", "k")


@dataclass(frozen=True)
class Case:
    """One run: terrain, RATIO ratio, end x [m], and the truth as factors on the prior
    (``phi``, ``K``, ``k``: times; ``c``: the value [Pa])."""

    terrain: str
    ratio: float
    x_end: float
    phi: float
    K: float
    k: float
    c: float
    what: str
    #: past this x [m] (the contact points', along the track) the ground is on the soil
    #: of the case ``patch`` (the simulator's ``soil_patches``); None: one soil
    patch_x: float | None = None
    patch: str | None = None
    t_limit: float = 60.0


#: The truth topic of the soil under each wheel, recorded with the patch cases.
SOIL_REGION_TOPIC = "/sim/soil_region"

CASES = {
    "slope": Case("slope_12", 1.5, 4.5, 0.9, 1.4, 1.3, 1200.0,
                  "12 deg slope after a 0.6 m run-up: four slips, loads varying 65 %"),
    "rough": Case("random_rough", 1.4, 5.0, 0.9, 1.4, 1.3, 1200.0,
                  "random rough ground: slips and loads vary under single wheels"),
    "flat": Case("flat", 1.0, 3.0, 1.12, 0.7, 1.0, 500.0,
                 "flat ground at one constant slip: no excitation"),
    "slope_b": Case("slope_12", 1.5, 4.5, 1.12, 0.7, 1.0, 500.0,
                    "the slope on the flat case's soil: the live study's soil after a change"),
    "rough_b": Case("random_rough", 1.4, 5.0, 1.12, 0.7, 1.0, 500.0,
                    "rough ground on the flat case's soil: the live study's rough soil "
                    "change (rough then rough_b)"),
    "rough_patch": Case("random_rough_long", 1.4, 10.0, 0.9, 1.4, 1.3, 1200.0,
                        "one drive over rough ground, the soil changing at x = 5 m from "
                        "rough's to rough_b's: the live study's rough soil change",
                        patch_x=5.0, patch="rough_b", t_limit=100.0),
    "rough_patch_rev": Case("random_rough_long", 1.4, 10.0, 1.12, 0.7, 1.0, 500.0,
                            "rough_patch reversed: rough_b's soil up to x = 5 m, then "
                            "rough's (the soil a fresh rough drive identifies in 1.5 m)",
                            patch_x=5.0, patch="rough", t_limit=100.0),
    "rough_c": Case("random_rough_long", 1.4, 5.0, 0.8, 2.0, 1.3, 1600.0,
                    "the long rough ground's first 5 m on a third soil (lower friction, "
                    "larger K, more cohesion than rough's): its fresh identification"),
    "rough_patch_c": Case("random_rough_long", 1.4, 10.0, 0.9, 1.4, 1.3, 1200.0,
                          "one drive over rough ground, the soil changing at x = 5 m from "
                          "rough's to rough_c's", patch_x=5.0, patch="rough_c",
                          t_limit=100.0),
    "slope_patch": Case("slope_12", 1.5, 6.5, 0.9, 1.4, 1.3, 1200.0,
                        "one climb of the 12 deg slope, the soil changing at x = 2 m from "
                        "slope's to slope_b's: the live study's slope soil change",
                        patch_x=2.0, patch="slope_b", t_limit=150.0),
}
#: The cases ``experiment soil`` runs unless told.
DEFAULT_CASES = ("slope", "rough", "flat")


def truth_soil(prior: SoilParams, case: Case) -> SoilParams:
    """The case's true soil (k_c and k_phi scaled together by ``case.k``)."""
    return replace(prior, name="truth", phi=prior.phi * case.phi, K=prior.K * case.K,
                   k_c=prior.k_c * case.k, k_phi=prior.k_phi * case.k, c=case.c)


def truth_rover_file(folder: Path, soil: SoilParams) -> Path:
    """A copy of the default rover file with ``soil`` inline (its URDF by absolute path)."""
    from slipctl.core.rover.locate import default_rover_path

    src = default_rover_path().resolve()
    doc = yaml.safe_load(src.read_text())
    body = doc["rover"]
    body["urdf"] = str((src.parent / str(body["urdf"])).resolve())
    body["soil"] = {k: v for k, v in asdict(soil).items() if v is not None}
    out = folder / "truth_rover.yaml"
    out.write_text(f"# {src} on a test soil (slipctl experiment soil)\n"
                   + yaml.safe_dump(doc, sort_keys=False))
    return out


def patch_overrides(case: Case, prior: SoilParams) -> tuple[tuple[str, Any], ...]:
    """The run's overrides for a case with a soil patch: the simulator's
    ``soil_patches`` (the ``patch`` case's true soil from ``patch_x`` on) and the
    recorder's topics with :data:`SOIL_REGION_TOPIC`; none for one soil."""
    if case.patch is None or case.patch_x is None:
        return ()
    from slipctl.paths import config_dir

    soil = truth_soil(prior, CASES[case.patch])
    patches = [{"x_from": case.patch_x,
                "soil": {k: v for k, v in asdict(soil).items() if v is not None}}]
    doc = yaml.safe_load((config_dir() / "experiment.yaml").read_text())
    topics = list(doc["recorder"]["ros__parameters"]["topics"])
    return (("recorder.topics", (*topics, SOIL_REGION_TOPIC)),
            ("sim_bridge.soil_patches", yaml.safe_dump(patches, default_flow_style=True,
                                                       width=10000).strip()))


def record(case: Case, truth: SoilParams, bag: Path, quiet: bool = True) -> Any:
    """Record the case's run into ``bag``; the RunResult."""
    from slipctl.core.rover.rover_file import default_rover
    from slipctl.experiments.engine.runner import run_closed_loop, stderr_progress
    from slipctl.experiments.engine.spec import RunSpec

    with tempfile.TemporaryDirectory(prefix="slipctl-soil-id-") as tmp:
        rover = truth_rover_file(Path(tmp), truth)
        spec = RunSpec(terrain=case.terrain, method="RATIO", ratio=case.ratio,
                       x_end=case.x_end, t_limit=case.t_limit, rover=str(rover),
                       bag=str(bag), overrides=patch_overrides(case, default_rover().soil),
                       domain_id=int(os.environ.get("ROS_DOMAIN_ID", "0") or 0))
        return run_closed_loop(spec, progress=None if quiet else stderr_progress)


def soil_crossings(bag: Path) -> tuple[float | None, float | None]:
    """From a patch case's bag (:data:`SOIL_REGION_TOPIC`): the stamps [s] at which the
    first wheel and the last wheel stood on another soil than at the start (None: never)."""
    from slipctl.bag.container.reader import BagReader

    first = last = None
    start = None
    with BagReader(bag) as r:
        clock = 0.0                   # the period's stamp: /clock precedes its truth
        for m, msg in r.decoded(["/clock", SOIL_REGION_TOPIC]):
            if m.channel.topic == "/clock":
                clock = float(msg["clock"]["sec"]) + 1e-9 * float(msg["clock"]["nanosec"])
                continue
            region = np.asarray(msg["data"], float)
            if start is None:
                start = region.copy()
            moved = region != start
            if first is None and moved.any():
                first = clock
            if last is None and moved.all():
                last = clock
                break
    return first, last


def read_bag(bag: Path, chain: bool = True, **options: Any) -> tuple[Any, Any, Any]:
    """(the bag's run, its soil inputs, the rover) of ``bag`` by ``bag soil``'s pipeline
    with the shipped rover file; ``chain``: the joint chain's slips and loads where the
    ground is rough; ``options``: more of ``soil_inputs``'s keywords."""
    from slipctl.bag.analysis.signals import BagInputs, load_run
    from slipctl.bag.analysis.soil_id import (
        chain_motion,
        motion_attitude,
        soil_inputs,
        suspension_motion,
    )
    from slipctl.bag.container.reader import BagReader
    from slipctl.core.offline.wheel_slip import SlipSettings
    from slipctl.core.rover.rover_file import default_rover

    rover = default_rover()
    with BagReader(bag) as r:
        run = load_run(r, BagInputs())
        data = soil_inputs(run, rover, SlipSettings(), motion_attitude(r, run),
                           suspension=suspension_motion(r, run, rover),
                           chain=chain_motion(r, run, rover) if chain else None,
                           **options)
    return run, data, rover


def identify_bag(bag: Path, noise: float, seed: int = 1, terrain: str | None = None
                 ) -> tuple[Any, Any]:
    """(inputs with noisy efforts, Identification) of ``bag`` by ``bag soil``'s pipeline
    with the shipped rover file; ``terrain``: the terrain map ``bag soil --terrain``
    takes (None: none)."""
    from slipctl.bag.analysis.soil_id import identify_inputs
    from slipctl.core.terrain.heightfield import load_terrain

    options: dict[str, Any] = {} if terrain is None else {"terrain": load_terrain(terrain)}
    _, data, _ = read_bag(bag, **options)
    rng = np.random.default_rng(seed)
    t = data.drive.torque
    data = replace(data, drive=data.drive.with_torque(
        t * (1.0 + noise * rng.standard_normal(t.shape))))
    return data, identify_inputs(data)


def _row(fit: Any, truth: dict[str, float]) -> dict[str, Any]:
    row: dict[str, Any] = {"torque_rms_relative": fit.torque_rms_relative,
                           "message": fit.message}
    for n in REPORTED:
        p = fit.parameters[n]
        row[n] = {"value": p.value, "std": p.std, "identified": p.identified,
                  "true": truth[n], "error_relative": (p.value - truth[n]) / truth[n],
                  "reason": p.reason}
    return row


def over_distance(data: Any, truth: dict[str, float], step: float) -> list[dict[str, Any]]:
    """Fits on the first d metres, d = step, 2*step, ... [m]."""
    from slipctl.bag.analysis.soil_id import identify_inputs

    dr = data.drive
    rows = []
    for d in np.arange(step, float(np.nanmax(dr.distance)) + 1e-9, step):
        sub = replace(data, drive=dr.rows(dr.distance <= d))
        rows.append({"distance": float(d), **_row(identify_inputs(sub).fit, truth)})
    return rows


def converged_at(rows: list[dict[str, Any]], goals: dict[str, float] | None = None,
                 distance: str = "distance") -> float | None:
    """The first distance [m] (the rows' field ``distance``) from which phi and K are
    identified within ``goals`` (default :data:`GOALS`, relative) in every later row
    (None: never)."""
    limits = GOALS if goals is None else goals

    def good(r: dict[str, Any]) -> bool:
        return all(r[n]["identified"] and abs(r[n]["error_relative"]) < limits[n]
                   for n in ("phi", "K"))

    for i, r in enumerate(rows):
        if all(good(q) for q in rows[i:]):
            return float(r[distance])
    return None


def study_case(name: str, out: Path, noise: float, reuse: bool, step: float,
               terrain_map: bool = False) -> dict[str, Any]:
    """Record (or reuse) and identify one case; ``terrain_map``: with the case's terrain
    as ``bag soil --terrain``'s map."""
    from slipctl.core.rover.rover_file import default_rover

    case = CASES[name]
    prior = default_rover().soil
    truth = truth_soil(prior, case)
    wheel = default_rover().wheel
    t = {"phi": truth.phi, "K": truth.K, "c": truth.c,
         "k": truth.k_c / wheel.b + truth.k_phi}
    bag = out / f"soil_id_{name}.mcap"
    status = "reused"
    if not (reuse and bag.exists()):
        status = record(case, truth, bag).status
    data, ident = identify_bag(bag, noise, terrain=case.terrain if terrain_map else None)
    fit = ident.fit
    rows = over_distance(data, t, step) if name != "flat" else []
    return {"case": name, "terrain": case.terrain, "ratio": case.ratio, "what": case.what,
            "run": status, "bag": str(bag), "terrain_map": terrain_map,
            "distance_m": float(np.nanmax(data.drive.distance)),
            "distinct_slips": fit.excitation.distinct_slips,
            "slip_spread": fit.excitation.slip_spread,
            "load_spread": fit.excitation.load_spread, "load_rounds": ident.rounds,
            "final": _row(fit, t), "over_distance": rows, "converged_at_m": converged_at(rows)}


def table(results: list[dict[str, Any]], noise: float) -> str:
    """The Markdown table of identified against true."""
    lines = [f"Soil identification, El-Dorado II, RATIO runs, {100 * noise:g} % effort noise "
             "(goals: phi within 5 %, K within 15 %, torque within 5 % RMS)", "",
             "| case | terrain | m | slips | parameter | true | identified | std | error |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        f = r["final"]
        for n in REPORTED:
            p = f[n]
            val = f"{p['value']:.4g}" if p["identified"] else "not identified"
            lines.append(f"| {r['case']} | {r['terrain']} | {r['distance_m']:.1f} | "
                         f"{r['distinct_slips']} | {n} | {p['true']:.4g} | {val} | "
                         f"{p['std']:.2g} | "
                         + (f"{100 * p['error_relative']:+.1f} % |" if p["identified"]
                            else "- |"))
        conv = r["converged_at_m"]
        lines.append(f"| {r['case']} | | | | torque RMS | | "
                     f"{100 * f['torque_rms_relative']:.1f} % | | converged at "
                     + (f"{conv:.1f} m |" if conv is not None else "- |"))
    lines.append("")
    lines += [f"- {r['case']}: {r['final']['message']}" for r in results]
    return "\n".join(lines)


def plot(results: list[dict[str, Any]], png: Path) -> Path:
    """phi and K identified (1 std; hollow: not identified) against true over distance."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shown = [r for r in results if r["over_distance"]]
    fig, axes = plt.subplots(max(len(shown), 1), 2, figsize=(10, 3.4 * max(len(shown), 1)),
                             squeeze=False)
    for row, r in zip(axes, shown, strict=False):
        rows = r["over_distance"]
        d = np.array([q["distance"] for q in rows])
        for ax, n, unit, scale in ((row[0], "phi", "deg", math.degrees(1.0)),
                                   (row[1], "K", "mm", 1e3)):
            v = np.array([q[n]["value"] for q in rows]) * scale
            sd = np.array([q[n]["std"] for q in rows]) * scale
            ok = np.array([q[n]["identified"] for q in rows])
            if ok.any():
                ax.errorbar(d[ok], v[ok], sd[ok], fmt="o-", label="identified (1 std)")
            if (~ok).any():
                ax.plot(d[~ok], v[~ok], "o", mfc="none", color="grey",
                        label="not identified (prior)")
            ax.axhline(rows[0][n]["true"] * scale, color="k", ls="--", label="true")
            ax.set_xlabel("distance driven [m]")
            ax.set_ylabel(f"{n} [{unit}]")
            ax.set_title(f"{r['case']}: {r['terrain']}, RATIO {r['ratio']:g}")
            ax.legend(fontsize=8)
    return saved_figure(fig, png)


def saved_figure(fig: Any, png: Path) -> Path:
    """Lay ``fig`` out, write it to ``png`` (100 dpi, its folder made), close it;
    ``png``.  The studies' plots end here."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=100)
    plt.close(fig)
    return png
