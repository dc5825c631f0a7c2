"""``slipctl experiment``: the paper's figures and tables, reproduced.

Every command writes to its folder under ``out/`` (report, plots, the runs table);
``--write-docs`` also regenerates its sections of docs/. Batches run on the dask
engine (:mod:`slipctl.experiments.engine.cluster`).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
from pathlib import Path
from typing import Any

from slipctl.cli.common import UsageError, command_group, parse_range, positive_float, print_json
from slipctl.cli.experiment_opts import (
    add_batch_options,
    add_rover_option,
    add_run_options,
    engine_from,
    outputs_from,
    positive_int,
    progress_from,
    refuse_rover_docs,
    refuse_unreachable,
    rover_from,
)
from slipctl.core.control.modes import METHODS as CONTROL_METHODS
from slipctl.experiments.engine.spec import METHODS


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``experiment`` command and its subcommands."""
    esub = command_group(
        sub, "experiment", "reproduce the paper's figures and tables",
        "Reproductions of the paper's results. The closed-loop experiments run the sim "
        "bridge (lockstep), the controller nodes, the path follower and the recorder "
        "through ROS topics, and measure everything from the recorded bags. Reports go "
        "to out/; --write-docs regenerates docs/.", metavar="EXPERIMENT")
    _add_fig2(esub)
    _add_loop(esub)
    _add_run(esub)
    _add_table3(esub)
    _add_fig7(esub)
    _add_fig12(esub)
    _add_noise(esub)
    _add_compare(esub)

    from slipctl.cli.rovers_cmd import register_rovers
    from slipctl.cli.soil import register_soil_study
    from slipctl.cli.sweep_cmd import register_sweeps

    register_sweeps(esub)
    register_rovers(esub)
    register_soil_study(esub)


