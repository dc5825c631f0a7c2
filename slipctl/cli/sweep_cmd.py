"""``slipctl experiment sweep`` and ``severity``: grids of runs on the dask engine."""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path
from typing import Any

from slipctl.cli.common import positive_float, print_json
from slipctl.cli.experiment_opts import (
    add_batch_options,
    add_rover_option,
    add_run_options,
    engine_from,
    progress_from,
    refuse_rover_docs,
    rover_from,
)


def _csv(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def _seeds(text: str) -> list[int | None]:
    out: list[int | None] = []
    for t in _csv(text):
        if t.lower() == "none":
            out.append(None)
            continue
        try:
            out.append(int(t))
        except ValueError:
            raise argparse.ArgumentTypeError(f"seed {t!r} is not a whole number") from None
    return out


def _floats(text: str) -> list[float]:
    return [positive_float(t) for t in _csv(text)]


def _resume_options(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--resume", action="store_true",
                   help="keep the table's finished runs and run only the others")
    g.add_argument("--fresh", action="store_true", help="start the table again")


def register_sweeps(esub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``sweep`` and ``severity`` to the experiment subcommands."""
    sw = esub.add_parser(
        "sweep", help="a grid of runs (terrain family parameters, soils, v_d, methods, "
                      "controller parameters, seeds) on a dask cluster",
        description="Runs a declarative grid (a sweep file, or the same grid from flags) "
                    "on dask.distributed: every run in its own process and ROS domain, "
                    "results streamed to OUT/runs.csv and OUT/runs.jsonl as runs finish. "
                    "See docs/sweeps.md for the file format and for clusters of hosts.")
    sw.add_argument("spec", nargs="?", help="sweep file (YAML); without it the grid "
                                            "comes from the grid flags below (a file "
                                            "replaces them)")
    sw.add_argument("--terrain", default="bumped_unsymmetrical",
                    help="comma list of terrains, family parameters allowed "
                         "('random_rough?rms=0.03,flat?grade_deg=5')")
    sw.add_argument("--method", default="M1,M3", help="comma list (default M1,M3)")
    sw.add_argument("--seeds", type=_seeds, default=[None],
                    help="comma list of seeds ('none' for the preset's)")
    sw.add_argument("--v-d", type=_floats, default=[0.2], help="comma list of v_d [m/s]")
    sw.add_argument("--soil", default="", help="comma list of soil presets (default: the "
                                               "rover's)")
    add_run_options(sw, "NODE.PARAM=V1[,V2]", "a node parameter axis")
    add_rover_option(sw)
    sw.add_argument("--name", help="sweep name (output folder out/sweeps/NAME)")
    sw.add_argument("--no-bags", action="store_true", help="keep no bags")
    _resume_options(sw)
    add_batch_options(sw, "out/sweeps/NAME")
    sw.set_defaults(func=run_sweep_cmd)

    sv = esub.add_parser(
        "severity", help="the severity study: M1/M2/M3 against terrain severity and grade",
        description="Runs config/sweeps/severity.yaml (terrain families of rising severity "
                    "and grades, M1/M2/M3, seeds) and plots M3/M1 time and M2/M1, M3/M1 "
                    "energy against M1's mean slip, with the line 1 - s and the paper's "
                    "Table 3 points; writes the 'severity' report.")
    sv.add_argument("--spec", default="", help="sweep file (default "
                                               "config/sweeps/severity.yaml)")
    sv.add_argument("--report-only", action="store_true",
                    help="no runs: the report and plots from the table already in --out")
    add_rover_option(sv)
    _resume_options(sv)
    add_batch_options(sv, "out/severity")
    sv.set_defaults(func=run_severity_cmd)


def _summary(results: list[Any], out: Path) -> str:
    counts = Counter(r.status for r in results)
    return (f"{len(results)} runs: " + ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))
            + f"; table {out / 'runs.csv'} and {out / 'runs.jsonl'}")


def _with_rover(sweep: Any, rover: str | None) -> Any:
    """``sweep`` with every run on ``rover`` (None: as it is; a sweep file's own
    ``rover`` axis is how to sweep over rovers)."""
    from dataclasses import replace

    if rover is None:
        return sweep
    runs: dict[str, Any] = {}
    for s in sweep.runs:
        spec = replace(s, rover=rover)
        runs.setdefault(spec.key, spec)
    return replace(sweep, runs=tuple(runs.values()))


def _refuse_unreachable(sweep: Any) -> None:
    """SpeedError (exit 2) when a run of ``sweep`` asks its rover for a v_d above its top
    speed, before any run starts."""
    from slipctl.experiments.engine.rover import refuse_unreachable

    refuse_unreachable((s.v_d, s.rover) for s in sweep.runs if s.method != "RATIO")


def _interrupted(out: Path) -> int:
    import sys

    from slipctl.experiments.engine.table import ResultTable

    n = len(ResultTable(out).rows())
    print(f"interrupted: {n} finished run(s) kept in {out / 'runs.jsonl'}; run the same "
          "command with --resume to continue", file=sys.stderr)
    return 130


def run_sweep_cmd(args: argparse.Namespace) -> int:
    """``experiment sweep``."""
    from slipctl.experiments.engine.sweep import (
        grid_from_flags,
        load_sweep,
        run_sweep,
        sweep_from_mapping,
    )

    rover = rover_from(args)
    if args.spec:
        sweep = load_sweep(args.spec)
    else:
        soils: list[str | None] = list(_csv(args.soil)) or [None]
        data = grid_from_flags(terrains=_csv(args.terrain), methods=_csv(args.method),
                               seeds=args.seeds, v_ds=args.v_d, soils=soils,
                               overrides=dict(args.set),
                               base={"x_end": args.x_end, "x_from": args.x_from,
                                     "x_to": args.x_to})
        sweep = sweep_from_mapping(data, where="flags")
    sweep = _with_rover(sweep, rover)
    _refuse_unreachable(sweep)
    if args.name:
        sweep = type(sweep)(name=args.name, runs=sweep.runs, description=sweep.description,
                            keep_bags=sweep.keep_bags)
    if args.no_bags:
        sweep = type(sweep)(name=sweep.name, runs=sweep.runs, description=sweep.description,
                            keep_bags=False)
    out = Path(args.out.replace("NAME", sweep.name))
    try:
        results = run_sweep(sweep, out=out, engine=engine_from(args), resume=args.resume,
                            fresh=args.fresh,
                            progress=progress_from(args, f"sweep {sweep.name}"))
    except KeyboardInterrupt:
        return _interrupted(out)
    if args.json:
        print_json([r.to_row() for r in results])
    else:
        print(_summary(results, out))
    return 0 if all(r.ok for r in results) else 1


def run_severity_cmd(args: argparse.Namespace) -> int:
    """``experiment severity``."""
    from slipctl.experiments.engine.sweep import load_sweep
    from slipctl.experiments.studies.severity_report import severity_study
    from slipctl.paths import config_dir

    refuse_rover_docs(args, "docs/results.md's severity section")
    rover = rover_from(args)
    spec = Path(args.spec) if args.spec else config_dir() / "sweeps" / "severity.yaml"
    sweep = _with_rover(load_sweep(spec), rover)
    _refuse_unreachable(sweep)
    try:
        rep = severity_study(sweep=sweep, out=Path(args.out),
                             docs=Path(args.docs_dir) if args.write_docs else None,
                             engine=engine_from(args), resume=args.resume, fresh=args.fresh,
                             run=not args.report_only,
                             progress=progress_from(args, "severity"))
    except KeyboardInterrupt:
        return _interrupted(Path(args.out))
    if args.json:
        print_json(rep.to_json())
    else:
        print(rep.markdown)
        print("\n" + _summary(rep.runs, Path(args.out)))
    return 0
