"""``slipctl rover``: rover files (docs/rovers.md): check one, write its ros2_control YAML,
calibrate a skid-steer's effective track from a bag."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from slipctl.cli.common import command_group, print_json
from slipctl.core.rover.rover_file import RoverFileError, RoverModel


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``rover`` command and its subcommands."""
    rsub = command_group(
        sub, "rover", "rover files: any rover from its URDF (check, ros2-control, calibrate)",
        "A rover file names a URDF, a wheel preset (config/wheels.yaml) and a soil "
        "(config/soils.yaml); see docs/rovers.md. The shipped ones are in "
        "config/rovers/.")
    c = rsub.add_parser(
        "check", help="print what was understood of a rover file",
        description="Read a rover file and its URDF and print the wheels (radius, centre "
                    "in the base frame at zero joints, steering joint, chain of joints to "
                    "the body), the passive and held joints, the masses, the wheel and the "
                    "soil. A broken or ambiguous model is refused with the element and the "
                    "reason (exit status 2).",
        epilog="example: slipctl rover check config/rovers/rocker_bogie6.yaml --json")
    c.add_argument("file",
                   help="the rover file (YAML), the name of a shipped one of config/rovers/ "
                        "(rocker_bogie6), or a bare URDF (read with the defaults, wheel "
                        "preset ElDoradoII and soil hit_lss1_ding2015)")
    c.add_argument("--json", action="store_true", help="print JSON instead of text")
    c.set_defaults(func=run_check)
    r = rsub.add_parser(
        "ros2-control", help="write the ros2_control controllers YAML of a rover",
        description="Write the controller_manager parameters (joint_state_broadcaster, a "
                    "JointGroupVelocityController for the wheels, a "
                    "JointGroupPositionController for the steering) whose topics are "
                    "slipctl's driver interface (docs/interfaces.md), with the rover file's "
                    "joint names. This is how a real rover is wired to the controller.",
        epilog="example: slipctl rover ros2-control config/rovers/skid4.yaml -o "
               "out/skid4_controllers.yaml")
    r.add_argument("file", help="the rover file (YAML), the name of a shipped one, or a "
                                "bare URDF")
    r.add_argument("-o", "--output", type=Path, default=None,
                   help="write here (default: print to stdout)")
    r.add_argument("--update-rate", type=int, default=100,
                   help="controller_manager update rate [Hz] (default 100, the simulator's "
                        "control rate)")
    r.set_defaults(func=run_ros2_control)
    t = rsub.add_parser(
        "table", help="the table of the shipped rovers (config/rovers/)",
        description="A Markdown table of rover files (default: every file of "
                    "config/rovers/): wheels, steered wheels, passive and held joints, mass, "
                    "wheel radius, wheelbase and track, wheel and soil presets; and the "
                    "quasi-static table: axle pairs n_s, slip DOF n_s - 1 (Eq. 7-8) and how "
                    "much more work equal slip (M2, Eq. 13) needs than the Eq. 11 optimum on "
                    "a 12 deg slope and a 20 deg bump (a few seconds per rover).",
        epilog="example: slipctl rover table --write-docs")
    t.add_argument("files", nargs="*",
                   help="rover files or shipped names (default: the shipped)")
    t.add_argument("--write-docs", action="store_true",
                   help="also rewrite the 'rovers-table' section of DOCS/rovers.md")
    t.add_argument("--docs-dir", type=Path, default=Path("docs"),
                   help="where rovers.md is, with --write-docs (default docs)")
    t.set_defaults(func=run_table)
    k = rsub.add_parser(
        "calibrate", help="fit a skid-steer's effective track from a turning run's bag",
        description="Fit the effective track of a rover without steering joints (a "
                    "skid-steer turns by scrubbing its wheels sideways, which the rigid-body "
                    "Eq. 14 does not model) from a bag of a turning run: the wheel speeds "
                    "of its JointState topic and the body motion (odometry, poses or "
                    "twists). Prints one effective track, one per measured path curvature, "
                    "the residuals and the rover-file keys (docs/rovers.md, 'Skid-steer "
                    "turning'). A bag that does not turn is refused (exit status 2).",
        epilog="example: slipctl rover calibrate skid4 --bag bags/turns --write "
               "out/skid4_calibrated.yaml")
    k.add_argument("rover", help="the rover file (YAML) or the name of a shipped one")
    k.add_argument("--bag", required=True, type=Path, help="the recorded turning run (MCAP "
                                                           "file or bag folder)")
    k.add_argument("--json", action="store_true", help="print JSON instead of text")
    k.add_argument("--write", type=Path, default=None, metavar="FILE",
                   help="write a rover file: the rover's with the calibrated keys "
                        "(paths made relative to FILE; FILE must not exist)")
    k.add_argument("--min-yaw-rate", type=float, default=0.01,
                   help="a sample turns when the wheels' and the measured |yaw rate| reach "
                        "this [rad/s] (default 0.01)")
    k.add_argument("--min-samples", type=int, default=50,
                   help="fewest turning samples for a fit, and per curvature bin "
                        "(default 50)")
    k.add_argument("--settle", type=float, default=1.0,
                   help="a sample counts once the wheels' speeds have held this long [s] "
                        "(default 1.0)")
    k.set_defaults(func=run_calibrate)


