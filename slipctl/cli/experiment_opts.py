"""Options every batch command of ``slipctl experiment`` shares, and what they build."""

from __future__ import annotations

import argparse
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from slipctl.cli.common import positive_float
from slipctl.experiments.engine.cluster import EngineOptions
from slipctl.experiments.engine.outputs import Outputs
from slipctl.experiments.engine.progress import Progress


def parse_set(text: str) -> tuple[str, list[Any]]:
    """``node.param=v1,v2`` -> ("node.param", [v1, v2]), values read as YAML scalars."""
    import yaml

    key, eq, values = text.partition("=")
    if not eq or key.count(".") != 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not node_name.parameter=VALUE[,VALUE]")
    try:
        return key.strip(), [yaml.safe_load(v) for v in values.split(",")]
    except yaml.YAMLError:
        raise argparse.ArgumentTypeError(f"{text!r}: cannot read the values") from None


def add_run_options(p: argparse.ArgumentParser, set_metavar: str, set_help: str) -> None:
    """The options of what one closed-loop run is, shared by ``run`` and ``sweep``:
    ``--set`` node parameters and the traverse window [m]."""
    p.add_argument("--set", type=parse_set, action="append", default=[],
                   metavar=set_metavar, help=set_help)
    p.add_argument("--x-end", type=positive_float, default=4.1,
                   help="a run ends when the body passes this x [m] (default 4.1)")
    p.add_argument("--x-from", type=float, default=1.5, help="metric window start [m]")
    p.add_argument("--x-to", type=float, default=4.0, help="metric window end [m]")


def positive_int(text: str) -> int:
    """argparse type: a whole number >= 1."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 1")
    return v


def add_batch_options(p: argparse.ArgumentParser, out: str, jobs: int = 2) -> None:
    """Engine, output and display options (``out``: the default output folder)."""
    g = p.add_argument_group("running")
    g.add_argument("--jobs", type=positive_int, default=jobs,
                   help=f"worker processes of the local dask cluster, one run each at a "
                        f"time, each run in its own process and ROS domain (default {jobs})")
    g.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run on an existing dask cluster instead (docs/sweeps.md)")
    g.add_argument("--run-timeout", type=float, default=3600.0, metavar="S",
                   help="kill a run after this much wall time [s] (default 3600)")
    g.add_argument("--return-bags", action="store_true",
                   help="workers send the bags back to this host (no shared folder)")
    o = p.add_argument_group("output")
    o.add_argument("--out", default=out, help=f"output folder: report, plots and the runs "
                                              f"table runs.csv / runs.jsonl (default {out})")
    o.add_argument("--write-docs", action="store_true",
                   help="also regenerate this command's sections of docs/results.md "
                        "(and docs/BENCHMARKS.md) and its plots in docs/")
    o.add_argument("--docs-dir", default="docs", help="documentation folder for "
                                                      "--write-docs (default docs)")
    o.add_argument("--json", action="store_true", help="print JSON instead of text")
    o.add_argument("--quiet", action="store_true", help="no progress on stderr")
    o.add_argument("--verbose", action="store_true",
                   help="show the runs' own output (node INFO lines, run progress)")


def engine_from(args: argparse.Namespace) -> EngineOptions:
    """The engine options of the parsed flags."""
    return EngineOptions(jobs=args.jobs, scheduler=args.scheduler, verbose=args.verbose,
                         run_timeout=args.run_timeout, return_bags=args.return_bags)


def outputs_from(args: argparse.Namespace) -> Outputs:
    """The output folders of the parsed flags."""
    return Outputs(Path(args.out), Path(args.docs_dir) if args.write_docs else None)


def progress_from(args: argparse.Namespace, title: str) -> Progress | None:
    """A progress display on stderr, or None with --quiet."""
    return None if args.quiet else Progress(title)


def add_rover_option(p: argparse.ArgumentParser) -> None:
    """``--rover FILE``: the rover every run of the command simulates and controls."""
    p.add_argument("--rover", metavar="FILE",
                   help="rover file (docs/rovers.md) or the name of a shipped one of "
                        "config/rovers/ (eldorado2, rocker_bogie6, skid4); the sim bridge "
                        "and the controller nodes drive that rover, with its own limits "
                        "(default: El-Dorado II, config/rovers/eldorado2.yaml)")


def rover_from(args: argparse.Namespace) -> str | None:
    """The ``--rover`` of the parsed flags, checked (None when not given).

    Raises RoverFileError (exit status 2, one line) naming a missing or bad file."""
    from slipctl.experiments.engine.rover import rover_argument

    text = getattr(args, "rover", None)
    return None if not text else rover_argument(text)


def refuse_unreachable(runs: Iterable[tuple[float, str | None]]) -> None:
    """SpeedError (exit status 2, one line ending ``use --v-d``) when a (v_d [m/s],
    rover) pair asks for more than the rover's top speed; before anything starts."""
    from slipctl.experiments.engine.rover import refuse_unreachable as refuse

    refuse(runs)


def refuse_rover_docs(args: argparse.Namespace, what: str) -> None:
    """--write-docs regenerates El-Dorado II's results (the paper's rover): not with
    --rover."""
    from slipctl.cli.common import UsageError

    if getattr(args, "rover", None) and getattr(args, "write_docs", False):
        raise UsageError(f"--write-docs rewrites {what}, El-Dorado II's results (the paper's "
                         "rover); with --rover the report goes to --out only")
