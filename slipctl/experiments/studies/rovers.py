"""``experiment rovers``: M1, M2 and M3 on every shipped rover, one table (docs/rovers.md).

For each rover file (default: every one of config/rovers/) the methods run on one
terrain (default the bumped unsymmetrical one) through the whole ROS graph, as
``experiment compare --rover`` runs them, and the table gives, per rover and method,
over the metric window x0 = x_from..x_to (1.5-4 m): the mean speed, its fluctuation
(the standard deviation of the body's forward speed of /odom in the window), the
slip spread (time mean of max - min of the estimated slips), the effective work and
the traverse time.  Beside it, per rover, an M1 against M3 plot (slips, resistance
moments, speed over x).  ``--write-docs`` rewrites the section ``rovers-runs`` of
docs/rovers.md and copies the plots into docs/.
"""

from __future__ import annotations

import math
import shutil
import textwrap
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from slipctl.experiments.engine.cluster import EngineOptions, run_specs
from slipctl.experiments.engine.outputs import Outputs
from slipctl.experiments.engine.progress import Progress
from slipctl.experiments.engine.result import RunResult
from slipctl.experiments.engine.spec import RunSpec
from slipctl.experiments.engine.table import ResultTable

SECTION = "rovers-runs"
METHODS = ("M1", "M2", "M3")


def shipped_rovers() -> list[str]:
    """The names of the rover files of config/rovers/, sorted."""
    from slipctl.paths import config_dir

    return sorted(p.stem for p in (config_dir() / "rovers").glob("*.yaml"))


def rover_specs(rovers: Sequence[str], *, terrain: str, methods: Sequence[str], v_d: float,
                bag_dir: Path, base: Mapping[str, Any] | None = None) -> list[RunSpec]:
    """One run per rover and method; bags under ``bag_dir`` (``base``: other fields)."""
    specs = [RunSpec(terrain=terrain, method=m, v_d=v_d, rover=r, **(base or {}))
             for r in rovers for m in methods]
    return [s.placed(bag=str(bag_dir / f"{s.label}.mcap")) for s in specs]


def speed_fluctuation(result: RunResult) -> float | None:
    """Standard deviation of the body's forward speed [m/s] in the run's metric window,
    from its bag (None without a bag, a window or odometry)."""
    from slipctl.bag.analysis.inspect import load_run, summary
    from slipctl.bag.container.reader import BagReader
    from slipctl.core.errors import DomainError
    from slipctl.experiments.engine.rover import bag_inputs

    if not result.bag or not Path(result.bag).exists():
        return None
    s = result.spec
    try:
        with BagReader(result.bag) as reader:
            inputs = bag_inputs(s.rover)
            run = load_run(reader, inputs)
            window = summary(reader, s.x_from, s.x_to, inputs, run)["window"]
    except (DomainError, OSError):
        return None
    if run.v_body is None:
        return None
    t, v = run.v_body.t, run.v_body.v
    sel = (t >= window["t_from_s"]) & (t <= window["t_to_s"]) & np.isfinite(v)
    return float(np.std(v[sel])) if sel.sum() >= 2 else None


