"""``slipctl quasistatic``: the planar quasi-static analysis (Eq. 7-13, Fig. 7)."""

from __future__ import annotations

import argparse
import math
from typing import TYPE_CHECKING

from slipctl.cli.common import UsageError, command_group, parse_range, positive_float, print_json

if TYPE_CHECKING:
    from slipctl.core.quasistatic.from_rover import PlanarFromRover


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``quasistatic`` command and its subcommands."""
    qsub = command_group(
        sub, "quasistatic", "planar quasi-static equilibrium and optimal slips (Eq. 7-13)",
        "Quasi-static planar rover model (paper Sec. III-IV) on El-Dorado II"
        " (config/rovers/eldorado2.yaml), or on any rover file's own geometry with --rover"
        " (its axle pairs, bogies and masses; docs/rovers.md). See docs/quasistatic.md.")

    s = qsub.add_parser(
        "sweep", help="energy and slips against omega_1/omega_2 on a slope (Fig. 7)",
        description="For each angular-velocity ratio omega_1/omega_2 (front over rear) solve "
                    "the planar equilibrium (Eq. 9-10) with the wheel-soil model and print the "
                    "slips s1, s2 and the effective energy to travel the distance; then the "
                    "energy optimum (Eq. 11, scipy SLSQP) and the equal-slip point (Eq. 13).",
        epilog="example: slipctl quasistatic sweep --slope-deg 9 --plot fig7.png")
    s.add_argument("--slope-deg", type=float, default=9.0,
                   help="uniform slope [deg], uphill positive (default 9, as in the paper)")
    s.add_argument("--ratios", default=None,
                   help="omega_1/omega_2 values [-], comma list or START:STOP:STEP (default "
                        "the paper's 1, 1.05, 1.1, 1.2, 1.4, 1.7, 2 and their inverses)")
    s.add_argument("--distance", type=positive_float, default=0.5,
                   help="travel distance for the energy [m] (default 0.5, as in the paper)")
    s.add_argument("--json", action="store_true", help="print JSON instead of a table")
    s.add_argument("--plot", metavar="FILE.png",
                   help="write energy (log ratio axis, optimum and equal slip marked) and "
                        "slips against the ratio")
    s.add_argument("--write-results", metavar="FILE.md",
                   help="update the 'fig7-quasistatic' section of this Markdown file "
                        "(e.g. docs/results.md), with the 6/8-wheel generalisation")
    _rover_option(s)
    s.set_defaults(func=run_sweep)

    o = qsub.add_parser(
        "solve", help="the equilibrium at one omega_1/omega_2 on a slope",
        description="Solve the planar equilibrium (Eq. 9-10) at one angular-velocity ratio "
                    "and print the Eq. 12 wheel speeds. Exit status 1 when no equilibrium "
                    "exists (cannot climb, lift-off, torque limit).")
    o.add_argument("--slope-deg", type=float, default=9.0, help="uniform slope [deg]")
    o.add_argument("--ratio", type=positive_float, default=1.0,
                   help="omega_1/omega_2 [-] (default 1)")
    o.add_argument("--distance", type=positive_float, default=0.5,
                   help="travel distance for the energy [m] (default 0.5)")
    o.add_argument("--speed", type=positive_float, default=0.05,
                   help="desired body speed for the Eq. 12 wheel speeds [m/s] (default 0.05)")
    o.add_argument("--json", action="store_true", help="print JSON")
    _rover_option(o)
    o.set_defaults(func=run_solve)

    c = qsub.add_parser(
        "compare", help="equal slip (M2, Eq. 13) against the Eq. 11 optimum on one condition",
        description="Solve the equal-slip equilibrium (Eq. 13, the M2 law) and the "
                    "energy-optimal slip distribution (Eq. 11, its n_s - 1 slip DOF of "
                    "Eq. 8) on a uniform slope or on level ground with the front axle "
                    "meeting a bump, and print how much more effective work per metre "
                    "equal slip needs. Exit status 1 when either has no equilibrium.",
        epilog="example: slipctl quasistatic compare --rover rocker_bogie6 --bump-deg 20")
    where = c.add_mutually_exclusive_group()
    where.add_argument("--slope-deg", type=float, default=None,
                       help="uniform slope [deg], uphill positive (default 12, the paper's "
                            "Table 2 experiment)")
    where.add_argument("--bump-deg", type=float, default=None,
                       help="level ground, the front wheel meeting a bump at this contact "
                            "angle [deg] (pitch and joints 0)")
    c.add_argument("--distance", type=positive_float, default=0.5,
                   help="travel distance for the energy [m] (default 0.5)")
    c.add_argument("--json", action="store_true", help="print JSON")
    _rover_option(c)
    c.set_defaults(func=run_compare)

    d = qsub.add_parser("dof", help="the DOF count of Eq. 7 for n_s planar wheels",
                        description="Unknown forces and slip-ratio DOF (Eq. 7).")
    d.add_argument("--n-s", type=int, default=None, help="planar wheels (2, 3, 4: 4-, 6-, "
                                                          "8-wheeled rovers; default 2)")
    d.add_argument("--json", action="store_true", help="print JSON")
    _rover_option(d, "count the planar wheels (axle pairs) of this rover file instead of "
                     "--n-s")
    d.set_defaults(func=run_dof)


def _rover_option(p: argparse.ArgumentParser, text: str | None = None) -> None:
    p.add_argument("--rover", metavar="FILE", default=None,
                   help=text or "a rover file, or a shipped rover's name (eldorado2, "
                        "rocker_bogie6, skid4): its planar model from its own geometry "
                        "(default: El-Dorado II, eldorado2)")


def _planar(spec: str | None) -> PlanarFromRover:
    """The rover file's planar model (None: El-Dorado II's, the default rover's)."""
    from slipctl.core.quasistatic.from_rover import default_planar, planar_from_rover

    if spec is None:
        return default_planar()
    from slipctl.core.rover.locate import rover_file_path
    from slipctl.core.rover.rover_file import load_rover_file

    return planar_from_rover(load_rover_file(rover_file_path(spec)))


