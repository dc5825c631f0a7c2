"""A soil change on rough ground with its boundary at other places: does the live
estimate converge again within 3 m when the change is not at x = 5 m?  docs/soil.md,
"Soil change on rough ground: the boundary moved".

Each run is ``experiment soil --live --rough-change``'s drive (``random_rough_long``,
RATIO 1.4 to x = 10 m, ``--first``'s soil first) with the simulator's soil changing at
``--at`` [m] to ``--new``'s soil, replayed through the live estimator's logic (its 3 m
window, 3 % effort noise, a fit every ``--period`` s of bag time).  Bags are kept in
``--out`` and reused with ``--reuse``.  Prints one line a seed; ``--json`` the rows too.

    python -m benchmarks.soil_change_boundary --new rough_c --at 6.0 --seeds 1
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

from benchmarks.common import number_list, study_outputs


def register(first: str, new: str, at: float) -> str:
    """The name of a patch case like ``rough_patch`` (``first``'s soil first) with its
    boundary at ``at`` [m] and ``new``'s soil past it, added to the study's cases for
    this process."""
    from slipctl.experiments.studies.soil_id import CASES

    f = CASES[first]
    name = f"patch_{first}_{new}_at{at:g}"
    CASES[name] = replace(CASES["rough_patch"], phi=f.phi, K=f.K, k=f.k, c=f.c, patch_x=at,
                          patch=new, what=f"{first}'s soil to x = {at:g} m, then {new}'s")
    return name


def summary(run: dict[str, Any]) -> str:
    """One line of a seed's run of ``rough_change``: where the change was seen,
    identified again, within the goals from, and the estimate its ``at`` m after."""
    def m(v: float | None) -> str:
        return "never" if v is None else f"{v:.2f} m"

    def est(r: dict[str, Any] | None) -> str:
        if r is None:
            return "-"
        if r["status"] != "identified":
            return r["status"]
        parts = []
        for n in ("phi", "K", "c"):
            p = r[n]
            parts.append(f"{n} {100 * p['error_relative']:+.1f} %" if p["identified"]
                         else f"{n} held")
        tq = r["torque_rms_relative"]
        return ", ".join(parts) + ("" if tq is None else f", torque {100 * tq:.1f} %")

    first = run["first_identified"]
    seen = run["seen_after_m"]
    return (f"seed {run['seed']}: change at {run['change_at_m']:.2f} m driven; seen "
            f"{m(seen[0]) if seen else 'no'} after; false changes "
            f"{[round(c, 2) for c in run['false_changes']]}; identified again "
            f"{m(None if first is None else first['since_change'])} after ({est(first)}); "
            f"phi, K within the goals from {m(run['converged_after_m'])}, all goals from "
            f"{m(run['all_goals_after_m'])}; "
            f"{0.0 if run['at'] is None else run['at']['since_change']:.2f} m after: "
            f"{est(run['at'])}")


def main(argv: list[str] | None = None) -> int:
    from slipctl.experiments.studies.soil_id import CASES
    from slipctl.experiments.studies.soil_live import rough_change

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--first", default="rough", choices=tuple(CASES),
                    help="the case whose soil lies before the boundary")
    ap.add_argument("--new", default="rough_c", choices=tuple(CASES),
                    help="the case whose soil lies past the boundary")
    ap.add_argument("--at", type=float, default=6.0, help="the boundary's x [m]")
    ap.add_argument("--seeds", default="1", help="noise seeds, comma-separated")
    ap.add_argument("--period", type=float, default=2.5, help="bag time between fits [s]")
    study_outputs(ap, Path("out/soil_boundary"), "drive")
    a = ap.parse_args(argv)
    seeds = [int(s) for s in number_list(ap, "--seeds", a.seeds, int, "integers")]
    if not a.period > 0.0:
        ap.error(f"--period {a.period} must be > 0 s")
    if not 1.0 < a.at < 9.0:
        ap.error(f"--at {a.at} must be within (1, 9) m: the drive ends at x = 10 m")
    a.out.mkdir(parents=True, exist_ok=True)
    name = register(a.first, a.new, a.at)
    d = rough_change(a.out, 0.03, 3.0, a.reuse, seeds, a.period, case=name)
    print(f"{name}: first wheel on the new soil at {d['first_wheel_at_m']:.2f} m, "
          f"the last at {d['last_wheel_at_m']:.2f} m")
    for run in d["runs"]:
        print(summary(run))
    (a.out / f"{name}.json").write_text(json.dumps(d, indent=2, default=float))
    if a.json:
        json.dump(d, sys.stdout, indent=2, default=float)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
