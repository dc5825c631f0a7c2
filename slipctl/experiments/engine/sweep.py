"""Declarative sweeps: a grid of runs from a YAML file (or the same grid from flags).

A sweep file::

    name: my_sweep                  # output folder out/sweeps/NAME (default: file stem)
    description: what it studies
    bags: true                      # keep a bag per run (default true)
    base: {v_d: 0.2, x_end: 4.1}    # fields every run shares
    grids:                          # the union of these cartesian products
      - terrain:                    # strings or mappings; a list value is an axis
          - bumped_unsymmetrical?grade_deg=5
          - {preset: random_rough, rms: [0.01, 0.02], grade_deg: 0}
        method: [M1, M2, M3]
        seed: [1, 2, 3]
        soil: [lunar_regolith_sim_ishigami2007_fig7cal]
        overrides: {velocity_compensator.kd: [0.0, 2.0]}   # or a list of mappings

Every axis is a field of :class:`~slipctl.experiments.engine.spec.RunSpec` (``bag`` and
``domain_id`` excepted).  ``grid:`` (one mapping) may stand for ``grids:``.  Each
run is validated before anything starts: the terrain's preset and family
parameters, the soil, every field; errors name the grid, the field and the value.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import yaml

from slipctl.core.errors import DomainError
from slipctl.core.rover.params import soil_preset
from slipctl.core.terrain.family import apply_params, parse_terrain
from slipctl.core.validation import ParameterError
from slipctl.experiments.engine.cluster import EngineOptions, run_specs
from slipctl.experiments.engine.progress import Progress
from slipctl.experiments.engine.result import RunResult
from slipctl.experiments.engine.spec import PLACEMENT, RunSpec, RunSpecError
from slipctl.experiments.engine.table import ResultTable
from slipctl.paths import config_dir

TOP_KEYS = ("name", "description", "bags", "base", "grid", "grids")
AXES = tuple(f.name for f in fields(RunSpec) if f.name not in PLACEMENT)


class SweepError(DomainError):
    """A sweep file or grid is malformed; the message names where."""


@dataclass(frozen=True)
class Sweep:
    """A named list of runs and whether their bags are kept."""

    name: str
    runs: tuple[RunSpec, ...]
    description: str = ""
    keep_bags: bool = True

    def placed(self, bag_dir: Path | None) -> list[RunSpec]:
        """The runs with their bag paths under ``bag_dir`` (None: no bags kept)."""
        if bag_dir is None or not self.keep_bags:
            return [s.placed(bag=None) for s in self.runs]
        return [s.placed(bag=str(bag_dir / f"{s.label}-{s.key[:8]}.mcap")) for s in self.runs]


def load_sweep(path: str | Path) -> Sweep:
    """The sweep of a YAML file; SweepError names what is wrong."""
    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise SweepError(f"cannot read sweep file {p}: {exc}") from exc
    if not isinstance(data, Mapping):
        raise SweepError(f"{p}: a sweep file is a mapping with {', '.join(TOP_KEYS)}")
    return sweep_from_mapping(data, default_name=p.stem, where=str(p))


def sweep_from_mapping(data: Mapping[str, Any], *, default_name: str = "sweep",
                       where: str = "sweep") -> Sweep:
    """The sweep of a mapping of the sweep-file form."""
    unknown = sorted(set(data) - set(TOP_KEYS))
    if unknown:
        raise SweepError(f"{where}: unknown key(s) {', '.join(unknown)}; known: "
                         f"{', '.join(TOP_KEYS)}")
    if ("grid" in data) == ("grids" in data):
        raise SweepError(f"{where}: give either 'grid' (one mapping) or 'grids' (a list)")
    grids = [data["grid"]] if "grid" in data else data["grids"]
    if not isinstance(grids, list) or not grids:
        raise SweepError(f"{where}: 'grids' must be a non-empty list of mappings")
    base = data.get("base") or {}
    if not isinstance(base, Mapping):
        raise SweepError(f"{where}: 'base' must be a mapping of run fields")
    runs: dict[str, RunSpec] = {}
    for n, grid in enumerate(grids):
        for spec in expand(grid, base, where=f"{where}: grid {n + 1}"):
            runs.setdefault(spec.key, spec)
    name = str(data.get("name") or default_name)
    if not name.replace("_", "").replace("-", "").isalnum():
        raise SweepError(f"{where}: name {name!r} must be letters, digits, '_' or '-'")
    return Sweep(name=name, runs=tuple(runs.values()),
                 description=str(data.get("description") or ""),
                 keep_bags=bool(data.get("bags", True)))


def expand(grid: Any, base: Mapping[str, Any], *, where: str) -> list[RunSpec]:
    """The runs of one grid: the cartesian product of its axes over ``base``."""
    if not isinstance(grid, Mapping) or not grid:
        raise SweepError(f"{where}: a grid is a non-empty mapping of run fields to lists")
    for key in [*grid, *base]:
        if key not in AXES:
            raise SweepError(f"{where}: {key!r} is not a run field; fields: {', '.join(AXES)}")
    axes: dict[str, list[Any]] = {}
    for key, value in grid.items():
        if key == "terrain":
            axes[key] = _terrains(value, where)
        elif key == "overrides":
            axes[key] = _overrides(value, where)
        else:
            axes[key] = list(value) if isinstance(value, list) else [value]
        if not axes[key]:
            raise SweepError(f"{where}: axis {key!r} is empty")
    if "terrain" not in axes and "terrain" in base:
        axes["terrain"] = _terrains(base["terrain"], where)
    out = []
    for combo in itertools.product(*axes.values()):
        fields_ = {**base, **dict(zip(axes, combo, strict=True))}
        try:
            spec = RunSpec.from_dict(fields_)
        except RunSpecError as exc:
            raise SweepError(f"{where}: {exc}") from exc
        check_runnable(spec, where)
        out.append(spec)
    return out


def _terrains(value: Any, where: str) -> list[str]:
    """Terrain strings of a ``terrain`` axis (strings, or mappings with list axes)."""
    items = value if isinstance(value, list) else [value]
    out: list[str] = []
    for item in items:
        if isinstance(item, str):
            out.append(item)
        elif isinstance(item, Mapping) and "preset" in item:
            params = {k: v if isinstance(v, list) else [v] for k, v in item.items()
                      if k != "preset"}
            for combo in itertools.product(*params.values()):
                query = "&".join(f"{k}={v}" for k, v in zip(params, combo, strict=True))
                out.append(f"{item['preset']}?{query}" if query else str(item["preset"]))
        else:
            raise SweepError(f"{where}: terrain {item!r} is neither a string nor a mapping "
                             "with 'preset'")
    return out


def _overrides(value: Any, where: str) -> list[dict[str, Any]]:
    """Override sets of an ``overrides`` axis: a list of mappings, or a mapping of lists."""
    if isinstance(value, list):
        if not all(isinstance(v, Mapping) for v in value):
            raise SweepError(f"{where}: 'overrides' as a list holds mappings "
                             "{node.parameter: value}")
        return [dict(v) for v in value]
    if isinstance(value, Mapping):
        keys = list(value)
        lists = [v if isinstance(v, list) else [v] for v in value.values()]
        return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*lists)]
    raise SweepError(f"{where}: 'overrides' must be a mapping or a list of mappings")


def check_runnable(spec: RunSpec, where: str = "run") -> None:
    """Refuse a spec whose terrain preset, family parameters, soil or rover file do not
    exist (or, the rover file, cannot be read)."""
    req = parse_terrain(spec.terrain)
    try:
        presets = yaml.safe_load((config_dir() / "terrains.yaml").read_text())["terrains"]
    except (OSError, KeyError, TypeError, yaml.YAMLError) as exc:
        raise SweepError(f"cannot read the terrain presets: {exc}") from exc
    if req.preset not in presets:
        raise SweepError(f"{where}: terrain {spec.terrain!r}: unknown preset {req.preset!r}; "
                         f"known: {', '.join(sorted(presets))}")
    try:
        apply_params(spec.terrain, presets[req.preset], dict(req.params))
        if spec.soil is not None:
            soil_preset(spec.soil)
        if spec.rover is not None:
            from slipctl.experiments.engine.rover import rover_model

            rover_model(spec.rover)
    except (ParameterError, DomainError) as exc:
        raise SweepError(f"{where}: {exc}") from exc


def grid_from_flags(*, terrains: Sequence[str], methods: Sequence[str],
                    seeds: Sequence[int | None], v_ds: Sequence[float],
                    soils: Sequence[str | None], overrides: Mapping[str, Sequence[Any]],
                    base: Mapping[str, Any]) -> dict[str, Any]:
    """The sweep mapping of ``experiment sweep``'s flags (the same grid a file gives)."""
    grid: dict[str, Any] = {"terrain": list(terrains), "method": list(methods),
                            "seed": list(seeds), "v_d": list(v_ds), "soil": list(soils)}
    if overrides:
        grid["overrides"] = {k: list(v) for k, v in overrides.items()}
    return {"name": "flags", "base": dict(base), "grid": grid}


def run_sweep(sweep: Sweep, *, out: Path, engine: EngineOptions, resume: bool = False,
              fresh: bool = False, progress: Progress | None = None) -> list[RunResult]:
    """Run ``sweep`` into the table ``out/runs.{jsonl,csv}`` (bags under ``out/bags``).

    Raises SweepError when the table already holds rows and neither ``resume`` (skip
    the runs that have a result) nor ``fresh`` (start again) is given.
    """
    table = ResultTable(out)
    if table.exists() and not (resume or fresh):
        raise SweepError(f"{table.jsonl} already holds results: pass --resume to continue "
                         "the sweep or --fresh to start it again")
    specs = sweep.placed(out / "bags" if sweep.keep_bags else None)
    return run_specs(specs, options=engine, table=table, resume=resume, progress=progress)
