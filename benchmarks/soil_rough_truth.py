"""Rough ground against the simulator's truth (issue 30, docs/soil.md "Rough ground").

``python -m benchmarks.soil_rough_truth [--out out/rough] [--reuse]``: records the soil
study's ``rough`` case (``random_rough``, RATIO 1.4, the study's true soil) with the
simulator's true slips (``/sim/slip``) and normal forces (``/sim/wheel_wrench/wheel_N``),
then compares ``bag soil``'s slips and loads with them over the kept samples and
identifies the soil (3 % effort noise) with each combination of true and estimated
inputs.  Prints the figures as JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

TRUTH_TOPICS = ("/clock", "/joint_states", "/odom", "/wheel_velocity_controller/commands",
                "/sim/slip", "/sim/effective_work",
                *(f"/sim/wheel_wrench/wheel_{i}" for i in range(1, 5)))


def record(bag: Path, name: str = "rough") -> str:
    """Record a soil study case with the truth topics; the run's status."""
    from slipctl.core.rover.rover_file import default_rover
    from slipctl.experiments.engine.runner import run_closed_loop
    from slipctl.experiments.engine.spec import RunSpec
    from slipctl.experiments.studies.soil_id import CASES, truth_rover_file, truth_soil

    case = CASES[name]
    truth = truth_soil(default_rover().soil, case)
    with tempfile.TemporaryDirectory(prefix="slipctl-rough-") as tmp:
        rover = truth_rover_file(Path(tmp), truth)
        spec = RunSpec(terrain=case.terrain, method="RATIO", ratio=case.ratio, x_end=case.x_end,
                       t_limit=60.0, rover=str(rover), bag=str(bag),
                       overrides=(("recorder.topics", TRUTH_TOPICS),),
                       domain_id=int(os.environ.get("ROS_DOMAIN_ID", "0") or 0))
        return str(run_closed_loop(spec).status)


def true_loads(bag: Path) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per wheel (times [s], normal forces [N]) of ``/sim/wheel_wrench/wheel_N``."""
    from slipctl.bag.container.reader import BagReader
    from slipctl.bag.decoding.decode import stamp_seconds

    out = []
    with BagReader(bag) as r:
        for i in range(1, 5):
            ti, fi = [], []
            for _, msg in r.decoded([f"/sim/wheel_wrench/wheel_{i}"]):
                ti.append(stamp_seconds(msg))
                fi.append(msg["wrench"]["force"]["z"])
            out.append((np.asarray(ti, float), np.asarray(fi, float)))
    return out


def joint_series(bag: Path, names: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    from slipctl.bag.container.reader import BagReader
    from slipctl.bag.decoding.decode import stamp_seconds

    t, q = [], []
    with BagReader(bag) as r:
        for _, msg in r.decoded(["/joint_states"]):
            nm, pos = list(msg["name"]), list(msg["position"])
            t.append(stamp_seconds(msg))
            q.append([float(pos[nm.index(j)]) if j in nm else 0.0 for j in names])
    return np.asarray(t, float), np.asarray(q, float)


def rms(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x ** 2))) if x.size else float("nan")


def analyse(bag: Path, case: str = "rough", noise: float = 0.03, chain: bool = True,
            max_suspension_rate: float | None = None, measured: bool = False,
            seed: int = 1, terrain: str = "") -> dict[str, Any]:
    """The slip and load errors against the truth and the identifications; ``terrain``
    a terrain map (config/terrains.yaml) whose normals the 3D balance takes."""
    from slipctl.bag.analysis.soil_id import identify_inputs
    from slipctl.experiments.studies.soil_id import read_bag

    extra: dict[str, Any] = {}
    if max_suspension_rate is not None:
        extra["max_suspension_rate"] = max_suspension_rate
    if terrain:
        from slipctl.core.terrain.heightfield import load_terrain

        extra["terrain"] = load_terrain(terrain)
    run, data, rover = read_bag(bag, chain=chain, **extra)
    from slipctl.core.soil.chain_loads import ChainLoads

    if measured and isinstance(data.loads, ChainLoads):
        data = replace(data, loads=replace(data.loads, measured_moments=True))
    res, dr = data.slip, data.drive
    at = res.t + res.clock_offset
    assert run.slip is not None
    s_true = np.stack([np.interp(at, run.slip.t, run.slip.v[:, i]) for i in range(4)], 1)
    W_true = np.stack([np.interp(at, t, f) for t, f in true_loads(bag)], 1)
    from slipctl.experiments.studies.soil_id import CASES, truth_soil

    W_est = dr.loads(data.loads)
    W_at_truth = dr.loads(data.loads.with_soil(truth_soil(rover.soil, CASES[case])))
    kept = dr.kept
    out: dict[str, Any] = {"kept": int(kept.sum()), "notes": list(data.notes)}
    out["slip_rms_error"] = rms((dr.slip - s_true)[kept])
    out["load_rms_error_relative"] = rms(((W_est - W_true) / W_true)[kept])
    out["load_rms_error_relative_true_soil"] = rms(((W_at_truth - W_true) / W_true)[kept])
    rng = np.random.default_rng(seed)
    noisy = dr.torque * (1.0 + noise * rng.standard_normal(dr.torque.shape))
    ident = {}
    for sname, S in (("est", dr.slip), ("true", s_true)):
        for wname in ("est", "true"):
            d2 = replace(dr, slip=S, torque=noisy)
            if wname == "true":
                samples = d2.samples(W_true)
                from slipctl.core.soil.fit import fit_soil
                fit = fit_soil(rover.wheel, rover.soil, samples)
            else:
                idn = identify_inputs(replace(data, drive=d2))
                fit = idn.fit
                if sname == "est":
                    Wf = d2.loads(data.loads.with_soil(fit.soil))
                    out["load_rms_error_relative_fitted_soil"] = rms(
                        ((Wf - W_true) / W_true)[kept])
            ident[f"slips {sname}, loads {wname}"] = summary(fit, rover, case)
    out["identified"] = ident
    return out


def summary(fit: Any, rover: Any, case: str = "rough") -> dict[str, Any]:
    from slipctl.experiments.studies.soil_id import CASES, truth_soil

    truth = truth_soil(rover.soil, CASES[case])
    t = {"phi": truth.phi, "K": truth.K, "c": truth.c,
         "k": truth.k_c / rover.wheel.b + truth.k_phi}
    row: dict[str, Any] = {"torque_rms": fit.torque_rms_relative, "message": fit.message}
    for n, v in t.items():
        p = fit.parameters[n]
        row[n] = (f"{100 * (p.value - v) / v:+.1f} %" if p.identified else "-")
    return row


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default="out/rough")
    p.add_argument("--reuse", action="store_true")
    p.add_argument("--no-chain", action="store_true", help="bag slip's slips")
    p.add_argument("--max-suspension-rate", type=float, default=None)
    p.add_argument("--measured-moments", action="store_true")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--case", default="rough", help="the soil study's case")
    p.add_argument("--terrain", default="", help="a terrain map (config/terrains.yaml) whose "
                   "normals under the wheels the 3D balance takes")
    a = p.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    bag = out / f"{a.case}_truth.mcap"
    if not (a.reuse and bag.exists()):
        print("run:", record(bag, a.case), file=sys.stderr)
    print(json.dumps(analyse(bag, a.case, chain=not a.no_chain,
                                  max_suspension_rate=a.max_suspension_rate,
                                  measured=a.measured_moments, seed=a.seed,
                                  terrain=a.terrain), indent=1, default=str))


if __name__ == "__main__":
    main()
