"""``slipctl bag``: inspect, export, summarise, estimate slip and plot MCAP bags (no rclpy).

Damaged, truncated or non-ros2 files and undecodable messages: what could not be
read is named on one ``error:`` line (which chunk, how many messages of which
topics, their log times) and the exit status is 2; ``info``, ``echo`` and
``export`` still print or write what they read, the analyses (``summary``,
``slip``, ``plot``, ``compare``) print nothing.  ``--allow-damaged`` uses what
can be read: the same line becomes a ``warning:`` and the exit status 0.
``record`` and ``play`` start the rclpy nodes.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

from slipctl.bag.analysis.signals import BagInputs, Run
from slipctl.bag.cliargs import (
    damage_argument,
    input_arguments,
    play_arguments,
    record_arguments,
    slip_arguments,
)
from slipctl.bag.container.reader import BagReader
from slipctl.cli.common import command_group, print_json
from slipctl.cli.soil import bag_soil_parser


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``bag`` command and its subcommands."""
    bs = command_group(
        sub, "bag", "record, replay, inspect and plot MCAP bags",
        "rosbag2-compatible MCAP bags: record and play (ROS nodes), and "
        "info/echo/export/summary/slip/plot/compare (offline, no ROS needed), for any "
        "rover's bags.")

    i = bs.add_parser("info", help="duration, counts, types, size, compression, schemas",
                      description="Like 'ros2 bag info': reads the summary section (or scans "
                                  "a file without one) and checks every chunk.")
    i.add_argument("bag", help="an .mcap file or a bag directory")
    i.add_argument("--json", action="store_true", help="print JSON")
    i.add_argument("--quick", action="store_true",
                   help="summary section only: do not check the chunks")
    damage_argument(i)
    i.set_defaults(func=_info)

    e = bs.add_parser("echo", help="decoded messages of a topic as YAML")
    e.add_argument("bag")
    e.add_argument("topic")
    e.add_argument("--limit", type=int, default=None, metavar="N",
                   help="at most N messages")
    damage_argument(e)
    e.set_defaults(func=_echo)

    x = bs.add_parser("export", help="flattened numeric fields per topic to CSV")
    x.add_argument("bag")
    x.add_argument("--csv", required=True, metavar="DIR", help="output folder")
    x.add_argument("--topics", nargs="+", default=None, help="only these topics")
    damage_argument(x)
    x.set_defaults(func=_export)

    s = bs.add_parser(
        "summary", help="the paper's metrics from the recorded topics",
        description="Traverse time, path length and speed, effective work (integral of sum "
                    "effort*velocity of the wheel joints, where efforts exist), slip "
                    "(recorded, or estimated from encoders and motion), chatter (RMS of the "
                    "wheel command's change from one period to the next, of the effort's "
                    "between joint-state samples; commands from "
                    "/wheel_velocity_controller/commands); with /sim/effective_work in "
                    "the bag, the simulator's truth beside it.")
    s.add_argument("bag")
    s.add_argument("--x-from", type=float, default=None, metavar="M",
                   help="window start: first time the motion's x reaches M [m]")
    s.add_argument("--x-to", type=float, default=None, metavar="M",
                   help="window end: first time the motion's x reaches M [m]")
    s.add_argument("--json", action="store_true", help="print JSON")
    input_arguments(s)
    damage_argument(s)
    s.set_defaults(func=_summary)

    sl = bs.add_parser(
        "slip", help="per-wheel slip from the encoders and the motion (Eq. 3)",
        description="Per-wheel slip ratio over the run: wheel-centre travel velocity from "
                    "the body twist and the wheel positions of the rover description, "
                    "against r_s * omega of the encoders (Eq. 3); median, IQR, 5-95 %, the "
                    "excluded windows and why, the clock offset between the topics.")
    sl.add_argument("bag")
    sl.add_argument("--json", action="store_true", help="print JSON")
    sl.add_argument("--plot", default=None, metavar="FILE.png|DIR",
                    help="also write the time-series plot")
    input_arguments(sl)
    slip_arguments(sl)
    damage_argument(sl)
    sl.set_defaults(func=_slip)

    bag_soil_parser(bs).set_defaults(func=_soil)

    pl = bs.add_parser("plot", help="Fig. 12 panels of one run (PNG)")
    pl.add_argument("bag")
    pl.add_argument("--out", required=True, metavar="FILE.png|DIR")
    pl.add_argument("--over", choices=("x", "t", "s"), default="x",
                    help="horizontal axis: body x [m] (default), time [s], or the distance "
                         "travelled along the path [m]")
    pl.add_argument("--title", default="")
    input_arguments(pl)
    damage_argument(pl)
    pl.set_defaults(func=_plot)

    c = bs.add_parser("compare", help="overlay several runs (M1/M2/M3) in Fig. 12 panels")
    c.add_argument("bags", nargs="+", metavar="BAG[=LABEL]",
                   help="bags, optionally labelled: run1.mcap=M1")
    c.add_argument("--out", required=True, metavar="FILE.png|DIR")
    c.add_argument("--over", choices=("x", "t", "s"), default="x")
    c.add_argument("--title", default="")
    input_arguments(c)
    damage_argument(c)
    c.set_defaults(func=_compare)

    r = bs.add_parser("record", help="record topics (starts the recorder node)",
                      description="Record ROS 2 topics raw into a rosbag2 MCAP bag "
                                  "(same as 'ros2 run slipctl recorder').")
    record_arguments(r)
    r.set_defaults(func=_record)
    y = bs.add_parser("play", help="replay a bag (starts the player node)",
                      description="Replay a bag with its original timing (same as "
                                  "'ros2 run slipctl player').")
    play_arguments(y)
    y.set_defaults(func=_play)


