"""``slipctl experiment rovers``: M1/M2/M3 on every shipped rover (docs/rovers.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from slipctl.cli.common import positive_float, print_json
from slipctl.cli.experiment_opts import add_batch_options, engine_from, progress_from


def _csv(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def register_rovers(esub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``rovers`` to the experiment subcommands."""
    rv = esub.add_parser(
        "rovers", help="M1, M2, M3 on every shipped rover: the table of docs/rovers.md",
        description="Runs the methods on one terrain for each rover file (default: every "
                    "one of config/rovers/) through the whole ROS graph, as `experiment "
                    "compare --rover` does, and prints a Markdown table per rover and "
                    "method: mean speed, its fluctuation (std of the body's forward speed), "
                    "slip spread, effective work and traverse time over the metric window, "
                    "all from the bags; an M1 vs M3 plot per rover. --write-docs rewrites "
                    "the 'rovers-runs' section of DOCS/rovers.md and copies the plots "
                    "into DOCS.",
        epilog="example: slipctl experiment rovers --rovers rocker_bogie6,skid4 --jobs 1")
    rv.add_argument("--rovers", default="",
                    help="comma list of rover files or shipped names (default: every file "
                         "of config/rovers/)")
    rv.add_argument("--terrain", default="bumped_unsymmetrical", help="terrain")
    rv.add_argument("--methods", default="M1,M2,M3", help="comma list (default M1,M2,M3)")
    rv.add_argument("--v-d", type=positive_float, default=0.2, help="v_d [m/s] (default 0.2)")
    rv.add_argument("--x-end", type=positive_float, default=4.1,
                    help="a run ends when the body passes this x [m] (default 4.1)")
    rv.add_argument("--x-from", type=float, default=1.5, help="metric window start [m]")
    rv.add_argument("--x-to", type=float, default=4.0, help="metric window end [m]")
    rv.add_argument("--bags", default="bags/rovers", help="bag folder (default bags/rovers)")
    rv.add_argument("--no-plots", action="store_true", help="skip the M1 vs M3 plots")
    add_batch_options(rv, "out/rovers")
    rv.set_defaults(func=run_rovers_cmd)


def run_rovers_cmd(args: argparse.Namespace) -> int:
    """``experiment rovers``."""
    from slipctl.experiments.engine.outputs import Outputs
    from slipctl.experiments.engine.rover import refuse_unreachable, rover_argument
    from slipctl.experiments.studies.rovers import rovers_study, shipped_rovers

    rovers = [rover_argument(r) for r in (_csv(args.rovers) or shipped_rovers())]
    refuse_unreachable((args.v_d, r) for r in rovers)
    rep = rovers_study(
        rovers=rovers, terrain=args.terrain, methods=[m.upper() for m in _csv(args.methods)],
        v_d=args.v_d, bag_dir=Path(args.bags),
        outputs=Outputs(Path(args.out), Path(args.docs_dir) if args.write_docs else None),
        engine=engine_from(args), progress=progress_from(args, "rovers"),
        base={"x_end": args.x_end, "x_from": args.x_from, "x_to": args.x_to},
        plots=not args.no_plots)
    if args.json:
        print_json(rep.to_json())
    else:
        print(rep.table(), end="")
        for name, p in rep.plots.items():
            print(f"plot {name}: {p}")
        print(f"{len(rep.runs)} runs in {rep.wall_time:.0f} s; report in {args.out}"
              + (f"; updated {Path(args.docs_dir) / 'rovers.md'}" if args.write_docs else ""),
              file=sys.stderr)
    return 0 if all(r.ok for r in rep.runs) else 1
