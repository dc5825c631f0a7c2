"""Soil identification on a simulated drive whose soil is known and is not a preset.

``python -m benchmarks.soil_id [--out out/soil_id] [--x-end 3.6] [--noise 0.03]``:
simulates El-Dorado II (RATIO method: fixed front/rear wheel-speed ratio, so the axles
slip differently) up ``slope_9`` (flat run-up, then 9 deg) on the prior soil
``lunar_regolith_sim_ishigami2007_fig7cal`` with phi and K raised by 20 % (the truth,
written into a private config folder), records the bag, runs ``bag soil``'s pipeline
with ``noise`` relative Gaussian noise on every effort, and prints identified against true
per parameter and the torque RMS; then refits on the first d metres for growing d and
plots identified against true over distance (``<out>/soil_id.png``, ``<out>/soil_id.json``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

PRIOR = "lunar_regolith_sim_ishigami2007_fig7cal"
TRUTH = "soil_id_truth"
SCALE = 1.2


@contextmanager
def truth_config(scale: float = SCALE) -> Iterator[dict[str, float]]:
    """A config folder (SLIPCTL_CONFIG_DIR) whose soils.yaml also holds the truth soil (the
    prior with phi and K times ``scale``) and whose eldorado2.yaml names it."""
    from slipctl.paths import config_dir

    src = config_dir()
    soils = yaml.safe_load((src / "soils.yaml").read_text())
    entry = dict(soils["soils"][PRIOR])
    entry["phi"] = entry["phi"] * scale
    entry["phi_deg"] = float(np.degrees(entry["phi"]))
    entry["K"] = entry["K"] * scale
    entry["label"], entry["status"] = "soil_id truth", "assumption: a test soil"
    soils["soils"][TRUTH] = entry
    rover = yaml.safe_load((src / "eldorado2.yaml").read_text())
    rover["rover"]["soil"] = TRUTH
    old = os.environ.get("SLIPCTL_CONFIG_DIR")
    with tempfile.TemporaryDirectory(prefix="slipctl-soil-id-") as tmp:
        folder = Path(tmp)
        for f in src.iterdir():
            if f.name not in ("soils.yaml", "eldorado2.yaml", "rovers"):
                (folder / f.name).symlink_to(f.resolve())
        rovers = folder / "rovers"          # the shipped rover file, naming the truth too
        rovers.mkdir()
        for f in (src / "rovers").iterdir():
            if f.name != "eldorado2.yaml":
                (rovers / f.name).symlink_to(f.resolve())
        doc = yaml.safe_load((src / "rovers" / "eldorado2.yaml").read_text())
        doc["rover"]["soil"] = TRUTH
        (rovers / "eldorado2.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
        (folder / "soils.yaml").write_text(yaml.safe_dump(soils, sort_keys=False))
        (folder / "eldorado2.yaml").write_text(yaml.safe_dump(rover, sort_keys=False))
        os.environ["SLIPCTL_CONFIG_DIR"] = str(folder)
        try:
            yield {k: float(entry[k]) for k in ("phi", "K", "c", "n0", "k_c", "k_phi")}
        finally:
            if old is None:
                os.environ.pop("SLIPCTL_CONFIG_DIR", None)
            else:
                os.environ["SLIPCTL_CONFIG_DIR"] = old


def simulate(bag: Path, x_end: float, terrain: str = "slope_9", ratio: float = 1.25,
             quiet: bool = False) -> dict[str, float]:
    """Record the drive on the truth soil into ``bag``; the truth's parameters."""
    from slipctl.experiments.engine.runner import run_closed_loop, stderr_progress
    from slipctl.experiments.engine.spec import RunSpec

    with truth_config() as truth:
        spec = RunSpec(terrain=terrain, method="RATIO", ratio=ratio, x_end=x_end,
                       t_limit=60.0, bag=str(bag),
                       domain_id=int(os.environ.get("ROS_DOMAIN_ID", "0") or 0))
        res = run_closed_loop(spec, progress=None if quiet else stderr_progress)
        if res.status not in ("ok", "done"):
            print(f"soil_id: the run ended with status {res.status} ({res.error})",
                  file=sys.stderr)
    return truth


