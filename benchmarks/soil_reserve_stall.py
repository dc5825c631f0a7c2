"""The traction reserve against the simulator's immobilisation: does a small reserve
mean the rover is near getting stuck?  docs/soil.md, "The traction reserve against
a stall".

Each run climbs ``slope_12`` at RATIO 1.5 (the soil study's ``slope`` case) on a soil
whose friction angle is the study's slope soil's times a factor (``--phi``, K, k and c
as that soil's), recorded once (``--reuse``: a bag found in ``--out``).  The bag is then
replayed through the soil_estimator's logic (the live slips, its loads) and each
wheel's traction reserve taken on the run's true soil every ``--every`` s.  Printed per
run, over the climb (the body pitched uphill by more than ``--climb-deg``): the body
speed against the rear wheels' surface speed (1 - their slip), the slips, the reserves,
and whether the rover stalled (under 2 mm/s over its last 5 s).

    python -m benchmarks.soil_reserve_stall --phi 0.8,0.9,1.0,1.12
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.common import number_list, study_outputs
from slipctl.core.rover.params import SoilParams


def register(factor: float) -> str:
    """The name of the soil study's ``slope`` case with its phi times ``factor``, added
    to the study's cases for this process."""
    from slipctl.experiments.studies.soil_id import CASES

    base = CASES["slope"]
    name = f"slope_phi{factor:g}"
    CASES[name] = replace(base, phi=base.phi * factor, t_limit=45.0,
                          what=f"the slope case, phi x {factor:g}")
    return name


def reserve_trace(bag: Path, truth: SoilParams, every: float) -> dict[str, np.ndarray]:
    """Replay ``bag``: per sample (every ``every`` s of stamps) the stamp [s], the
    distance driven [m], the body's uphill pitch [rad] and forward speed [m/s], the
    wheels' slips [-] and their traction reserves [-] on the soil ``truth``."""
    from slipctl.core.rover.rover_file import default_rover
    from slipctl.core.soil.loads import slope_of
    from slipctl.experiments.studies.soil_live import Segment, live_settings, replay

    rows: list[tuple[float, float, float, float, list[float], list[float]]] = []
    last = [-math.inf]

    def each(odom: Any, est: Any, tracker: Any) -> None:
        if odom.stamp - last[0] < every:
            return
        last[0] = odom.stamp
        slip = np.where(np.asarray(est.valid, bool), np.asarray(est.slip, float), np.nan)
        slope = float(slope_of(np.asarray(odom.R, float).reshape(1, 3, 3))[0])
        rows.append((odom.stamp, tracker.distance, slope, float(odom.v_body[0]),
                     slip.tolist(), tracker.reserve(truth).tolist()))

    replay([Segment(bag, {"phi": truth.phi, "K": truth.K})], default_rover(),
           live_settings(3.0), 0.0, 1e9, 1, each=each)
    t, d, a, v, s, r = zip(*rows, strict=True)
    return {"t": np.array(t), "distance": np.array(d), "slope": np.array(a),
            "speed": np.array(v), "slip": np.array(s), "reserve": np.array(r)}


