"""``experiment compare`` (the main job): a few methods on one terrain, side by side."""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from slipctl.experiments.engine.cluster import EngineOptions, run_specs
from slipctl.experiments.engine.outputs import Outputs
from slipctl.experiments.engine.progress import Progress
from slipctl.experiments.engine.result import RunResult
from slipctl.experiments.engine.spec import RunSpec
from slipctl.experiments.engine.table import ResultTable


def run_line(r: RunResult) -> str:
    """One result as a line of text."""
    def cell(v: float | None, d: int) -> str:
        return "n/a" if v is None or not math.isfinite(v) else f"{v:.{d}f}"
    m, s = r.metrics, r.spec
    seed = "" if s.seed is None else f" seed {s.seed}"
    return (f"{s.terrain}{seed} {s.method}: {r.status}, work {cell(m.effective_work, 1)} J, "
            f"time {cell(m.time, 2)} s, mean speed {cell(m.mean_speed, 4)} m/s (v_d {s.v_d:g}), "
            f"slip spread {cell(m.slip_spread, 4)}")


@dataclass
class CompareReport:
    """The compared runs and their plot."""

    terrain: str
    v_d: float
    runs: list[RunResult]
    wall_time: float
    plot: Path | None = None

    def ratios(self) -> dict[str, tuple[float, float]]:
        """method -> (time, work) relative to M1, for the finished runs."""
        ok = {r.spec.method: r.metrics for r in self.runs if r.ok}
        m1 = ok.get("M1")
        if m1 is None or not (m1.time and m1.effective_work):
            return {}
        return {m: (x.time / m1.time, x.effective_work / m1.effective_work)
                for m, x in ok.items() if m != "M1" and x.time and x.effective_work}

    def text(self) -> str:
        """The comparison as printed."""
        s = self.runs[0].spec if self.runs else None
        window = (f"x0 from {s.x_from:g} m to {s.x_to:g} m" if s else "x0 from 1.5 m to 4 m")
        who = f"{s.rover}: " if s and s.rover else ""
        lines = [f"{who}{self.terrain}, v_d = {self.v_d:g} m/s, {window} (from the bags):"]
        lines += ["  " + run_line(r) for r in self.runs]
        lines += [f"  {m}/M1: time {t:.3f}, work {w:.3f}" for m, (t, w) in self.ratios().items()]
        lines += [f"  bag: {r.bag}" for r in self.runs]
        if self.plot:
            lines.append(f"  plot: {self.plot}")
        return "\n".join(lines)

    def to_json(self) -> dict[str, Any]:
        """Plain data for ``--json``."""
        return {"terrain": self.terrain, "v_d": self.v_d,
                "runs": [r.to_row() for r in self.runs], "wall_time": self.wall_time,
                "lines": [run_line(r) for r in self.runs],
                "plot": str(self.plot) if self.plot else None}


def compare(*, terrain: str, methods: Sequence[str], v_d: float, bag_dir: Path,
            outputs: Outputs, engine: EngineOptions, progress: Progress | None = None,
            plot: Path | None = None, rover: str | None = None,
            base: Mapping[str, Any] | None = None) -> CompareReport:
    """Run the methods on ``terrain``; a Fig. 12-style plot to ``plot`` when given.

    ``rover``: a rover file or shipped rover name (None: El-Dorado II); ``base``: other
    :class:`RunSpec` fields every run shares (``x_end``, ``x_from``, ...).
    """
    specs = [RunSpec(terrain=terrain, method=m, v_d=v_d, rover=rover, **(base or {}))
             for m in methods]
    specs = [s.placed(bag=str(bag_dir / f"{s.label}.mcap")) for s in specs]
    t0 = time.monotonic()
    runs = run_specs(specs, options=engine, table=ResultTable(outputs.folder),
                     progress=progress)
    rep = CompareReport(terrain=terrain, v_d=v_d, runs=runs, wall_time=time.monotonic() - t0)
    ok = [r for r in runs if r.ok and r.bag]
    if plot is not None and ok:
        from slipctl.bag.analysis.inspect import load_run
        from slipctl.bag.analysis.plot import plot_compare
        from slipctl.bag.container.reader import BagReader
        from slipctl.experiments.engine.rover import bag_inputs

        loaded = []
        for r in ok:
            assert r.bag is not None
            with BagReader(r.bag) as reader:
                loaded.append((r.spec.method, load_run(reader, bag_inputs(r.spec.rover))))
        plot.parent.mkdir(parents=True, exist_ok=True)
        who = "" if rover is None else f"{Path(rover).stem}, "
        plot_compare(loaded, plot, over="x",
                     title=f"{who}{terrain}: " + " vs ".join(methods))
        rep.plot = plot
    return rep
