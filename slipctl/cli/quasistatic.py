"""``slipctl quasistatic``: the planar quasi-static analysis (Eq. 7-13, Fig. 7)."""

from __future__ import annotations

import argparse
import math

from slipctl.cli.common import UsageError, command_group, parse_range, positive_float, print_json


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``quasistatic`` command and its subcommands."""
    qsub = command_group(
        sub, "quasistatic", "planar quasi-static equilibrium and optimal slips (Eq. 7-13)",
        "Quasi-static planar rover model (paper Sec. III-IV) on the El-Dorado II preset"
        " (config/eldorado2.yaml). See docs/quasistatic.md.")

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
    o.set_defaults(func=run_solve)

    d = qsub.add_parser("dof", help="the DOF count of Eq. 7 for n_s planar wheels",
                        description="Unknown forces and slip-ratio DOF (Eq. 7).")
    d.add_argument("--n-s", type=int, default=2, help="planar wheels (2, 3, 4: 4-, 6-, "
                                                       "8-wheeled rovers)")
    d.add_argument("--json", action="store_true", help="print JSON")
    d.set_defaults(func=run_dof)


def _check_slope(deg: float) -> float:
    if not math.isfinite(deg) or abs(deg) >= 60.0:
        raise UsageError(f"--slope-deg {deg!r} must be finite and within (-60, 60) degrees")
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
    res = run_fig7(slope_deg=slope, ratios=ratios, distance=args.distance)
    if args.json:
        print_json(fig7_json(res))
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
    from slipctl.core.quasistatic.planar import PlanarPose, planar_rover_from_preset
    from slipctl.core.rover.preset import load_rover

    slope = _check_slope(args.slope_deg)
    model = QuasiStaticModel(planar_rover_from_preset(load_rover()))
    pose = PlanarPose.uniform_slope(math.radians(slope), 2)
    res = model.solve_ratios(pose, [1.0 / args.ratio])
    st = res.state if res.ok else None
    omegas = (model.wheel_speeds(pose, st.slips, args.speed).tolist()
              if st is not None else None)
    if args.json:
        out: dict[str, object] = {"slope_deg": slope, "ratio": args.ratio,
                                  "status": res.status, "message": res.message}
        if st is not None:
            out.update(slips=st.slips.tolist(), F_N=st.F_N.tolist(), F_DP=st.F_DP.tolist(),
                       M_R=st.M_R.tolist(), torque=st.torque.tolist(),
                       sinkage=st.sinkage.tolist(), energy=st.energy(args.distance),
                       distance=args.distance, residual=st.residual, speed=args.speed,
                       wheel_speeds=omegas)
        print_json(out)
        return 0 if res.ok else 1
    print(f"slope {slope:g} deg, omega_1/omega_2 = {args.ratio:g}: {res.message}")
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

    d = slip_dof(args.n_s)
    if args.json:
        print_json(asdict(d))
    else:
        print(f"n_s = {d.n_s} ({2 * d.n_s}-wheeled rover): {d.n_links} links, {d.n_joints} "
              f"joints, unknown forces delta_f = {d.unknown_forces}, slip-ratio DOF "
              f"delta_s = {d.slip_dof}")
    return 0