def summary(tr: dict[str, np.ndarray], climb: float, wheel_speed: float,
            front: np.ndarray) -> dict[str, Any]:
    """The medians over the climb (pitched over ``climb`` [rad]: speed [m/s], its ratio
    to ``wheel_speed`` [m/s], the ``front`` (mask, wheel order) and the other wheels'
    slips and reserves [-]), the smallest reserve, and whether the rover stalled (under
    2 mm/s over its last 5 s)."""
    t = tr["t"]
    last5 = t > t[-1] - 5.0
    moved = float(tr["distance"][last5][-1] - tr["distance"][last5][0])
    span = float(t[last5][-1] - t[last5][0])
    end_speed = moved / span if span > 0.0 else math.nan
    out: dict[str, Any] = {"distance_m": float(tr["distance"][-1]), "end_speed": end_speed,
                           "stalled": bool(end_speed < 0.002)}
    on = tr["slope"] > climb
    if not np.any(on):
        return out | dict.fromkeys(("climb_s", "speed", "speed_ratio", "slip_front",
                                    "slip_rear", "reserve_front", "reserve_rear",
                                    "reserve_min", "under_0.2"), math.nan)
    slip, reserve = tr["slip"][on], tr["reserve"][on]
    speed = float(np.median(tr["speed"][on]))
    return out | {
        "climb_s": float(np.count_nonzero(on) * np.median(np.diff(t))),
        "speed": speed, "speed_ratio": speed / wheel_speed,
        "slip_front": float(np.nanmedian(slip[:, front])),
        "slip_rear": float(np.nanmedian(slip[:, ~front])),
        "reserve_front": float(np.nanmedian(reserve[:, front])),
        "reserve_rear": float(np.nanmedian(reserve[:, ~front])),
        "reserve_min": float(np.nanmin(reserve)),
        "under_0.2": float(np.mean(np.nanmin(reserve, axis=1) < 0.2))}


def main(argv: list[str] | None = None) -> int:
    from slipctl.core.rover.rover_file import default_rover
    from slipctl.experiments.engine.spec import RunSpec
    from slipctl.experiments.studies.soil_id import CASES, truth_soil
    from slipctl.experiments.studies.soil_live import recorded_segments

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--phi", default="0.8,0.9,1.0,1.12",
                    help="factors on the slope soil's friction angle, comma-separated")
    ap.add_argument("--every", type=float, default=0.25, help="bag time between samples [s]")
    ap.add_argument("--climb-deg", type=float, default=9.0,
                    help="the body's uphill pitch [deg] over which it is on the climb "
                         "(the slope 12 deg)")
    study_outputs(ap, Path("out/soil_reserve"), "run")
    a = ap.parse_args(argv)
    factors = number_list(ap, "--phi", a.phi, float)
    if not all(0.3 <= f <= 1.5 for f in factors):
        ap.error(f"--phi {a.phi}: each factor must be within [0.3, 1.5]")
    if not a.every > 0.0:
        ap.error(f"--every {a.every} must be > 0 s")
    a.out.mkdir(parents=True, exist_ok=True)
    rover = default_rover()
    spec = RunSpec(terrain="slope_12", method="RATIO")
    rear_speed = spec.omega_base * rover.wheel.r
    x = np.asarray(rover.positions, float)[:, 0]
    front = x > x.mean()                  # the RATIO runs' rule: ahead of the mean x
    out: dict[str, Any] = {}
    for f in factors:
        name = register(f)
        case = CASES[name]
        truth = truth_soil(rover.soil, case)
        seg = recorded_segments(a.out, (name,), a.reuse)[0]
        s = summary(reserve_trace(seg.bag, truth, a.every), math.radians(a.climb_deg),
                    rear_speed, front)
        out[name] = {"phi_deg": math.degrees(truth.phi), **s}
        print(f"{name} (phi {math.degrees(truth.phi):.1f} deg): "
              f"{'STALLED' if s['stalled'] else 'climbing'} at {s['distance_m']:.2f} m "
              f"({1000 * s['end_speed']:.0f} mm/s over the last 5 s); "
              f"climb {s['climb_s']:.0f} s, speed {1000 * s['speed']:.0f} mm/s "
              f"({100 * s['speed_ratio']:.0f} % of the rear wheels' surface speed), "
              f"slips front/rear {s['slip_front']:.2f}/{s['slip_rear']:.2f}, reserve "
              f"front/rear {s['reserve_front']:.2f}/{s['reserve_rear']:.2f} (least "
              f"{s['reserve_min']:.2f}; under 0.2 {100 * s['under_0.2']:.0f} % of the climb)")
    (a.out / "summary.json").write_text(json.dumps(out, indent=2))
    if a.json:
        json.dump(out, sys.stdout, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
