"""The 3D balance's load transfer against the simulator's truth, with its wheel-torque
terms varied (issue 30, docs/soil.md "Rough ground").

``python -m benchmarks.soil_rough_transfer BAG [--case rough]``: BAG a truth bag of
:mod:`benchmarks.soil_rough_truth` (``--case`` its soil study case).  At the case's true
soil and the chain's slips, the balance's loads against ``/sim/wheel_wrench``: the
front-minus-rear and left-minus-right load gains (the true pattern regressed on the
estimated one, over the instants with every wheel kept), the relative RMS error and the
mean front-minus-rear difference [N], for

* the balance as it is (the wheel couples ``-M_R a`` at the wheel centres);
* the couples left out (x 0) or counted twice (x 2);
* the couples ``-(M_R -+ r F_DP) a``: the drawbar pull's moment about the contact point
  added or taken away (a torque ``T - DP r`` instead of ``T``);
* the measured wheel torques as the couples;

and the body's accelerations (from the odometry's twist, a centred line of 0.2 s): the
front-rear gain on the quietest samples and the share of the front-rear residual's
variance the linear and angular accelerations explain.  Prints JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np


def _derivative(t: np.ndarray, v: np.ndarray, window: float = 0.2) -> np.ndarray:
    """The slope of the centred local line of ``window`` [s] of ``v`` (n, k) at each t."""
    out = np.empty_like(v)
    for i in range(len(t)):
        s = np.abs(t - t[i]) <= 0.5 * window
        A = np.stack([np.ones(int(s.sum())), t[s] - t[i]], 1)
        out[i] = np.linalg.lstsq(A, v[s], rcond=None)[0][1]
    return out


def analyse(bag: Path, case: str, terrain: str = "") -> dict[str, Any]:
    from benchmarks.soil_rough_truth import true_loads
    from slipctl.core.soil.chain_loads import ContactGeometry
    from slipctl.core.terrain.heightfield import load_terrain
    from slipctl.experiments.studies.soil_id import CASES, read_bag, truth_soil

    options: dict[str, Any] = {"terrain": load_terrain(terrain)} if terrain else {}
    run, data, rover = read_bag(bag, **options)
    res, dr = data.slip, data.drive
    at = res.t + res.clock_offset
    W_true = np.stack([np.interp(at, t, f) for t, f in true_loads(bag)], 1)
    every = np.all(dr.kept, axis=1)
    x, y = rover.positions[:, 0], rover.positions[:, 1]
    front, left = x > np.mean(x), y > np.mean(y)
    loads = data.loads.with_soil(truth_soil(rover.soil, CASES[case]))

    def fr(V: np.ndarray) -> np.ndarray:
        return np.asarray(V[:, front].sum(1) - V[:, ~front].sum(1))

    def lr(V: np.ndarray) -> np.ndarray:
        return np.asarray(V[:, left].sum(1) - V[:, ~left].sum(1))

    def gain(est: np.ndarray, true: np.ndarray, mask: np.ndarray) -> float:
        a, b = est[mask] - est[mask].mean(), true[mask] - true[mask].mean()
        return float(a @ b / (a @ a))

    def stats(W: np.ndarray) -> dict[str, float]:
        e = ((W - W_true) / W_true)[dr.kept]
        return {"front_rear_gain": gain(fr(W), fr(W_true), every),
                "left_right_gain": gain(lr(W), lr(W_true), every),
                "rms_relative": float(np.sqrt(np.mean(e[np.isfinite(e)] ** 2))),
                "front_rear_mean_true_minus_est_N": float(np.mean((fr(W_true) - fr(W))[every]))}

    g = dr.geometry
    assert g is not None
    r = rover.wheel.r
    variants = {"as is": g,
                "couples x 0": ContactGeometry(g.A, g.b, g.A_T, 0.0 * g.A_M),
                "couples x 2": ContactGeometry(g.A, g.b, g.A_T, 2.0 * g.A_M),
                "couples M_R - r F_DP": ContactGeometry(g.A, g.b, g.A_T - r * g.A_M, g.A_M),
                "couples M_R + r F_DP": ContactGeometry(g.A, g.b, g.A_T + r * g.A_M, g.A_M)}
    out: dict[str, Any] = {"bag": str(bag), "case": case, "terrain_map": terrain or None,
                           "instants_every_wheel_kept":
                           int(every.sum()), "wheel_samples_kept": int(dr.kept.sum())}
    W0 = dr.loads(loads)
    out["variants"] = {k: stats(W0 if v is g else replace(dr, geometry=v).loads(loads))
                       for k, v in variants.items()}
    out["variants"]["measured torques as couples"] = stats(
        dr.loads(replace(loads, measured_moments=True)))
    m = run.motion
    acc, alpha = _derivative(m.t, m.v_body), _derivative(m.t, m.w_body)
    a = np.stack([np.interp(at, m.t, acc[:, k]) for k in range(3)], 1)
    al = np.stack([np.interp(at, m.t, alpha[:, k]) for k in range(3)], 1)
    an, aly = np.linalg.norm(a, axis=1), np.abs(al[:, 1])
    quiet = {}
    for q in (0.5, 0.25):
        mask = every & (an < np.quantile(an[every], q)) & (aly < np.quantile(aly[every], q))
        quiet[f"|a| and |pitch acceleration| under their {q:g} quantiles"] = {
            "instants": int(mask.sum()), "front_rear_gain": gain(fr(W0), fr(W_true), mask)}
    resid = (fr(W_true) - fr(W0))[every]
    X = np.column_stack([np.ones(int(every.sum())), a[every], al[every]])
    fit = X @ np.linalg.lstsq(X, resid, rcond=None)[0]
    X2 = np.column_stack([X, fr(W0)[every] - fr(W0)[every].mean()])
    coef = np.linalg.lstsq(X2, resid, rcond=None)[0]
    out["accelerations"] = {
        "median_linear_m_s2": float(np.median(an[every])),
        "median_pitch_rad_s2": float(np.median(aly[every])),
        "quiet": quiet,
        "front_rear_residual_variance_explained": float(1.0 - np.var(resid - fit)
                                                         / np.var(resid)),
        "front_rear_gain_with_the_accelerations_regressed": float(1.0 + coef[-1])}
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("bag")
    p.add_argument("--case", default="rough", help="the soil study's case of the bag")
    p.add_argument("--terrain", default="", help="a terrain map (config/terrains.yaml) whose "
                   "normals under the wheels the balance takes")
    a = p.parse_args()
    print(json.dumps(analyse(Path(a.bag), a.case, a.terrain), indent=1), file=sys.stdout)


if __name__ == "__main__":
    main()
