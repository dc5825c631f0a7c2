"""Refit stretches of a recorded drive: is the new soil of a soil change identifiable
from a fresh window over it (no old soil, no change detector)?  docs/soil.md, "Soil
change on rough ground, reversed".

The whole bag is replayed through the live estimator's logic into one window
(``soil_live.replay``, 3 % effort noise, ``--seed``), its instants' chain slips and 3D
geometry computed once; then the instants driven within each ``LO:HI`` [m] are fitted
by ``identify_drive`` as the node's fit would (``LO:HIt``: each wheel's samples counted
only from where it reached the boundary, ``--crossing`` [m] plus El-Dorado II's
0.5 m for the rear wheels).  Prints phi, K, c against ``--case``'s true soil.

    python -m benchmarks.soil_window_refit out/soil_id/soil_id_rough_patch_rev.mcap \\
        --case rough 5.3:8.3 5.2:8.2 6.0:9.0
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np


def drive_arguments(description: str, windows_help: str) -> argparse.ArgumentParser:
    """The arguments of a refit of a bag's stretches: the bag, its windows, the case
    whose true soil the errors are against, the noise's seed and level, the crossing."""
    from slipctl.experiments.studies.soil_id import CASES

    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("bag", type=Path)
    ap.add_argument("windows", nargs="+", help=windows_help)
    ap.add_argument("--case", required=True, choices=tuple(CASES),
                    help="the case whose true soil the errors are against")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--noise", type=float, default=0.03)
    ap.add_argument("--crossing", type=float, default=4.75,
                    help="distance [m] at which the first wheel reached the new soil")
    return ap


def replayed(a: argparse.Namespace) -> tuple[dict[str, float], Any]:
    """The true soil of ``a.case`` (phi [rad], K [m], c [Pa]) and the live estimator
    after the whole of ``a.bag`` replayed into one window (``a.noise``, ``a.seed``)."""
    from slipctl.core.rover.rover_file import default_rover
    from slipctl.experiments.studies.soil_id import CASES, truth_soil
    from slipctl.experiments.studies.soil_live import Segment, live_settings, replay

    rover = default_rover()
    b = truth_soil(rover.soil, CASES[a.case])
    truth = {"phi": b.phi, "K": b.K, "c": b.c}
    held: dict[str, Any] = {}
    replay([Segment(a.bag, truth)], rover, live_settings(1e4), a.noise, 1e9, a.seed,
           out=held)
    return truth, held["estimator"]


def main(argv: list[str] | None = None) -> int:
    from slipctl.core.soil.chain_loads import ChainLoads
    from slipctl.core.soil.identify import identify, identify_drive

    ap = drive_arguments(__doc__.splitlines()[0], "LO:HI [m] driven (suffix t: per "
                         "wheel from the boundary)")
    ap.add_argument("--planar", action="store_true",
                    help="also print the planar loads' fit (the 3D fit's start)")
    a = ap.parse_args(argv)
    truth, est = replayed(a)
    rough = est.rough_drive(est.window_samples())
    if rough is None or rough.distance is None:
        print("the drive is not rough ground (planar path): nothing to refit")
        return 1
    d = rough.distance
    for spec in a.windows:
        lo, hi = (float(x) for x in spec.rstrip("t").split(":"))
        part = rough.rows((d >= lo) & (d < hi))
        if spec.endswith("t"):
            behind = part.distance[:, None] < a.crossing + est.lag[None, :]
            part = replace(part, kept=part.kept & ~behind,
                           slip=np.where(behind, np.nan, part.slip))
        fit = identify_drive(est.wheel, est.prior, est.loads,
                             ChainLoads(est.wheel, est.prior), part, est.settings.fit).fit
        if a.planar:      # identify_drive's start: the planar loads' fit
            first = identify(est.wheel, est.prior, est.loads, replace(part, geometry=None),
                             est.settings.fit).fit
            print(f"    planar start: converged {first.converged}, identified "
                  f"{list(first.identified())}, phi "
                  f"{100 * (first.parameters['phi'].value - truth['phi']) / truth['phi']:+.1f} % | "
                  f"{first.message[:120]}")
        ids = fit.identified()
        cells = " ".join(
            f"{n} {100 * (fit.parameters[n].value - v) / v:+.1f} %"
            + ("" if n in ids else " (held)") for n, v in truth.items())
        print(f"[{lo:.2f}, {hi:.2f}) m, {len(part.slope)} instants: {cells}, torque "
              f"{100 * fit.torque_rms_relative:.1f} % | {fit.message[:160]}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