def _add_fig2(esub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``experiment fig2`` command."""
    f2 = esub.add_parser(
        "fig2", help="TE and power against slip for the six Table 1 wheels (Fig. 2)",
        description="Tractive efficiency and power against slip ratio for the six wheels "
                    "of Table 1; checks the paper's statements (TE peak in 0.05-0.2, power "
                    "slope rising past s = 0.4) and writes fig2.md and fig2.png.")
    f2.add_argument("--soil", default="hit_lss1_ding2015", help="soil preset")
    f2.add_argument("--load", type=positive_float, default=100.0,
                    help="vertical load per wheel W [N] (default 100; the paper gives none)")
    f2.add_argument("--out", default="out/fig2", help="output folder (default out/fig2)")
    f2.add_argument("--write-docs", action="store_true",
                    help="also update the 'fig2' section of docs/results.md and docs/fig2.png")
    f2.add_argument("--docs-dir", default="docs", help="documentation folder (default docs)")
    f2.set_defaults(func=run_fig2_cmd)


def _add_loop(esub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``experiment loop`` command."""
    lp = esub.add_parser(
        "loop", help="M3's speed loop at 100 Hz: measured plant, gain and phase margins",
        description="Measures the plant (body speed against v_c, on the simulated rover, "
                    "with the graph's one-period delay) and tabulates the gain and phase "
                    "margins of the compensator's loop before issue 23 and for measurement "
                    "filters tau_m (loop.md and loop_analysis.png; docs/controller-core.md "
                    "explains them). About 10 s.")
    lp.add_argument("--out", default="out/loop", help="output folder (default out/loop)")
    lp.add_argument("--write-docs", action="store_true",
                    help="also update the 'loop-analysis' section of docs/results.md and "
                         "docs/loop_analysis.png")
    lp.add_argument("--docs-dir", default="docs", help="documentation folder (default docs)")
    lp.add_argument("--json", action="store_true", help="print JSON instead of text")
    lp.set_defaults(func=run_loop_cmd)


def _add_run(esub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``experiment run`` command."""
    run = esub.add_parser("run", help="one closed-loop run through the ROS graph",
                          description="One run: terrain, method, speed; records a bag and "
                                      "prints the paper's metrics computed from it. The run "
                                      "uses ROS_DOMAIN_ID (default 0): give concurrent runs "
                                      "different domains, or use the batch commands, which "
                                      "do.")
    run.add_argument("--terrain", default="bumped_unsymmetrical",
                     help="terrain of config/terrains.yaml, optionally with family "
                          "parameters: 'bumped_unsymmetrical?h_scale=2&grade_deg=5'")
    run.add_argument("--method", default="M3", help=", ".join(METHODS[:-1]) + " or RATIO")
    run.add_argument("--seed", type=int, help="terrain seed (random terrain)")
    run.add_argument("--v-d", type=positive_float, default=0.2, help="v_d [m/s]")
    run.add_argument("--ratio", type=positive_float, default=1.0,
                     help="RATIO method: omega_front / omega_rear")
    run.add_argument("--soil", help="soil preset of config/soils.yaml (default: the rover's)")
    add_rover_option(run)
    add_run_options(run, "NODE.PARAM=VALUE", "a node parameter of the graph")
    run.add_argument("--bag", help="bag file to write (default: bags/<label>.mcap)")
    run.add_argument("--spec-json", help=argparse.SUPPRESS)
    run.add_argument("--json", action="store_true", help="print JSON instead of text")
    run.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    run.add_argument("--verbose", action="store_true", help="show the nodes' INFO lines")
    run.set_defaults(func=run_one_cmd)


def _add_table3(esub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``experiment table3`` command."""
    t3 = esub.add_parser(
        "table3", help="Table 3: M1, M2, M3 and Eq. 12 on the bumped and random terrains",
        description="Runs every method on the bumped unsymmetrical and the random rough "
                    "terrain, records a bag per run and tabulates effective work and time "
                    "over x0 = 1.5-4 m beside the paper's values, with M2/M1 and M3/M1, "
                    "and the Fig. 11-12 plots.")
    t3.add_argument("--seed", type=int, default=7, help="random-terrain seed (default 7)")
    t3.add_argument("--seeds", type=positive_int,
                    help="repeat the random-terrain runs over N seeds (seed, seed+1, ...) "
                         "and report mean and spread")
    t3.add_argument("--v-d", type=positive_float, default=0.2, help="v_d [m/s] (default 0.2)")
    t3.add_argument("--methods", default=",".join(CONTROL_METHODS), help="comma list")
    t3.add_argument("--terrains", default="bumped_unsymmetrical,random_rough",
                    help="comma list")
    t3.add_argument("--bags", default="bags/table3", help="bag folder (default bags/table3)")
    t3.add_argument("--no-plots", action="store_true", help="skip the Fig. 11-12 plots")
    add_rover_option(t3)
    add_batch_options(t3, "out/table3")
    t3.set_defaults(func=run_table3_cmd)


def _add_fig7(esub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``experiment fig7`` command."""
    f7 = esub.add_parser(
        "fig7", help="Fig. 7, dynamic: wheel-speed ratios up a 9 degree slope",
        description="Fixed front/rear wheel-speed ratios (1, 1.05, 1.1, 1.2, 1.4, 1.7, 2 "
                    "and inverses) up the 9 degree slope through the ROS graph; energy for "
                    "0.5 m and slips from the bags, beside the quasi-static prediction.")
    f7.add_argument("--ratios", help="comma list or START:STOP:STEP (default: the paper's)")
    f7.add_argument("--bags", default="bags/fig7", help="bag folder (default bags/fig7)")
    f7.add_argument("--no-plot", action="store_true", help="skip the plot")
    add_batch_options(f7, "out/fig7")
    f7.set_defaults(func=run_fig7_cmd)


def _add_fig12(esub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``experiment fig12`` command."""
    f12 = esub.add_parser(
        "fig12", help="Fig. 11-12: tracks, slips, resistance moments, speeds of M1/M2/M3",
        description="M1, M2 and M3 on both terrains (the Table 3 runs without the Eq. 12 "
                    "law), plotted like Fig. 11 and 12.")
    f12.add_argument("--seed", type=int, default=7, help="random-terrain seed (default 7)")
    f12.add_argument("--v-d", type=positive_float, default=0.2, help="v_d [m/s]")
    f12.add_argument("--bags", default="bags/table3", help="bag folder")
    add_batch_options(f12, "out/fig12")
    f12.set_defaults(func=run_fig12_cmd)


def _add_noise(esub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``experiment noise`` command."""
    nz = esub.add_parser(
        "noise", help="odometry noise against M1, M2, M3 (beyond the paper)",
        description="M1, M2, M3 and M3 with k_d = 0 on one terrain, with noise-free and "
                    "noisy odometry.")
    nz.add_argument("--levels", default="0,0.005",
                    help="odometry twist noise levels [m/s], comma list (default 0,0.005)")
    nz.add_argument("--bags", default="bags/noise", help="bag folder (default bags/noise)")
    add_batch_options(nz, "out/noise")
    nz.set_defaults(func=run_noise_cmd)


def _add_compare(esub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``experiment compare`` command."""
    cmp_ = esub.add_parser(
        "compare", help="a few methods on one terrain, side by side (the README's main job)",
        description="Runs the given methods on one terrain in parallel and prints the "
                    "comparison: traverse time, mean speed against v_d, effective work and "
                    "slips over x0 = 1.5-4 m, measured from the bags.")
    cmp_.add_argument("--terrain", default="bumped_unsymmetrical", help="terrain")
    cmp_.add_argument("--methods", default="M1,M3", help="comma list (default M1,M3)")
    cmp_.add_argument("--v-d", type=positive_float, default=0.2, help="v_d [m/s]")
    cmp_.add_argument("--bags", default="bags", help="bag folder (default bags)")
    cmp_.add_argument("--plot", default="out/compare.png", help="plot file ('' for none)")
    add_rover_option(cmp_)
    add_batch_options(cmp_, "out/compare")
    cmp_.set_defaults(func=run_compare_cmd)


def _exit_code(runs: list[Any]) -> int:
    """0 when every run finished ("ok"), else 1."""
    return 0 if all(r.ok for r in runs) else 1


def _csv(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def run_loop_cmd(args: argparse.Namespace) -> int:
    """``experiment loop``."""
    from slipctl.experiments.engine.outputs import Outputs
    from slipctl.experiments.studies.loop import loop_markdown, loop_study

    rep = loop_study(Outputs(Path(args.out), Path(args.docs_dir) if args.write_docs else None))
    if args.json:
        print_json(rep.to_json())
    else:
        print(loop_markdown(rep))
        print(f"plot: {rep.plot}")
    return 0


def run_fig2_cmd(args: argparse.Namespace) -> int:
    """``experiment fig2``."""
    from slipctl.experiments.engine.outputs import Outputs
    from slipctl.experiments.studies.fig2 import plot_curves, report, run_fig2

    curves = run_fig2(soil=args.soil, load=args.load)
    out = Outputs(Path(args.out), Path(args.docs_dir) if args.write_docs else None)
    text = report(curves, args.soil, args.load)
    png = out.path("fig2.png")
    plot_curves(curves, png, title=f"Fig. 2: {args.soil}, W = {args.load:g} N")
    body = text.replace("# Fig. 2 reproduction", "## Fig. 2 reproduction", 1)
    written = out.report("fig2", "fig2", body + "\n![Fig. 2](fig2.png)\n", (png,))
    print(text)
    print("written: " + ", ".join(str(p) for p in [*written, png]))
    return 0


def run_one_cmd(args: argparse.Namespace) -> int:
    """``experiment run``: one run in this process (also the engine's task process)."""
    from slipctl.domains import pin_to_free_cpu

    with pin_to_free_cpu() or contextlib.nullcontext():   # a core of its own for the run
        return _run_one(args)


def _run_one(args: argparse.Namespace) -> int:
    from slipctl.core.errors import DomainError
    from slipctl.experiments.engine.result import RunResult
    from slipctl.experiments.engine.runner import RunError, run_closed_loop, stderr_progress
    from slipctl.experiments.engine.spec import RunSpec
    from slipctl.experiments.engine.task import bind_to_parent

    if args.spec_json:
        bind_to_parent()
        spec = RunSpec.from_dict(json.loads(args.spec_json))
    else:
        spec = RunSpec(terrain=args.terrain, method=args.method, seed=args.seed,
                       v_d=args.v_d, ratio=args.ratio, x_end=args.x_end,
                       x_from=args.x_from, x_to=args.x_to, soil=args.soil,
                       rover=rover_from(args),
                       overrides=tuple((k, v[0] if len(v) == 1 else v) for k, v in args.set),
                       domain_id=int(os.environ.get("ROS_DOMAIN_ID", "0") or 0))
        spec = spec.placed(bag=args.bag or str(Path("bags") / f"{spec.label}.mcap"))
    try:
        result = run_closed_loop(spec, progress=None if args.quiet else stderr_progress,
                                 verbose=args.verbose)
    except (RunError, DomainError) as exc:
        if not args.json:
            raise
        print_json(RunResult.failed(spec, "error", str(exc)).to_row())
        return 2
    if args.json:
        print_json(result.to_row())
    else:
        m = result.metrics
        print(f"{spec.label}: traverse time {m.time} s, mean speed {m.mean_speed} m/s, "
              f"effective work {m.effective_work} J, slip spread {m.slip_spread}"
              + (f" ({result.error})" if result.error else ""))
        print(f"status {result.status}; bag {result.bag}; {result.sim_time:.1f} s simulated "
              f"in {result.wall_time:.1f} s ({result.real_time_factor:.1f}x real time)")
    return 0 if result.ok else 1


def run_table3_cmd(args: argparse.Namespace) -> int:
    """``experiment table3``."""
    from slipctl.experiments.studies.table3 import table3

    refuse_rover_docs(args, "docs/results.md's Table 3")
    rover = rover_from(args)
    refuse_unreachable([(args.v_d, rover)])
    seeds = [args.seed + i for i in range(args.seeds)] if args.seeds else [args.seed]
    rep = table3(seeds=seeds, methods=[m.upper() for m in _csv(args.methods)],
                 terrains=_csv(args.terrains), v_d=args.v_d, bag_dir=Path(args.bags),
                 outputs=outputs_from(args), engine=engine_from(args),
                 progress=progress_from(args, "table3"), plots=not args.no_plots,
                 rover=rover)
    if args.json:
        print_json(rep.to_json())
    else:
        print(rep.table_markdown)
        print()
        for f in rep.findings:
            print(f.line())
        print(f"\n{len(rep.runs)} runs in {rep.wall_time:.0f} s of wall time; report in "
              f"{args.out}")
    return _exit_code(rep.runs)


def run_fig7_cmd(args: argparse.Namespace) -> int:
    """``experiment fig7``."""
    from slipctl.experiments.studies.fig7 import fig7, fig7_markdown

    ratios = list(parse_range(args.ratios)) if args.ratios else None
    rep = fig7(bag_dir=Path(args.bags), outputs=outputs_from(args), engine=engine_from(args),
               progress=progress_from(args, "fig7"), ratios=ratios, plot=not args.no_plot)
    if args.json:
        print_json(rep.to_json())
    else:
        print(fig7_markdown(rep))
    return _exit_code([p.run for p in rep.points])


def run_fig12_cmd(args: argparse.Namespace) -> int:
    """``experiment fig12``."""
    from slipctl.experiments.studies.table3 import table3

    refuse_unreachable([(args.v_d, None)])
    rep = table3(seeds=[args.seed], methods=["M1", "M2", "M3"],
                 terrains=["bumped_unsymmetrical", "random_rough"], v_d=args.v_d,
                 bag_dir=Path(args.bags), outputs=outputs_from(args),
                 engine=engine_from(args), progress=progress_from(args, "fig12"),
                 sections=False)
    if args.json:
        print_json({"plots": {k: str(v) for k, v in rep.plots.items()},
                    "runs": [r.to_row() for r in rep.runs]})
    else:
        for k, v in rep.plots.items():
            print(f"{k}: {v}")
    return _exit_code(rep.runs)


def run_noise_cmd(args: argparse.Namespace) -> int:
    """``experiment noise``."""
    from slipctl.experiments.studies.noise import noise_markdown, noise_study

    levels = [float(v) for v in parse_range(args.levels)]
    if any(v < 0.0 for v in levels):
        raise UsageError(f"noise levels must be >= 0 m/s, got {levels!r}")
    rep = noise_study(levels=levels, bag_dir=Path(args.bags), outputs=outputs_from(args),
                      engine=engine_from(args), progress=progress_from(args, "noise"))
    if args.json:
        print_json(rep.to_json())
    else:
        print(noise_markdown(rep))
    return _exit_code([r.result for r in rep.runs])


def run_compare_cmd(args: argparse.Namespace) -> int:
    """``experiment compare``: the README's main job."""
    from slipctl.experiments.studies.compare import compare

    rover = rover_from(args)
    refuse_unreachable([(args.v_d, rover)])
    rep = compare(terrain=args.terrain, methods=[m.upper() for m in _csv(args.methods)],
                  v_d=args.v_d, bag_dir=Path(args.bags), outputs=outputs_from(args),
                  engine=engine_from(args), progress=progress_from(args, "compare"),
                  plot=Path(args.plot) if args.plot else None, rover=rover)
    if args.json:
        print_json(rep.to_json())
    else:
        print(rep.text())
        print(f"done in {rep.wall_time:.0f} s", file=sys.stderr)
    return _exit_code(rep.runs)