def _rover_json(p: PlanarFromRover) -> dict[str, object]:
    return {"n_s": p.n_s, "slip_dof": p.dof.slip_dof, "axles": [list(a) for a in p.axles],
            "rockers": list(p.rockers), "bogies": [list(b) for b in p.bogies]}


def _check_slope(deg: float, option: str = "--slope-deg") -> float:
    if not math.isfinite(deg) or abs(deg) >= 60.0:
        raise UsageError(f"{option} {deg!r} must be finite and within (-60, 60) degrees")
    return deg


def run_sweep(args: argparse.Namespace) -> int:
    """``quasistatic sweep``."""
    from slipctl.experiments.studies.fig7_quasistatic import (
        fig7_json,
        format_fig7,
        multiwheel_rows,
        plot_fig7,
        results_markdown,
        run_fig7,
    )

    slope = _check_slope(args.slope_deg)
    ratios = None
    if args.ratios is not None:
        r = parse_range(args.ratios)
        if r.size == 0 or not all(math.isfinite(v) and v > 0.0 for v in r):
            raise UsageError(f"--ratios {args.ratios!r}: need positive finite values")
        ratios = sorted(float(v) for v in r)
    if args.rover is not None and args.write_results:
        raise UsageError("--write-results writes El-Dorado II's Fig. 7 section: not with "
                         f"--rover {args.rover!r}")
    p = _planar(args.rover)
    res = run_fig7(slope_deg=slope, ratios=ratios, distance=args.distance, rover=p.planar)
    if args.json:
        print_json({**fig7_json(res), "planar": _rover_json(p)})
    else:
        print(format_fig7(res))
    if args.plot:
        plot_fig7(res, args.plot)
        if not args.json:
            print(f"plot written to {args.plot}")
    if args.write_results:
        from pathlib import Path

        from slipctl.docsgen import update_section

        plot_name = Path(args.plot).name if args.plot else "quasistatic-fig7.png"
        update_section(args.write_results, "fig7-quasistatic",
                       results_markdown(res, multiwheel_rows(slope), plot_name),
                       title="Results")
        if not args.json:
            print(f"section fig7-quasistatic written to {args.write_results}")
    return 0


def run_solve(args: argparse.Namespace) -> int:
    """``quasistatic solve``."""
    from slipctl.core.quasistatic.model import QuasiStaticModel
    from slipctl.core.quasistatic.planar import PlanarPose

    slope = _check_slope(args.slope_deg)
    p = _planar(args.rover)
    model = QuasiStaticModel(p.planar)
    n_s = model.rover.n_s
    pose = PlanarPose.uniform_slope(math.radians(slope), n_s)
    # wheels 2..n_s alike (on a uniform slope), as the sweep sets them
    res = model.solve_ratios(pose, [1.0 / args.ratio] * (n_s - 1))
    st = res.state if res.ok else None
    omegas = (model.wheel_speeds(pose, st.slips, args.speed).tolist()
              if st is not None else None)
    if args.json:
        out: dict[str, object] = {"slope_deg": slope, "ratio": args.ratio,
                                  "status": res.status, "message": res.message,
                                  "planar": _rover_json(p)}
        if st is not None:
            out.update(slips=st.slips.tolist(), F_N=st.F_N.tolist(), F_DP=st.F_DP.tolist(),
                       M_R=st.M_R.tolist(), torque=st.torque.tolist(),
                       sinkage=st.sinkage.tolist(), energy=st.energy(args.distance),
                       distance=args.distance, residual=st.residual, speed=args.speed,
                       wheel_speeds=omegas)
        print_json(out)
        return 0 if res.ok else 1
    print(f"{model.rover.name}: slope {slope:g} deg, omega_1/omega_2 = {args.ratio:g}: "
          f"{res.message}")
    if st is not None:
        for i in range(st.slips.size):
            print(f"  wheel {i + 1}: s = {st.slips[i]:.4f}, F_N = {st.F_N[i]:.2f} N (pair), "
                  f"F_DP = {st.F_DP[i]:.2f} N, T = {st.torque[i]:.3f} N*m per wheel, "
                  f"sinkage = {1000 * st.sinkage[i]:.1f} mm")
        print(f"  energy for {args.distance:g} m: {st.energy(args.distance):.3f} J; "
              f"residual {st.residual:.1e} G")
        assert omegas is not None
        print(f"  Eq. 12 wheel speeds for {args.speed:g} m/s: "
              + ", ".join(f"{w:.4f}" for w in omegas) + " rad/s")
    return 0 if res.ok else 1