def _load(spec: str | Path) -> RoverModel:
    """A rover file or a shipped rover's name, or a bare URDF (``.urdf``, ``.xml``) with
    the defaults."""
    from slipctl.core.rover.locate import rover_file_path
    from slipctl.core.rover.rover_file import RoverFileError, load_rover_file, rover_from_urdf_text
    from slipctl.paths import config_dir

    path = rover_file_path(str(spec))
    if not path.exists() and path.suffix == "" and len(path.parts) == 1:
        names = ", ".join(sorted(p.stem for p in (config_dir() / "rovers").glob("*.yaml")))
        raise RoverFileError(f"rover {spec}: no such file, nor a shipped rover of "
                             f"config/rovers/ ({names})")
    if path.suffix.lower() in (".urdf", ".xml"):
        try:
            text = path.read_text()
        except OSError as exc:
            raise RoverFileError(f"URDF {path}: {exc.strerror or exc}") from None
        return rover_from_urdf_text(text, source=f"URDF {path}")
    return load_rover_file(path)


def _meshes(m: RoverModel) -> str | None:
    """The rover's meshes as the simulator takes them (sim_bridge.meshes), or None;
    a mesh or package not found is a DomainError (exit 2)."""
    from sim_bridge.meshes import describe_meshes

    if m.urdf_text is None:
        return None
    return describe_meshes(m.urdf_text, m.packages, m.urdf_path.parent if m.urdf_path
                           else None, f"URDF {m.urdf_path or m.urdf.source}")


def _fmt(v: tuple[float, ...] | list[float]) -> str:
    return "(" + ", ".join(f"{x:+.4f}" for x in v) + ")"


def run_check(args: argparse.Namespace) -> int:
    """``slipctl rover check``."""
    m = _load(args.file)
    meshes = _meshes(m)                 # refused here when the simulator could not load it
    for text in m.warnings:
        print(f"slipctl rover check: warning: {text}", file=sys.stderr)
    if args.json:
        print_json(m.to_dict())
        return 0
    wh = m.wheel
    out = [f"rover {m.name}  ({m.path or 'no rover file'})",
           f"  URDF        {m.urdf_path or m.urdf.source}",
           f"  base link   {m.base_link}",
           f"  wheel       {wh.name}: r {wh.r:.4f} m (URDF), b {wh.b:g} m, {wh.n_lugs} lugs "
           f"of {wh.h:g} m, lambda_s {wh.lambda_s:g}, r_s {wh.r_s:.4f} m",
           f"  soil        {m.soil.name}",
           f"  mass        {m.mass:.3f} kg",
           f"  wheels      {len(m.roles.wheels)} (centres in {m.base_link} at zero joints [m])"]
    for i, w in enumerate(m.roles.wheels):
        lim = m.limits.get(w.joint, {})
        vel = f", <= {lim['velocity']:g} rad/s" if lim.get("velocity") else ""
        out.append(f"    {i + 1}. {w.joint}: r {w.radius:.4f} m at {_fmt(w.position)}{vel}")
        if w.steering_joint:
            s = m.limits.get(w.steering_joint, {})
            rng = (f" [{s['lower']:g}, {s['upper']:g}] rad"
                   if s.get("lower") is not None and s.get("upper") is not None else "")
            out.append(f"       steering {w.steering_joint}{rng}")
        else:
            out.append("       steering none")
        out.append(f"       chain    {' -> '.join([m.base_link, *w.chain])}")
    out.append("  passive     " + (", ".join(m.roles.passive_joints) or "none"))
    if m.differential:
        out.append(f"  differential {m.differential[0]} + {m.differential[1]} "
                   f"(body pitch = their mean; q_b = {m.differential_ratio:+g} q_a)")
    if m.rigid:
        fixed = m.fixed_on_chains
        out.append("  suspension  none: a rigid rover (no passive joint between the body and "
                   "the wheels" + (f"; fixed between them: {', '.join(fixed)}" if fixed else "")
                   + ")")
    out.append("  held at 0   " + (", ".join(m.roles.held_joints) or "none"))
    if meshes:
        out.append(f"  meshes      {meshes}")
    out += _interfaces(m)
    out.append("  link masses [kg]")
    for name, lm in m.link_masses.items():
        out.append(f"    {name:<28} {lm.mass:9.4f}" + ("  (default)" if lm.defaulted else "")
                   + ("  (no <inertial>: massless)" if name in m.massless_links else ""))
    if m.massless_links:
        out.append("  massless    " + ", ".join(m.massless_links)
                   + " (no <inertial>: massless in the URDF spec)")
    print("\n".join(out))
    return 0


