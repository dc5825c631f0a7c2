"""Rules against the instants that move a fresh soil fit: tried on the stretches of a
soil change's new soil (docs/soil.md, "The instants at 5.2-5.3 m: rules tried").

The whole bag is replayed through the live estimator's logic into one window
(``soil_live.replay``, 3 % effort noise, ``--seed``), as ``benchmarks.soil_window_refit``;
each ``LO:HI`` [m] stretch is fitted by ``identify_drive`` as the node's fit, each wheel
counted only from where it reached the boundary (``--crossing`` plus El-Dorado II's 0.5 m
for the rear wheels), under every rule below, and phi, K, c are printed against
``--case``'s true soil.  The rules use only what the rover measures:

* ``as is``: the pitch-rate rule only (|d slope/dt| over ``MAX_PITCH_RATE``);
* ``guard S s``: also the instants within S s of one the pitch-rate rule drops;
* ``pitch acc > A``: also the instants whose pitch acceleration (the central difference
  of the rate) exceeds A deg/s^2;
* ``soft_l1 f S``: scipy's robust loss ``soft_l1`` with ``f_scale`` S (in cell sigmas)
  in both fit stages;
* ``reject K sigma``: fit, drop the samples of every cell whose residual at the fitted
  soil exceeds K cell sigmas (widened by sqrt(chi2/dof)), refit once.

It first prints the measured features of the instants of ``--island`` (default
5.18:5.30 m) against those of the rest of the first stretch.

    python -m benchmarks.soil_outlier_rules out/soil_id/soil_id_rough_patch_rev.mcap \\
        --case rough --seed 3 --crossing 4.80 5.2:8.3 5.3:8.3 6.0:9.0
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager, nullcontext
from dataclasses import replace
from functools import partial
from typing import Any
from unittest import mock

import numpy as np

from benchmarks.soil_window_refit import drive_arguments, replayed

#: A rule: (name, extra instants to drop (n,) or None, the context the fit runs in).
Rule = tuple[str, Any, Callable[[], AbstractContextManager[Any]]]


@contextmanager
def _robust_loss(loss: str, f_scale: float) -> Iterator[None]:
    """The fit's least squares with a robust ``loss`` (both stages)."""
    import slipctl.core.soil.fit as fit_mod

    plain = fit_mod.least_squares

    def robust(*a: Any, **k: Any) -> Any:
        return plain(*a, **{**k, "loss": loss, "f_scale": f_scale})

    with mock.patch.object(fit_mod, "least_squares", robust):
        yield


@contextmanager
def _cell_rejection(k_sigma: float) -> Iterator[None]:
    """The fit refitted once without the cells over ``k_sigma`` sigmas."""
    import slipctl.core.soil.fit as fit_mod
    import slipctl.core.soil.identify as identify_mod
    from slipctl.core.soil.samples import TorqueSamples

    plain = fit_mod.fit_soil

    def rejecting(wheel: Any, prior: Any, samples: Any, settings: Any = None) -> Any:
        settings = settings or fit_mod.FitSettings()
        first = plain(wheel, prior, samples, settings)
        if not (first.converged and first.identified()):
            return first
        kept, _ = fit_mod.screen(samples, settings.saturation_torque)
        width = settings.load_bin_relative * float(np.median(kept.load))
        keys = np.stack([kept.wheel, np.floor(kept.slip / settings.slip_bin),
                         np.floor(kept.load / width)], axis=1).astype(np.int64)
        inv = np.unique(keys, axis=0, return_inverse=True)[1].ravel()
        cells = fit_mod.bin_samples(kept, settings.slip_bin, width)
        prob = fit_mod._Problem(wheel, prior, cells, settings)
        r = (prob.predict(first.soil, cells.slip, cells.load)[0] - cells.torque) / prob.sigma
        scale = max(1.0, float(np.sum(r ** 2)) / max(r.size - 4, 1))
        keep = ~(np.abs(r) > k_sigma * math.sqrt(scale))[inv]
        if np.all(keep):
            return first
        opt = [None if v is None else v[keep] for v in (kept.sinkage, kept.distance)]
        return plain(wheel, prior, TorqueSamples(kept.slip[keep], kept.load[keep],
                                                 kept.torque[keep], kept.wheel[keep],
                                                 *opt), settings)

    with mock.patch.object(identify_mod, "fit_soil", rejecting):
        yield