# ------------------------------------------------------------------ helpers
def _issues(reader: BagReader) -> list[str]:
    return reader.problems + reader.undecodable_lines()


def _finish(readers: list[BagReader], args: argparse.Namespace,
            emit: Callable[[], None] | None = None) -> int:
    """Report what could not be read; run ``emit`` unless that refuses the result."""
    found = [(r.path, _issues(r)) for r in readers]
    text = " | ".join(f"{p}: " + "; ".join(i) for p, i in found if i)
    if text and not args.allow_damaged:
        print(f"slipctl bag: error: {text} (--allow-damaged: use what could be read)",
              file=sys.stderr)
        return 2
    if emit is not None:
        emit()
    if text:
        print(f"slipctl bag: warning: {text}", file=sys.stderr)
    return 0


def _inputs(args: argparse.Namespace, reader: BagReader) -> BagInputs:
    from slipctl.bag.analysis.describe import description_for_bag
    from slipctl.core.inputs.wheel_speed import WheelSpeedScale
    from slipctl.core.offline.trajectory import GlitchFilter

    desc = description_for_bag(reader, args.description, args.wheel_radius,
                               args.shearing_radius)
    glitch = GlitchFilter(min_jump=getattr(args, "glitch_jump", 0.02),
                          max_speed=getattr(args, "max_speed", 3.0))
    return BagInputs(description=desc, joint_states=args.joint_states, motion=args.motion,
                     motion_frame=args.motion_frame,
                     wheel_speed=WheelSpeedScale(args.wheel_speed_unit, args.gear_ratio,
                                                 args.ticks_per_rev),
                     wheel_speed_from=args.wheel_speed_from, window=args.window,
                     glitch=glitch, clock_offset=args.clock_offset)


def _out_file(out: str, stem: str) -> Path:
    """``out`` itself, or ``out/<stem>.png`` when it is (or ends like) a folder."""
    p = Path(out)
    if p.is_dir() or out.endswith(("/", "\\")) or not p.suffix:
        return p / f"{stem}.png"
    return p


def _with_estimated_slip(run: Run) -> None:
    """Give a run without a slip topic the offline estimate, where one can be made."""
    from slipctl.bag.analysis.wheel_slip import estimate_run, slip_series
    from slipctl.core.errors import DomainError
    from slipctl.core.offline.wheel_slip import SlipSettings

    if run.slip is not None or run.velocity is None or run.motion is None:
        return
    try:
        res = estimate_run(run, SlipSettings())
    except DomainError as exc:
        run.notes.append(f"slip not estimated: {exc}")
        return
    run.slip, run.slip_topic = slip_series(res), "estimated from encoders and motion"