def _interfaces(m: RoverModel) -> list[str]:
    """The ``interfaces`` lines of ``rover check`` (what the URDF declares)."""
    u = m.urdf
    if not u.declares_interfaces:
        return ["  interfaces  none declared (no <ros2_control> or <transmission> block)"]
    return ["  interfaces  (<ros2_control>/<transmission>)"] + [
        f"    {n}: {i.describe()}" for n, i in u.interfaces.items()]


def run_ros2_control(args: argparse.Namespace) -> int:
    """``slipctl rover ros2-control``."""
    from slipctl.ros.ros2_control import controllers_yaml

    m = _load(args.file)
    text = controllers_yaml(m, args.update_rate)
    if args.output is None:
        sys.stdout.write(text)
    else:
        args.output.parent.mkdir(parents=True, exist_ok=True)
        args.output.write_text(text)
        print(f"wrote {args.output}", file=sys.stderr)
    return 0


def rovers_table(files: list[Path]) -> str:
    """The Markdown table of ``files`` (see ``slipctl rover table --help``)."""
    from slipctl.core.rover.rover_file import load_rover_file

    rows = ["| rover | file | wheels | steered | passive joints | held | mass [kg] | r [m] "
            "| wheelbase x track [m] | wheel | soil |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    for f in files:
        m = load_rover_file(f)
        p = m.positions
        rows.append(
            f"| {m.name} | `{f.parent.name}/{f.name}` | {len(m.wheel_joints)} "
            f"| {len(m.steering_joints)} | {len(m.roles.passive_joints)}"
            + (" (differential)" if m.differential else "")
            + f" | {len(m.roles.held_joints)} | {m.mass:.1f} | {m.wheel.r:.4f} "
            f"| {p[:, 0].max() - p[:, 0].min():.3f} x {p[:, 1].max() - p[:, 1].min():.3f} "
            f"| {m.wheel.name} | {m.soil.name} |")
    return "\n".join(rows) + "\n\n" + quasistatic_table(files)


def quasistatic_table(files: list[Path]) -> str:
    """Per rover file: its planar model's axle pairs and slip DOF (Eq. 7-8), and equal
    slip (M2, Eq. 13) against the Eq. 11 optimum on the paper's 12 deg slope and on the
    standard bump pose (slipctl.core.quasistatic.conditions)."""
    from slipctl.core.quasistatic.conditions import (
        BUMP_CONTACT_DEG,
        TABLE2_SLOPE_DEG,
        EqualVsOptimum,
        bump_pose,
        equal_vs_optimum,
        slope_pose,
    )
    from slipctl.core.quasistatic.from_rover import PlanarTopologyError, planar_from_rover
    from slipctl.core.rover.rover_file import load_rover_file

    slope, bump = f"{TABLE2_SLOPE_DEG:g} deg slope", f"{BUMP_CONTACT_DEG:g} deg bump"
    rows = [f"| rover | axle pairs n_s | slip DOF n_s - 1 | bogies | {slope}: equal slip s "
            f"| work equal / optimum [J/m] | M2 excess | {bump}: equal slip s | work equal / "
            "optimum [J/m] | M2 excess |", "|---|---|---|---|---|---|---|---|---|---|"]
    notes: list[str] = []

    def cells(name: str, cond: str, r: EqualVsOptimum) -> str:
        if r.ratio is None or r.equal.state is None or r.optimum.state is None:
            notes.append(f"{name}, {cond}: {r.message}.")
            short = "cannot climb" if "cannot climb" in r.message else r.equal.status
            return f"{short} | - | -"
        return (f"{r.equal.state.slips[0]:.3f} | {r.equal.state.energy_per_metre:.2f} / "
                f"{r.optimum.state.energy_per_metre:.2f} | {100 * (r.ratio - 1.0):+.2f} %")

    for f in files:
        m = load_rover_file(f)
        try:
            p = planar_from_rover(m)
        except PlanarTopologyError as exc:
            notes.append(f"{m.name}: no planar model: {exc}.")
            rows.append(f"| {m.name} | - | - | - | no planar model | - | - | - | - | - |")
            continue
        rv = p.planar
        rows.append(f"| {m.name} | {p.n_s} | {p.dof.slip_dof} | {len(p.bogies)} | "
                    + cells(m.name, slope, equal_vs_optimum(rv, slope_pose(p.n_s)))
                    + " | " + cells(m.name, bump, equal_vs_optimum(rv, bump_pose(p.n_s)))
                    + " |")
    text = ("Quasi-static (paper Sec. III-IV, `slipctl quasistatic compare --rover NAME`): "
            f"equal slip (M2) against the energy optimum (Eq. 11) on a uniform {slope} (the "
            f"paper's Table 2 experiment) and on level ground with the front axle meeting a "
            f"bump at a {BUMP_CONTACT_DEG:g} deg contact angle (pitch 0). Work is the "
            "effective work per metre of travel; M2 excess = equal / optimum - 1.\n\n"
            + "\n".join(rows) + "\n")
    if notes:
        text += "\n" + "\n".join(f"* {n}" for n in notes) + "\n"
    return text


def run_table(args: argparse.Namespace) -> int:
    """``slipctl rover table``."""
    from slipctl.core.rover.locate import rover_file_path
    from slipctl.docsgen import update_section
    from slipctl.paths import config_dir

    files = ([rover_file_path(f) for f in args.files]
             or sorted((config_dir() / "rovers").glob("*.yaml")))
    text = rovers_table(files)
    sys.stdout.write(text)
    if args.write_docs:
        target = args.docs_dir / "rovers.md"
        update_section(target, "rovers-table",
                       "Generated by `slipctl rover table --write-docs`.\n\n" + text,
                       title="Rovers")
        print(f"updated {target}", file=sys.stderr)
    return 0


def run_calibrate(args: argparse.Namespace) -> int:
    """``slipctl rover calibrate``."""
    from slipctl.bag.analysis.turning import calibrate_bag, fit_report, format_fit
    from slipctl.bag.container.reader import BagReader
    from slipctl.core.offline.turning_fit import TurnFitSettings

    model = _load(args.rover)
    settings = TurnFitSettings(min_yaw_rate=args.min_yaw_rate, min_samples=args.min_samples,
                               settle=args.settle)
    if args.write is not None and args.write.exists():
        raise RoverFileError(f"{args.write}: exists; name a new file for --write")
    with BagReader(args.bag) as reader:
        fit = calibrate_bag(reader, model, settings)
    if args.write is not None:
        write_calibrated(model, fit.rover_file_keys(), args.write)
    if args.json:
        print_json({**fit_report(fit, model.name, str(args.bag)),
                    "written": str(args.write) if args.write else None})
    else:
        print(format_fit(fit, model.name, str(args.bag)))
        if args.write is not None:
            print(f"wrote {args.write}")
    return 0


def write_calibrated(model: RoverModel, keys: dict[str, object], out: Path) -> None:
    """Write a rover file at ``out``: ``model``'s rover file with ``keys`` in place of
    its effective-track keys, its paths (``urdf``, ``packages``) relative to ``out``."""
    import os

    import yaml

    from slipctl.core.rover.rover_file import load_rover_file

    if model.path is None:
        raise RoverFileError(f"rover {model.name}: no rover file to write the keys into "
                             "(a bare URDF): write a rover file first (docs/rovers.md)")
    doc = yaml.safe_load(model.path.read_text())
    data = dict(doc["rover"])
    src, dest = model.path.parent.resolve(), out.parent.resolve()

    def moved(rel: str) -> str:
        return os.path.relpath((src / rel).resolve(), dest)

    data["urdf"] = moved(str(data["urdf"]))
    if isinstance(data.get("packages"), dict):
        data["packages"] = {k: moved(str(v)) for k, v in data["packages"].items()}
    for key in ("effective_track", "effective_track_by_curvature"):
        data.pop(key, None)
    data.update(keys)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(f"# {model.name} with its effective track fitted by slipctl rover "
                   f"calibrate (from {model.path})\n"
                   + yaml.safe_dump({"rover": data}, sort_keys=False))
    load_rover_file(out)                  # what was written reads back