def _features(t: np.ndarray, slope: np.ndarray, kept: np.ndarray, slip: np.ndarray,
              dist: np.ndarray, island: np.ndarray, rest: np.ndarray) -> None:
    """Median and 90th percentile of the measured features, island against the rest."""
    from slipctl.core.soil.tracking import MAX_PITCH_RATE

    rate = np.gradient(slope, t)
    acc = np.gradient(rate, t)
    fast = ~(np.abs(rate) <= MAX_PITCH_RATE)
    gap = np.array([np.min(np.abs(t[fast] - x)) if np.any(fast) else math.inf for x in t])
    front = kept[:, 0]
    feats = {"|pitch rate| [deg/s]": np.degrees(np.abs(rate)),
             "|pitch acc| [deg/s^2]": np.degrees(np.abs(acc)),
             "time to a dropped instant [s]": gap,
             "|slip rate| wheel 1 [1/s]": np.abs(np.gradient(slip[:, 0], t)),
             "slip wheel 1": slip[:, 0], "slip wheel 4": slip[:, -1]}
    print(f"island {int(np.sum(island & front))} instants, the rest "
          f"{int(np.sum(rest & front))} (front-left wheel kept)")
    for name, v in feats.items():
        cells = []
        for m in (island, rest):
            x = v[m & front & np.isfinite(v)]
            cells.append("-" if x.size == 0 else
                         f"{np.median(x):.3f} / {np.percentile(x, 90):.3f}")
        print(f"  {name:32s} median / p90: island {cells[0]:>17s}  rest {cells[1]:>17s}")
    del dist


def main(argv: list[str] | None = None) -> int:
    from slipctl.core.soil.chain_loads import ChainLoads
    from slipctl.core.soil.identify import identify_drive
    from slipctl.core.soil.tracking import MAX_PITCH_RATE

    ap = drive_arguments(__doc__.splitlines()[0], "LO:HI [m] driven")
    ap.add_argument("--island", default="5.18:5.30", help="LO:HI [m] of the instants "
                                                            "whose features are printed")
    a = ap.parse_args(argv)
    truth, est = replayed(a)
    window = est.window_samples()
    rough = est.rough_drive(window)
    if rough is None or rough.distance is None or window.motion is None:
        print("the drive is not rough ground (planar path): nothing to refit")
        return 1
    d, t, slope = rough.distance, window.motion.t, rough.slope
    spans = [tuple(float(x) for x in s.split(":")) for s in [a.island, *a.windows]]
    isl = (d >= spans[0][0]) & (d < spans[0][1])
    _features(t, slope, rough.kept, rough.slip, d, isl,
              (d >= spans[0][1]) & (d < spans[1][1]))
    rate = np.gradient(slope, t)
    acc = np.degrees(np.abs(np.gradient(rate, t)))
    fast = ~(np.abs(rate) <= MAX_PITCH_RATE)
    gap = np.array([np.min(np.abs(t[fast] - x)) if np.any(fast) else math.inf for x in t])
    rules: list[Rule] = [("as is", None, nullcontext)]
    rules += [(f"guard {s:g} s", gap <= s + 1e-9, nullcontext) for s in (0.05, 0.1, 0.2)]
    rules += [(f"pitch acc > {x:g}", acc > x, nullcontext) for x in (5.0, 10.0, 20.0)]
    rules += [(f"soft_l1 f {f:g}", None, partial(_robust_loss, "soft_l1", f))
              for f in (2.0,)]
    rules += [(f"reject {k:g} sigma", None, partial(_cell_rejection, k)) for k in (3.0, 4.0)]
    for name, drop, ctx in rules:
        print(f"{name}:")
        for lo, hi in spans[1:]:
            part = rough.rows((d >= lo) & (d < hi))
            behind = part.distance[:, None] < a.crossing + est.lag[None, :]
            if drop is not None:
                behind = behind | drop[(d >= lo) & (d < hi)][:, None]
            part = replace(part, kept=part.kept & ~behind,
                           slip=np.where(behind, np.nan, part.slip))
            with ctx():
                fit = identify_drive(est.wheel, est.prior, est.loads,
                                     ChainLoads(est.wheel, est.prior), part,
                                     est.settings.fit).fit
            ids = fit.identified()
            cells = " ".join(
                f"{n} {100 * (fit.parameters[n].value - v) / v:+.1f} %"
                + ("" if n in ids else " (held)") for n, v in truth.items())
            print(f"  [{lo:.2f}, {hi:.2f}) m, {int(np.sum(part.kept))} samples: {cells}, "
                  f"torque {100 * fit.torque_rms_relative:.1f} % | {fit.message[:60]}",
                  flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
