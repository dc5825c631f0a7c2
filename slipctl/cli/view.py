"""``slipctl view`` (the Foxglove bridge) and ``slipctl bag enrich`` (3-D bags).

``slipctl view`` starts only the ``foxglove_bridge`` node (same as ``ros2 run slipctl
foxglove_bridge``); the sim and the controller run on their own.  Clients may set the
controller's parameters; teleop (publishing /cmd_vel) is opt-in, ``--allow-control``.  ``slipctl bag
enrich`` needs no running ROS graph.  See docs/foxglove.md.
"""

from __future__ import annotations

import argparse
import sys

from slipctl.cli.common import positive_float


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``view``, and ``enrich`` under the ``bag`` command (registered before)."""
    v = sub.add_parser(
        "view", help="serve the ROS graph to Foxglove (WebSocket, ws://localhost:8765)",
        description="Start the Foxglove WebSocket bridge (and nothing else): every topic "
                    "raw, plus /tf, /tf_static, /robot_description, /terrain/mesh and "
                    "/wheel_markers; the controller nodes' parameters for the Parameters "
                    "panel; with --allow-control, /cmd_vel from the Teleop panel and the "
                    "stop button. Connect Foxglove to ws://HOST:PORT and load "
                    "docs/foxglove-layout.json (El-Dorado II), or the layout --layout "
                    "writes for your rover.",
        epilog="The Foxglove WebSocket protocol has no authentication: anyone who reaches "
               "the port can tune (and with --allow-control drive) the rover. Keep the "
               "default loopback address and reach it from another machine through SSH: "
               "ssh -N -L 8765:localhost:8765 ROVER. Every parameter: ros2 run slipctl "
               "foxglove_bridge --ros-args -p NAME:=VALUE (see docs/foxglove.md).")
    v.add_argument("--rover", default=None, metavar="FILE|NAME",
                   help="the rover drawn (its URDF on /robot_description, every joint in "
                        "/tf): a rover file (docs/rovers.md), a shipped rover of "
                        "config/rovers/ (eldorado2, rocker_bogie6, skid4), a URDF, or auto "
                        "(default: the running sim_bridge's rover, El-Dorado II until it "
                        "tells)")
    v.add_argument("--layout", default=None, metavar="OUT.json",
                   help="write the Foxglove layout for --rover (a line per wheel in the "
                        "slip and wheel-command plots) to OUT.json and exit; import it in "
                        "Foxglove with Layout -> Import from file")
    v.add_argument("--host", default=None,
                   help="listen address (default 127.0.0.1, loopback only; 0.0.0.0: every "
                        "interface, without authentication)")
    v.add_argument("--port", type=int, default=None, help="port (default 8765; 0: any)")
    v.add_argument("--topics", nargs="+", default=None, metavar="TOPIC",
                   help="offer only these topics (default: all)")
    v.add_argument("--terrain", default=None, metavar="NAME",
                   help="terrain preset for the mesh: auto (ask sim_bridge, default), "
                        "none, or a name of config/terrains.yaml")
    v.add_argument("--seed", type=int, default=None, help="random-terrain seed")
    v.add_argument("--allow-control", action="store_true",
                   help="let clients publish geometry_msgs/msg/Twist on /cmd_vel (Teleop "
                        "panel, stop button); a client that leaves or is silent for "
                        "--input-timeout leaves a zero Twist")
    v.add_argument("--control-topic", action="append", default=None,
                   metavar="TOPIC[:TYPE]",
                   help="with --allow-control, one more topic clients may publish on "
                        "(TYPE: pkg/msg/Type, default geometry_msgs/msg/Twist); repeatable")
    v.add_argument("--input-timeout", type=positive_float, default=None, metavar="S",
                   help="silence after which a client's Twist is zeroed [s] (default 0.25)")
    v.add_argument("--param-nodes", nargs="*", default=None, metavar="NODE",
                   help="nodes whose parameters clients may set (default: the "
                        "controller's four; none: no parameters)")
    v.set_defaults(func=_view)

    bag = sub.choices.get("bag")
    if bag is None:
        return
    bag_sub = next(a for a in bag._actions if isinstance(a, argparse._SubParsersAction))
    e = bag_sub.add_parser(
        "enrich", help="add /tf, /tf_static, /robot_description and the terrain",
        description="Write a copy of BAG with the rover's transforms (from /odom and "
                    "/joint_states, by the core kinematics), the URDF, the terrain mesh "
                    "and, with /sim/wheel_wrench/* in the bag, the contact-force "
                    "markers, so the bag opens in Foxglove's 3-D panel. BAG is not "
                    "modified.")
    e.add_argument("bag", help="an .mcap file or a bag directory with /odom, /joint_states")
    e.add_argument("-o", "--output", default=None, metavar="OUT.mcap",
                   help="output file (default: NAME_enriched.mcap beside BAG)")
    e.add_argument("--overwrite", action="store_true", help="replace an existing output")
    e.add_argument("--terrain", default="flat", metavar="NAME",
                   help="terrain preset of config/terrains.yaml the run was on "
                        "(default flat), or none")
    e.add_argument("--seed", type=int, default=None, help="random-terrain seed")
    e.add_argument("--terrain-step", type=positive_float, default=0.1, metavar="M",
                   help="terrain mesh vertex spacing [m] (default 0.1)")
    e.add_argument("--rover", default=None, metavar="FILE|NAME",
                   help="the rover of the run: a rover file (docs/rovers.md), a shipped "
                        "rover of config/rovers/ (eldorado2, rocker_bogie6, skid4), a URDF, "
                        "or 'bag' (the bag's /robot_description); "
                        "default: the bag's /robot_description if it has one, else "
                        "eldorado2. Its URDF is the /robot_description, its joints the /tf")
    e.set_defaults(func=_enrich)


def _view(args: argparse.Namespace) -> int:
    from rclpy.parameter import Parameter

    from slipctl.foxglove.bridge import FoxgloveBridge
    from slipctl.foxglove.control import DEFAULT_TOPICS
    from slipctl.foxglove.rover_tree import RoverSpecError, load_view_rover
    from slipctl.ros.entry import run_nodes

    over = []
    if args.layout is not None or (args.rover is not None and args.rover != "auto"):
        try:                                    # refused here, in one line, not in the node
            tree = load_view_rover(None if args.rover == "auto" else args.rover)
        except RoverSpecError as exc:
            print(f"slipctl view: --rover: {exc}", file=sys.stderr)
            return 2
        if args.layout is not None:
            from slipctl.foxglove.layout import write_layout

            out = write_layout(args.layout, tree.name, tree.wheel_joints, tree.base_link)
            print(f"{out}: Foxglove layout for {tree.name} ({tree.n_wheels} wheels)")
            return 0
    if args.rover is not None:
        over.append(Parameter("rover", value=str(args.rover)))
    for name in ("host", "port", "terrain", "seed", "input_timeout"):
        value = getattr(args, name)
        if value is not None:
            over.append(Parameter(name, value=value))
    if args.topics:
        over.append(Parameter("topics", value=list(args.topics)))
    if args.allow_control:
        over.append(Parameter("allow_control", value=True))
    if args.control_topic:
        if not args.allow_control:
            print("slipctl view: --control-topic needs --allow-control", file=sys.stderr)
            return 2
        over.append(Parameter("control_topics",
                              value=[*DEFAULT_TOPICS, *args.control_topic]))
    if args.param_nodes is not None:
        over.append(Parameter("param_nodes", value=list(args.param_nodes) or [""]))
    return run_nodes([lambda: FoxgloveBridge(parameter_overrides=over)], args=["slipctl-view"])


def _enrich(args: argparse.Namespace) -> int:
    from slipctl.core.terrain.heightfield import load_terrain
    from slipctl.foxglove.enrich import enrich, rover_for_bag
    from slipctl.foxglove.rover_tree import RoverSpecError

    try:
        rover = rover_for_bag(args.bag, args.rover)
    except RoverSpecError as exc:
        print(f"slipctl bag enrich: --rover: {exc}", file=sys.stderr)
        return 2
    terrain = None if args.terrain == "none" else load_terrain(args.terrain, args.seed)
    rep = enrich(args.bag, args.output, rover=rover, terrain=terrain,
                 terrain_step=args.terrain_step, overwrite=args.overwrite)
    added = ", ".join(f"{t} {n}" for t, n in rep.added.items())
    print(f"{rep.output}: {rep.copied} messages copied; added {added}")
    if rep.kept_existing:
        print(f"kept the bag's own {', '.join(rep.kept_existing)}", file=sys.stderr)
    if rep.skipped:
        print("skipped malformed input messages: "
              + ", ".join(f"{t} {n}" for t, n in rep.skipped.items()), file=sys.stderr)
    return 0