def identify(bag: Path, noise: float, seed: int = 1) -> tuple[Any, Any]:
    """(inputs with noisy torques, fit) of ``bag`` by ``bag soil``'s pipeline."""
    from slipctl.bag.analysis.signals import BagInputs, load_run
    from slipctl.bag.analysis.soil_id import fit_inputs, motion_attitude, soil_inputs
    from slipctl.bag.container.reader import BagReader
    from slipctl.core.offline.wheel_slip import SlipSettings
    from slipctl.core.rover.locate import rover_file_path
    from slipctl.core.rover.rover_file import load_rover_file

    rover = load_rover_file(rover_file_path("eldorado2"))
    with BagReader(bag) as r:
        run = load_run(r, BagInputs())
        data = soil_inputs(run, rover, SlipSettings(), motion_attitude(r, run))
    rng = np.random.default_rng(seed)
    s = data.samples
    noisy = replace(s, torque=s.torque * (1.0 + noise * rng.standard_normal(len(s))))
    data = replace(data, samples=noisy)
    return data, fit_inputs(data)


def over_distance(data: Any, step: float = 0.5) -> list[dict[str, Any]]:
    """Fits on the samples of the first d metres, d = step, 2*step, ... [m]."""
    from slipctl.bag.analysis.soil_id import fit_inputs

    s = data.samples
    rows = []
    for d in np.arange(step, float(np.max(s.distance)) + 1e-9, step):
        fit = fit_inputs(replace(data, samples=s.take(s.distance <= d)))
        rows.append({"distance": float(d),
                     **{n: {"value": p.value, "std": p.std, "identified": p.identified}
                        for n, p in fit.parameters.items() if n in ("phi", "K", "c", "k")},
                     "torque_rms_relative": fit.torque_rms_relative})
    return rows


def plot(rows: list[dict[str, Any]], truth: dict[str, float], out: Path) -> Path:
    """Identified (with std, hollow where not identified) against true, over distance."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    d = np.array([r["distance"] for r in rows])
    for ax, name, unit, scale in ((axes[0], "phi", "deg", np.degrees(1.0)),
                                  (axes[1], "K", "mm", 1e3)):
        v = np.array([r[name]["value"] for r in rows]) * scale
        sd = np.array([r[name]["std"] for r in rows]) * scale
        ok = np.array([r[name]["identified"] for r in rows])
        ax.errorbar(d[ok], v[ok], sd[ok], fmt="o-", label="identified (1 std)")
        ax.plot(d[~ok], v[~ok], "o", mfc="none", color="grey", label="not identified (prior)")
        ax.axhline(truth[name] * scale, color="k", ls="--", label="true")
        ax.set_xlabel("distance driven [m]")
        ax.set_ylabel(f"{name} [{unit}]")
        ax.legend()
    fig.suptitle("soil identification: El-Dorado II, slope_9, RATIO 1.25, 3 % effort noise")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    """Run, identify, print the table, write the plot and JSON."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/soil_id")
    ap.add_argument("--x-end", type=float, default=3.6)
    ap.add_argument("--noise", type=float, default=0.03)
    ap.add_argument("--bag", default=None, help="reuse this recording (skip the simulation)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    bag = Path(args.bag) if args.bag else out / "soil_id.mcap"
    if args.bag:
        with truth_config() as t:
            truth = t
    else:
        truth = simulate(bag, args.x_end)
    data, fit = identify(bag, args.noise)
    truth["k"] = truth["k_c"] / data.rover.wheel.b + truth["k_phi"]
    print(f"bag {bag}: {len(data.samples)} samples, {fit.excitation.distinct_slips} distinct "
          f"slips, {float(np.max(data.samples.distance)):.2f} m; {fit.message}")
    print(f"{'parameter':<9} {'true':>11} {'identified':>11} {'std':>9} {'error':>8}  ok")
    table = {}
    for name in ("phi", "K", "c", "k"):
        p = fit.parameters[name]
        err = (p.value - truth[name]) / truth[name]
        table[name] = {"true": truth[name], "value": p.value, "std": p.std,
                       "identified": p.identified, "error_relative": err}
        print(f"{name:<9} {truth[name]:>11.5g} {p.value:>11.5g} {p.std:>9.3g} "
              f"{100 * err:>7.1f} %  {'yes' if p.identified else 'no: ' + p.reason}")
    print(f"torque RMS {100 * fit.torque_rms_relative:.1f} % of the measured RMS")
    rows = over_distance(data)
    png = plot(rows, truth, out / "soil_id.png")
    (out / "soil_id.json").write_text(json.dumps(
        {"table": table, "torque_rms_relative": fit.torque_rms_relative,
         "over_distance": rows, "truth": truth}, indent=2))
    print(f"written: {png}, {out / 'soil_id.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