def run_dof(args: argparse.Namespace) -> int:
    """``quasistatic dof``."""
    from dataclasses import asdict

    from slipctl.core.quasistatic.planar import slip_dof

    # no --rover: the Eq. 7 count of --n-s planar wheels (no rover behind it)
    p = _planar(args.rover) if args.rover is not None else None
    if p is not None and args.n_s is not None and args.n_s != p.n_s:
        raise UsageError(f"--n-s {args.n_s} but --rover {args.rover!r} has {p.n_s} axle "
                         "pairs: give one of them")
    d = p.dof if p is not None else slip_dof(2 if args.n_s is None else args.n_s)
    if args.json:
        print_json({**asdict(d), "planar": None if p is None else _rover_json(p)})
        return 0
    if p is not None:
        print(f"{p.planar.name}: axle pairs, front first: "
              + "; ".join(f"{a} + {b}" for a, b in p.axles))
        print("  rockers (rigid with the body through the differential): "
              + (", ".join(p.rockers) or "none"))
        print("  bogies (the planar joints): "
              + ("; ".join(f"{a} + {b}" for a, b in p.bogies) or "none"))
    print(f"n_s = {d.n_s} ({2 * d.n_s}-wheeled rover): {d.n_links} links, {d.n_joints} "
          f"joints, unknown forces delta_f = {d.unknown_forces}, slip-ratio DOF "
          f"delta_s = {d.slip_dof}")
    return 0


def run_compare(args: argparse.Namespace) -> int:
    """``quasistatic compare``."""
    from slipctl.core.quasistatic.conditions import (
        TABLE2_SLOPE_DEG,
        bump_pose,
        equal_vs_optimum,
        slope_pose,
    )
    p = _planar(args.rover)
    rv = p.planar
    if args.bump_deg is not None:
        deg = _check_slope(args.bump_deg, "--bump-deg")
        pose, cond = bump_pose(rv.n_s, deg), f"level ground, front axle on a {deg:g} deg bump"
    else:
        deg = _check_slope(TABLE2_SLOPE_DEG if args.slope_deg is None else args.slope_deg)
        pose, cond = slope_pose(rv.n_s, deg), f"uniform {deg:g} deg slope"
    r = equal_vs_optimum(rv, pose, cond)
    D = args.distance
    points = (("equal_slip", r.equal), ("optimum", r.optimum))
    if args.json:
        out: dict[str, object] = {
            "rover": rv.name, "condition": cond, "n_s": rv.n_s, "slip_dof": rv.n_s - 1,
            "planar": _rover_json(p), "distance": D, "ok": r.ok, "ratio": r.ratio,
            "excess": r.excess, "message": r.message,
            "optimizer": {"success": r.info.success, "message": r.info.message,
                          "iterations": r.info.iterations}}
        for key, res in points:
            st = res.state if res.ok else None
            out[key] = {"status": res.status, "message": res.message,
                        "slips": None if st is None else st.slips.tolist(),
                        "energy": None if st is None else st.energy(D),
                        "energy_per_metre": None if st is None else st.energy_per_metre}
        print_json(out)
        return 0 if r.ok else 1
    print(f"{rv.name}: {cond}; n_s = {rv.n_s} axle pairs, slip DOF n_s - 1 = {rv.n_s - 1}")
    for label, res in (("equal slip (Eq. 13, M2)", r.equal), ("optimum (Eq. 11)", r.optimum)):
        st = res.state if res.ok else None
        if st is None and res is r.optimum and res.message == r.equal.message:
            print(f"  {label:24s} (as equal slip)")
        elif st is None:
            print(f"  {label:24s} {res.message}")
        else:
            print(f"  {label:24s} s = " + ", ".join(f"{v:.4f}" for v in st.slips)
                  + f"; {st.energy(D):.3f} J for {D:g} m ({st.energy_per_metre:.3f} J/m)")
    if r.ratio is not None and r.excess is not None:
        print(f"  equal slip needs {r.ratio:.5f} x the optimum's work "
              f"({100 * r.excess:+.3f} %)")
    return 0 if r.ok else 1
