"""``slipctl bag soil``: the soil a recorded drive determines (docs/soil.md).

Registered by :mod:`slipctl.cli.bag`; the analysis is
:mod:`slipctl.bag.analysis.soil_id`, the fit :mod:`slipctl.core.soil.fit`.  Stage lines
go to stderr once the command has run for :data:`PROGRESS_AFTER` seconds.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from slipctl.bag.cliargs import damage_argument, input_arguments, slip_arguments
from slipctl.bag.container.reader import BagReader
from slipctl.cli.common import print_json

#: Seconds after which the stages are announced on stderr.
PROGRESS_AFTER = 2.0


def bag_soil_parser(bs: Any) -> argparse.ArgumentParser:
    """Add ``bag soil`` to the ``bag`` subcommands ``bs``; returns its parser."""
    so: argparse.ArgumentParser = bs.add_parser(
        "soil", help="identify the soil from wheel torques, slips and loads (docs/soil.md)",
        description="Fits the parameters of the wheel-soil model (Eq. 1-6) that the drive "
                    "determines, from the wheel efforts (JointState effort [N m]), the slips "
                    "of 'bag slip' and each wheel's load from the rover file's quasi-static "
                    "model at the measured pitch; the rest stay at the rover file's soil, "
                    "with the reason. Needs a rover file (--rover, default eldorado2). "
                    "Exit 1 when the fit does not converge.")
    so.add_argument("bag")
    so.add_argument("--json", action="store_true", help="print JSON")
    so.add_argument("--write-soil", nargs=2, default=None, metavar=("FILE", "NAME"),
                    help="write the fitted soil as entry NAME of a soils.yaml-shaped FILE "
                         "(added to it if it exists; never the shipped config/soils.yaml)")
    so.add_argument("--effort-unit", choices=("N*m", "A"), default="N*m",
                    help="unit of the wheel joints' effort: the wheel torque (default) or "
                         "the motor current [A], then times --torque-constant and "
                         "--gear-ratio")
    so.add_argument("--torque-constant", type=float, default=None, metavar="KT",
                    help="the motor's torque constant [N*m/A] (with --effort-unit A)")
    so.add_argument("--terrain", default=None, metavar="NAME",
                    help="a terrain map of config/terrains.yaml under the drive, in the "
                         "odometry's frame (a simulated drive's terrain): on rough ground "
                         "the 3D balance stands each wheel on the map's normal under it, "
                         "tilted across the axle as the ground is (docs/soil.md)")
    so.add_argument("--terrain-seed", type=int, default=None, metavar="N",
                    help="the random terrain's seed (default: the preset's)")
    input_arguments(so)
    slip_arguments(so)
    damage_argument(so)
    return so


class _Progress:
    """Stage lines on stderr, only once the command has taken a while."""

    def __init__(self, start: float) -> None:
        self.start = start

    def __call__(self, line: str) -> None:
        elapsed = time.monotonic() - self.start
        if elapsed >= PROGRESS_AFTER:
            print(f"slipctl bag soil: [{elapsed:5.1f} s] {line}", file=sys.stderr, flush=True)


def _rover(spec: str | None) -> Any:
    from slipctl.bag.analysis.signals import SignalError
    from slipctl.core.rover.locate import DEFAULT_ROVER, rover_file_path
    from slipctl.core.rover.rover_file import is_rover_file, load_rover_file

    path = rover_file_path(spec or DEFAULT_ROVER)
    if spec == "bag" or path.suffix.lower() in (".urdf", ".xacro"):
        raise SignalError(f"--rover {spec}: bag soil needs a rover file (docs/rovers.md): "
                          "its wheel, soil and masses give the model, the prior and the loads")
    if path.suffix.lower() in (".yaml", ".yml") and path.exists():
        import yaml

        try:
            doc = yaml.safe_load(path.read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise SignalError(f"--rover {spec}: cannot read it ({exc})") from None
        if not is_rover_file(doc):
            raise SignalError(f"--rover {spec}: not a rover file (docs/rovers.md): bag soil "
                              "needs its wheel, soil and masses")
    return load_rover_file(path)


def _refuse_shipped(path: str) -> None:
    from slipctl.bag.analysis.signals import SignalError
    from slipctl.paths import config_dir

    target = Path(path).resolve()
    shipped = (config_dir() / "soils.yaml").resolve()
    if target == shipped:
        raise SignalError(f"--write-soil {path}: that is the shipped {shipped}; write your "
                          "own file and copy the entry over if you mean to")


def run_bag_soil(args: argparse.Namespace, inputs: Callable[..., Any],
                 finish: Callable[..., int], issues: Callable[[BagReader], list[str]]) -> int:
    """``bag soil``: load, slip, loads, fit, report (``inputs``, ``finish``, ``issues``:
    the bag command's helpers for the input options and the damage report)."""
    from slipctl.bag.analysis.signals import load_run
    from slipctl.bag.analysis.soil_id import (
        chain_motion,
        effort_factor,
        fit_inputs,
        format_soil,
        motion_attitude,
        scaled_efforts,
        soil_entry,
        soil_inputs,
        soil_report,
        suspension_motion,
        write_soil,
    )
    from slipctl.core.errors import DomainError
    from slipctl.core.offline.wheel_slip import SlipSettings
    from slipctl.core.terrain.heightfield import load_terrain

    progress = _Progress(time.monotonic())
    if args.write_soil:
        _refuse_shipped(args.write_soil[0])
    rover = _rover(args.description)
    terrain = (load_terrain(args.terrain, args.terrain_seed) if args.terrain is not None
               else None)
    factor = effort_factor(args.effort_unit, args.torque_constant, args.gear_ratio)
    settings = SlipSettings(window=args.window, v_min=args.v_min,
                            min_turn_radius=args.min_turn_radius, max_gap=args.max_gap,
                            max_offset=args.max_offset, clock_offset=args.clock_offset)
    with BagReader(args.bag) as r:
        try:
            progress("reading the bag")
            run = scaled_efforts(load_run(r, inputs(args, r)), factor)
            progress("slips and loads")
            data = soil_inputs(run, rover, settings, motion_attitude(r, run),
                               suspension=suspension_motion(r, run, rover),
                               chain=chain_motion(r, run, rover), terrain=terrain)
        except DomainError:
            if issues(r) and not args.allow_damaged:
                return finish([r], args)
            raise
        progress(f"fitting {len(data.samples)} wheel samples")
        fit = fit_inputs(data)
        progress("done")
        d = soil_report(data, fit)
        d["bag"] = str(r.path)
        if args.write_soil:
            entry = soil_entry(fit, f"{args.write_soil[1]} (identified from {r.path})")
            d["written"] = str(write_soil(args.write_soil[0], args.write_soil[1], entry))

        def emit() -> None:
            if args.json:
                print_json(d)
            else:
                print(format_soil(d))
                if args.write_soil:
                    print(f"written: {d['written']} (soil {args.write_soil[1]})")

        code = finish([r], args, emit)
        return code if fit.converged or code else 1


def register_soil_study(esub: Any) -> None:
    """Add ``experiment soil``: identification against a known soil (docs/soil.md)."""
    from slipctl.experiments.studies.soil_id import CASES, DEFAULT_CASES

    so: argparse.ArgumentParser = esub.add_parser(
        "soil", help="soil identification against a known soil (issue 30's goals)",
        description="Records El-Dorado II RATIO runs on soils that are not presets (the "
                    "rover file's soil changed, given inline in a copy of the rover file), "
                    "identifies each bag by 'bag soil' with noise on the efforts and "
                    "prints identified against true; writes soil_id.md, soil_id.png "
                    "(identified against true over distance) and soil_id.json to --out.")
    so.add_argument("--cases", default=",".join(DEFAULT_CASES),
                    help=f"comma list of {', '.join(CASES)} (default "
                         f"{','.join(DEFAULT_CASES)})")
    so.add_argument("--noise", type=float, default=0.03,
                    help="relative effort noise [-] (default 0.03)")
    so.add_argument("--step", type=float, default=0.5,
                    help="distance step of the refits over distance [m] (default 0.5)")
    so.add_argument("--out", default="out/soil_id", help="output folder")
    so.add_argument("--reuse", action="store_true",
                    help="identify the bags of an earlier run in --out instead of recording")
    so.add_argument("--live", action="store_true",
                    help="instead: the soil_estimator's live estimate on the slope and the "
                         "rough bags against bag soil, and across a soil change (slope then "
                         "slope_b as one drive); writes soil_live.md, .png, .json")
    so.add_argument("--rough-change", action="store_true",
                    help="with --live, instead: the soil change on rough ground (one drive, "
                         "rough_patch: the soil changing at x = 5 m) over --seeds; writes "
                         "soil_rough_change.md, .png, .json")
    so.add_argument("--joined", action="store_true",
                    help="--rough-change: the rough and rough_b bags joined instead of "
                         "the one rough_patch drive (its soil changing at x = 5 m)")
    so.add_argument("--change-case", default="rough_patch",
                    choices=("rough_patch", "rough_patch_rev", "rough_patch_c", "slope_patch"),
                    help="--rough-change: the one drive whose soil changes (default "
                         "rough_patch; rough_patch_rev: the same drive, rough_b's soil first, then "
                         "rough's; slope_patch: the climb, the soil changing at x = 2 m)")
    so.add_argument("--fresh", metavar="CASE", choices=tuple(CASES),
                    help="with --live, instead: the live estimate from the start of the "
                         "one-soil CASE's drive over --seeds (whether a soil is identifiable "
                         "before it is a change's new soil); writes soil_fresh_CASE.md, .json")
    so.add_argument("--period", type=float, default=5.0,
                    help="--rough-change: bag seconds between the replay's fits "
                         "(default 5.0)")
    so.add_argument("--seeds", default="1,2,3",
                    help="--rough-change: comma list of effort-noise seeds (default 1,2,3)")
    so.add_argument("--window-distance", type=float, default=3.0,
                    help="--live: the estimate's window [m] (default 3.0, the node's)")
    so.add_argument("--terrain-map", action="store_true",
                    help="identify with each case's terrain as the map of 'bag soil "
                         "--terrain' (the ground's normals under the wheels on rough "
                         "ground)")
    so.add_argument("--json", action="store_true", help="print JSON")
    so.set_defaults(func=run_soil_study)


def run_soil_study(args: argparse.Namespace) -> int:
    """``experiment soil``: 0 when every run recorded and was identified."""
    import json

    from slipctl.cli.common import UsageError
    from slipctl.experiments.studies.soil_id import CASES, plot, study_case, table

    names = [c.strip() for c in args.cases.split(",") if c.strip()]
    unknown = [n for n in names if n not in CASES]
    if unknown or not names:
        raise UsageError(f"--cases {args.cases!r}: unknown {unknown}; known: "
                         f"{', '.join(CASES)}")
    if not (0.0 <= args.noise < 1.0 and args.step > 0.0):
        raise UsageError(f"--noise {args.noise} must be in [0, 1), --step {args.step} > 0")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.live:
        return _live_study(args, out)
    results = []
    for n in names:
        print(f"slipctl experiment soil: case {n}", file=sys.stderr, flush=True)
        results.append(study_case(n, out, args.noise, args.reuse, args.step,
                                  args.terrain_map))
    text = table(results, args.noise)
    png = plot(results, out / "soil_id.png")
    (out / "soil_id.md").write_text(text + "\n\n![identified against true](soil_id.png)\n")
    (out / "soil_id.json").write_text(json.dumps(
        {"noise": args.noise, "results": results}, indent=2, default=float))
    if args.json:
        print_json({"noise": args.noise, "results": results})
    else:
        print(text)
        print(f"written: {out / 'soil_id.md'}, {png}, {out / 'soil_id.json'}")
    return 0 if all(r["run"] in ("ok", "reused", "time_limit") for r in results) else 1


def _live_study(args: argparse.Namespace, out: Path) -> int:
    """``experiment soil --live``."""

    from slipctl.cli.common import UsageError
    from slipctl.experiments.studies.soil_live import live_plot, live_table, study_live

    if not args.window_distance > 0.0:
        raise UsageError(f"--window-distance {args.window_distance} must be > 0")
    if args.fresh:
        return _fresh(args, out)
    if args.rough_change:
        return _rough_change(args, out)
    d = study_live(out, args.noise, args.window_distance, args.reuse)
    text = live_table(d)
    png = live_plot(d, out / "soil_live.png")
    return _written(args, out / "soil_live", d, text,
                    "\n\n![live against true](soil_live.png)", png)


def _seeds(args: argparse.Namespace) -> list[int]:
    """--seeds as integers (a UsageError when none or not integers)."""
    from slipctl.cli.common import UsageError

    try:
        seeds = [int(x) for x in args.seeds.split(",") if x.strip()]
    except ValueError as exc:
        raise UsageError(f"--seeds {args.seeds!r}: {exc}") from exc
    if not seeds:
        raise UsageError(f"--seeds {args.seeds!r}: no seed")
    return seeds


def _fresh(args: argparse.Namespace, out: Path) -> int:
    """``experiment soil --live --fresh CASE``."""
    from slipctl.cli.common import UsageError
    from slipctl.experiments.studies.soil_live import fresh_drive, fresh_table

    if not args.period > 0.0:
        raise UsageError(f"--period {args.period} must be > 0")
    d = fresh_drive(out, args.fresh, args.noise, args.window_distance, args.reuse,
                    _seeds(args), args.period)
    return _written(args, out / f"soil_fresh_{args.fresh}", d, fresh_table(d))


def _rough_change(args: argparse.Namespace, out: Path) -> int:
    """``experiment soil --live --rough-change``."""

    from slipctl.cli.common import UsageError
    from slipctl.experiments.studies.soil_live import (
        rough_change,
        rough_change_plot,
        rough_change_table,
    )

    seeds = _seeds(args)
    if not args.period > 0.0:
        raise UsageError(f"--period {args.period} must be > 0")
    d = rough_change(out, args.noise, args.window_distance, args.reuse, seeds, args.period,
                     joined=args.joined, case=args.change_case)
    text = rough_change_table(d)
    stem = ("soil_rough_change" if args.joined or args.change_case == "rough_patch"
            else {"rough_patch_rev": "soil_rough_change_rev",
                  "rough_patch_c": "soil_rough_change_c"}.get(args.change_case,
                                                                  "soil_slope_change"))
    png = rough_change_plot(d, out / f"{stem}.png")
    return _written(args, out / stem, d, text,
                    f"\n\n![live against true over distance]({stem}.png)", png)


def _written(args: argparse.Namespace, stem: Path, d: Any, text: str, md_tail: str = "",
             *also: Path) -> int:
    """``stem``.md (the table ``text``, then ``md_tail``) and ``stem``.json written; the
    JSON printed with ``--json``, else the table and the files written (``also`` too)."""
    import json

    md, js = stem.with_suffix(".md"), stem.with_suffix(".json")
    md.write_text(text + md_tail + "\n")
    js.write_text(json.dumps(d, indent=2, default=float))
    if args.json:
        print_json(d)
    else:
        print(text)
        print("written: " + ", ".join(str(f) for f in (md, *also, js)))
    return 0