# ------------------------------------------------------------------ commands
def _info(args: argparse.Namespace) -> int:
    from slipctl.bag.analysis.inspect import format_info, info

    with BagReader(args.bag) as r:
        if not args.quick:
            r.verify()
        d = info(r)
        try:
            if args.json:
                print_json(d)
            else:
                print(format_info(d))
        except BrokenPipeError:  # | head
            return 0
        return _finish([r], args)


def _echo(args: argparse.Namespace) -> int:
    from slipctl.bag.analysis.inspect import echo

    if args.limit is not None and args.limit < 0:
        print(f"slipctl bag: error: --limit {args.limit} must be >= 0", file=sys.stderr)
        return 2
    with BagReader(args.bag) as r:
        try:
            for doc in echo(r, args.topic, args.limit):
                print(doc)
        except BrokenPipeError:
            return 0
        return _finish([r], args)


def _export(args: argparse.Namespace) -> int:
    from slipctl.bag.analysis.inspect import export_csv

    with BagReader(args.bag) as r:
        res = export_csv(r, args.csv, args.topics)
        for topic, (path, n) in res.written.items():
            lost = len(r.undecodable.get(topic, []))
            print(f"{topic}: {n} rows -> {path}" + (f" ({lost} undecodable skipped)"
                                                    if lost else ""))
        for topic, (why, n) in res.no_schema.items():
            print(f"slipctl bag: {topic}: {n} messages not exported: {why}", file=sys.stderr)
        return _finish([r], args)


def _summary(args: argparse.Namespace) -> int:
    from slipctl.bag.analysis.inspect import format_summary, summary

    with BagReader(args.bag) as r:
        d = summary(r, args.x_from, args.x_to, _inputs(args, r))
        return _finish([r], args, lambda: print_json(d) if args.json
                       else print(format_summary(d)))


def _slip(args: argparse.Namespace) -> int:
    from slipctl.bag.analysis.wheel_slip import format_slip, plot_slip, slip_report
    from slipctl.core.errors import DomainError
    from slipctl.core.offline.wheel_slip import SlipSettings

    settings = SlipSettings(window=args.window, v_min=args.v_min,
                            min_turn_radius=args.min_turn_radius, max_gap=args.max_gap,
                            max_offset=args.max_offset, clock_offset=args.clock_offset)
    with BagReader(args.bag) as r:
        try:
            d, res, run = slip_report(r, _inputs(args, r), settings)
        except DomainError:
            if _issues(r) and not args.allow_damaged:
                return _finish([r], args)      # the loss is the first thing to say
            raise

        def emit() -> None:
            if args.plot:
                out = plot_slip(res, run, _out_file(args.plot, Path(r.path).stem + "_slip"))
                d["plot"] = str(out)
            if args.json:
                print_json(d)
            else:
                print(format_slip(d))
                if args.plot:
                    print(f"written: {d['plot']}")

        return _finish([r], args, emit)


def _soil(args: argparse.Namespace) -> int:
    from slipctl.cli.soil import run_bag_soil

    return run_bag_soil(args, _inputs, _finish, _issues)


def _plot(args: argparse.Namespace) -> int:
    from slipctl.bag.analysis.plot import plot_run
    from slipctl.bag.analysis.signals import load_run

    with BagReader(args.bag) as r:
        run = load_run(r, _inputs(args, r))
        _with_estimated_slip(run)

        def emit() -> None:
            out = plot_run(run, _out_file(args.out, Path(r.path).stem), args.over, args.title)
            print(f"written: {out}")

        return _finish([r], args, emit)


def _compare(args: argparse.Namespace) -> int:
    from slipctl.bag.analysis.plot import plot_compare
    from slipctl.bag.analysis.signals import load_run

    runs = []
    readers = []
    for spec in args.bags:
        path, _, label = spec.partition("=")
        with BagReader(path) as r:
            run = load_run(r, _inputs(args, r))
            _with_estimated_slip(run)
            runs.append((label or Path(path).stem, run))
            readers.append(r)

    def emit() -> None:
        out = plot_compare(runs, _out_file(args.out, "compare_" + "_".join(
            lb for lb, _ in runs)), args.over, args.title)
        print(f"written: {out}")

    return _finish(readers, args, emit)


def _record(args: argparse.Namespace) -> int:
    from slipctl.nodes.recorder import run

    return run(args)


def _play(args: argparse.Namespace) -> int:
    from slipctl.nodes.player import run

    return run(args)
