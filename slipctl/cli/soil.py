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
        fit_inputs,
        format_soil,
        motion_attitude,
        soil_entry,
        soil_inputs,
        soil_report,
        write_soil,
    )
    from slipctl.core.errors import DomainError
    from slipctl.core.offline.wheel_slip import SlipSettings

    progress = _Progress(time.monotonic())
    if args.write_soil:
        _refuse_shipped(args.write_soil[0])
    rover = _rover(args.description)
    settings = SlipSettings(window=args.window, v_min=args.v_min,
                            min_turn_radius=args.min_turn_radius, max_gap=args.max_gap,
                            max_offset=args.max_offset, clock_offset=args.clock_offset)
    with BagReader(args.bag) as r:
        try:
            progress("reading the bag")
            run = load_run(r, inputs(args, r))
            progress("slips and loads")
            data = soil_inputs(run, rover, settings, motion_attitude(r, run))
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