@dataclass
class RoversReport:
    """The runs of every rover, their speed fluctuations, the plots and the table."""

    terrain: str
    v_d: float
    runs: list[RunResult]
    fluctuation: dict[str, float | None]           # spec key -> [m/s]
    wall_time: float
    plots: dict[str, Path] = field(default_factory=dict)   # rover -> M1 vs M3 plot

    def rows(self) -> list[dict[str, Any]]:
        """One plain row per run: rover, method, status and the table's figures."""
        out = []
        for r in self.runs:
            m = r.metrics
            out.append({"rover": r.spec.rover, "method": r.spec.method, "status": r.status,
                        "mean_speed": m.mean_speed, "speed_std": self.fluctuation.get(
                            r.spec.key), "slip_spread": m.slip_spread,
                        "effective_work": m.effective_work, "time": m.time,
                        "bag": r.bag})
        return out

    def table(self) -> str:
        """The Markdown table."""
        def cell(v: float | None, d: int) -> str:
            return "n/a" if v is None or not math.isfinite(v) else f"{v:.{d}f}"
        lines = ["| rover | method | v mean [m/s] | v fluctuation [m/s] | slip spread [-] "
                 "| effective work [J] | time [s] | work / M1 | status |",
                 "|---|---|---|---|---|---|---|---|---|"]
        m1 = {r["rover"]: r["effective_work"] for r in self.rows() if r["method"] == "M1"}
        for row in self.rows():
            base = m1.get(row["rover"])
            ratio = (row["effective_work"] / base if base and row["effective_work"]
                     is not None else None)
            lines.append(
                f"| {row['rover']} | {row['method']} | {cell(row['mean_speed'], 4)} "
                f"| {cell(row['speed_std'], 4)} | {cell(row['slip_spread'], 4)} "
                f"| {cell(row['effective_work'], 1)} | {cell(row['time'], 2)} | {cell(ratio, 3)} "
                f"| {row['status']} |")
        return "\n".join(lines) + "\n"

    def markdown(self) -> str:
        """The section: how it was made, the table, the plots."""
        s = self.runs[0].spec if self.runs else RunSpec(terrain=self.terrain, method="M1")
        head = (f"Generated by `slipctl experiment rovers --write-docs`: each shipped rover "
                f"on `{self.terrain}`, v_d = {self.v_d:g} m/s, through the whole ROS graph "
                "(sim bridge in lockstep, the controller nodes with the rover file, the "
                f"path follower, the recorder); every figure from the bags, x0 = "
                f"{s.x_from:g}-{s.x_to:g} m. v fluctuation: standard deviation of the "
                "body's forward speed (/odom) in that window; slip spread: time mean of "
                "max - min of the estimated wheel slips; effective work: the integral of "
                f"the wheels' T omega. {len(self.runs)} runs, {self.wall_time:.0f} s of "
                "wall time.")
        body = [textwrap.fill(head, width=88, break_on_hyphens=False), "", self.table()]
        for rover, p in self.plots.items():
            body += [f"![{rover}: M1 vs M3]({p.name})", ""]
        return "\n".join(body)

    def to_json(self) -> dict[str, Any]:
        """Plain data for ``--json``."""
        return {"terrain": self.terrain, "v_d": self.v_d, "rows": self.rows(),
                "runs": [r.to_row() for r in self.runs], "wall_time": self.wall_time,
                "plots": {k: str(v) for k, v in self.plots.items()}}


def _plot(runs: Sequence[RunResult], rover: str, path: Path) -> Path | None:
    """M1 against M3 of one rover, like ``experiment compare``'s plot."""
    from slipctl.bag.analysis.inspect import load_run
    from slipctl.bag.analysis.plot import plot_compare
    from slipctl.bag.container.reader import BagReader
    from slipctl.experiments.engine.rover import bag_inputs

    sel = [r for r in runs if r.spec.rover == rover and r.spec.method in ("M1", "M3")
           and r.ok and r.bag and Path(r.bag).exists()]
    if len(sel) < 2:
        return None
    loaded = []
    for r in sel:
        assert r.bag is not None
        with BagReader(r.bag) as reader:
            loaded.append((r.spec.method, load_run(reader, bag_inputs(rover))))
    plot_compare(loaded, path, over="x", title=f"{rover}, {sel[0].spec.terrain}: M1 vs M3")
    return path


def rovers_study(*, rovers: Sequence[str], terrain: str = "bumped_unsymmetrical",
                 methods: Sequence[str] = METHODS, v_d: float = 0.2, bag_dir: Path,
                 outputs: Outputs, engine: EngineOptions, progress: Progress | None = None,
                 base: Mapping[str, Any] | None = None, plots: bool = True
                 ) -> RoversReport:
    """Run ``methods`` on every rover of ``rovers`` (names or files, as ``--rover``);
    write ``rovers.md`` and the plots to ``outputs`` and, with its docs folder, the
    section ``rovers-runs`` of docs/rovers.md."""
    from slipctl.docsgen import update_section

    specs = rover_specs(rovers, terrain=terrain, methods=methods, v_d=v_d, bag_dir=bag_dir,
                        base=base)
    t0 = time.monotonic()
    runs = run_specs(specs, options=engine, table=ResultTable(outputs.folder),
                     progress=progress)
    rep = RoversReport(terrain=terrain, v_d=v_d, runs=runs,
                       fluctuation={r.spec.key: speed_fluctuation(r) for r in runs},
                       wall_time=time.monotonic() - t0)
    if plots:
        for rover in dict.fromkeys(s.rover for s in specs):
            assert rover is not None
            name = Path(rover).stem
            p = _plot(runs, rover, outputs.path(f"rovers_{name}_M1_M3.png"))
            if p is not None:
                rep.plots[name] = p
    text = rep.markdown()
    outputs.path("rovers.md").write_text(text.rstrip() + "\n")
    if outputs.docs is not None:
        update_section(outputs.docs / "rovers.md", SECTION, text, title="Rovers")
        for p in rep.plots.values():
            if p.parent.resolve() != outputs.docs.resolve():
                shutil.copyfile(p, outputs.docs / p.name)
    return rep
