"""``slipctl terramech``: the single-wheel terramechanics model from the command line."""

from __future__ import annotations

import argparse

from slipctl.cli.common import command_group, parse_range, positive_float, print_json
from slipctl.core.rover.params import soil_preset, wheel_preset, wheel_symbols
from slipctl.core.terramechanics.performance import TractionCurve, traction_curve
from slipctl.core.terramechanics.wheel import WheelSoilModel


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``terramech`` command and its subcommands."""
    tsub = command_group(
        sub, "terramech", "single-wheel terramechanics (Eq. 1-6, Fig. 2)",
        "Single-wheel terramechanics (paper Sec. II).")
    c = tsub.add_parser(
        "curve", help="performance against slip ratio for one wheel, soil and load",
        description="Solve Eq. 4 (F_N = W) at each slip ratio and print sinkage, entrance "
                    "angle, drawbar pull, resistance torque, power (Eq. 5) and tractive "
                    "efficiency (Eq. 6). Presets come from config/wheels.yaml and "
                    "config/soils.yaml.",
        epilog="example: slipctl terramech curve --wheel Wh31 --soil hit_lss1_ding2015 "
               "--load 100 --slip 0:0.9:0.05 --plot wh31.png")
    c.add_argument("--wheel", required=True, help="wheel preset name (e.g. Wh31, ElDoradoII)")
    c.add_argument("--soil", required=True, help="soil preset name (e.g. hit_lss1_ding2015)")
    c.add_argument("--load", required=True, type=positive_float, help="vertical load W [N]")
    c.add_argument("--slip", default="0:0.9:0.02",
                   help="slip ratios [-]: START:STOP:STEP or a comma list (default 0:0.9:0.02)")
    c.add_argument("--speed", type=positive_float, default=0.01,
                   help="travel speed v [m/s] for power (default 0.01, the paper's 10 mm/s)")
    c.add_argument("--json", action="store_true", help="print JSON instead of a table")
    c.add_argument("--plot", metavar="FILE.png", help="also write TE and P against slip")
    c.set_defaults(func=run_curve)


def curve_json(curve: TractionCurve, model: WheelSoilModel) -> dict[str, object]:
    """The JSON object of ``terramech curve --json``."""
    points = [
        {"slip": float(curve.slip[i]), "sinkage": float(curve.sinkage[i]),
         "theta1": float(curve.theta1[i]), "drawbar_pull": float(curve.drawbar_pull[i]),
         "resistance_torque": float(curve.resistance_torque[i]),
         "power": float(curve.power[i]),
         "tractive_efficiency": float(curve.tractive_efficiency[i]),
         "converged": bool(curve.converged[i])}
        for i in range(curve.slip.size)]
    return {
        "wheel": {"name": model.wheel.name, **wheel_symbols(model.wheel)},
        "soil": {"name": model.soil.name, **model.soil.symbols()},
        "load": curve.load, "speed": curve.speed, "units": {
            "slip": "-", "sinkage": "m", "theta1": "rad", "drawbar_pull": "N",
            "resistance_torque": "N*m", "power": "W", "tractive_efficiency": "-",
            "load": "N", "speed": "m/s"},
        "te_peak_slip": curve.te_peak_slip(),
        "eq2_max_relative_error": float(max(curve.eq2_relative_error().max(), 0.0)),
        "points": points,
    }


def format_curve(curve: TractionCurve, model: WheelSoilModel) -> str:
    """Human-readable table of a traction curve."""
    lines = [f"wheel {model.wheel.name} (r = {model.wheel.r} m, b = {model.wheel.b} m, "
             f"r_s = {model.wheel.r_s:.4f} m) on soil {model.soil.name}, "
             f"W = {curve.load:g} N, v = {curve.speed:g} m/s",
             f"{'slip [-]':>9} {'sinkage [m]':>12} {'theta1 [rad]':>13} {'F_DP [N]':>10} "
             f"{'M_R [N*m]':>10} {'P [W]':>9} {'TE [-]':>8}"]
    for i in range(curve.slip.size):
        flag = "" if curve.converged[i] else "  (load not borne: sinks past the axle)"
        lines.append(
            f"{curve.slip[i]:9.3f} {curve.sinkage[i]:12.5f} {curve.theta1[i]:13.4f} "
            f"{curve.drawbar_pull[i]:10.3f} {curve.resistance_torque[i]:10.4f} "
            f"{curve.power[i]:9.4f} {curve.tractive_efficiency[i]:8.3f}{flag}")
    lines.append(f"TE peaks at s = {curve.te_peak_slip():.3f}; Eq. 2 closed form differs from "
                 f"the integrated M_R by at most {100 * curve.eq2_relative_error().max():.1f} %")
    return "\n".join(lines)


def run_curve(args: argparse.Namespace) -> int:
    """``terramech curve``."""
    model = WheelSoilModel(wheel_preset(args.wheel), soil_preset(args.soil))
    curve = traction_curve(model, args.load, parse_range(args.slip), args.speed)
    if args.json:
        print_json(curve_json(curve, model))
    else:
        print(format_curve(curve, model))
    if args.plot:
        from slipctl.experiments.studies.fig2 import plot_curves

        plot_curves({model.wheel.name: curve}, args.plot,
                    title=f"{model.soil.name}, W = {args.load:g} N")
        if not args.json:
            print(f"plot written to {args.plot}")
    return 0
