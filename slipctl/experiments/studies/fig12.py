"""Fig. 12 of the paper from the Table 3 bags: slips, resistance moments and speed per
method, one plot per terrain (and the Fig. 11 track map beside it)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from slipctl.experiments.engine.result import RunResult
from slipctl.experiments.studies.fig11 import plot_fig11


def fig12_plots(runs: Sequence[RunResult], folder: Path) -> dict[str, Path]:
    """Fig. 11-12 from the Table 3 bags: compare plots per terrain and the track map."""
    from slipctl.bag.analysis.inspect import load_run
    from slipctl.bag.analysis.plot import plot_compare
    from slipctl.bag.container.reader import BagReader
    from slipctl.experiments.engine.rover import bag_inputs

    folder.mkdir(parents=True, exist_ok=True)
    out: dict[str, Path] = {}
    for terrain in sorted({r.spec.terrain for r in runs}):
        sel = [r for r in runs if r.spec.terrain == terrain and r.ok and r.bag
               and Path(r.bag).exists()]
        seeds = sorted({r.spec.seed for r in sel}, key=lambda s: -1 if s is None else s)
        sel = [r for r in sel if r.spec.seed == (seeds[0] if seeds else None)]
        if not sel:
            continue
        loaded = []
        for r in sel:
            assert r.bag is not None
            with BagReader(r.bag) as reader:
                loaded.append((r.spec.method, load_run(reader, bag_inputs(r.spec.rover))))
        path = folder / f"fig12_{terrain}.png"
        plot_compare(loaded, path, over="x", title=f"Fig. 12: {terrain}")
        out[f"fig12 {terrain}"] = path
        if any(r.spec.rover is not None for r in sel):
            continue                 # the track map knows El-Dorado II's rockers only
        track = folder / f"fig11_{terrain}.png"
        plot_fig11({r.spec.method: str(r.bag) for r in sel if r.spec.method in ("M1", "M3")},
                   terrain, sel[0].spec.seed, track)
        out[f"fig11 {terrain}"] = track
    return out
