"""Command-line options of the bag tools: recorder, player, and the offline analyses (no rclpy)."""

from __future__ import annotations

import argparse


def record_arguments(ap: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the recorder's options to ``ap``."""
    ap.add_argument("-o", "--output", default=None,
                    help="bag: NAME.mcap, or a folder for the bag-directory form "
                         "(default bags/run_<date>_<time>.mcap)")
    ap.add_argument("--topics", nargs="+", default=None, metavar="TOPIC",
                    help="record only these (default: all topics)")
    ap.add_argument("--chunk-size", type=int, default=None, metavar="BYTES",
                    help="uncompressed chunk size bound (default 1 MiB)")
    ap.add_argument("--flush-period", type=float, default=None, metavar="SEC",
                    help="finish the chunk in progress at least this often (default 1 s)")
    ap.add_argument("--compression", choices=("zstd", "none"), default=None,
                    type=str.lower)
    ap.add_argument("--overwrite", action="store_true", default=None,
                    help="replace an existing bag at --output (refused otherwise)")
    ap.add_argument("--discovery-period", type=float, default=None, metavar="SEC")
    return ap


def play_arguments(ap: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the player's options to ``ap``."""
    ap.add_argument("bag", nargs="?", default=None, help="an .mcap file or a bag directory")
    ap.add_argument("--rate", type=float, default=None, help="playback rate (default 1)")
    ap.add_argument("--loop", action="store_true", default=None, help="loop forever")
    ap.add_argument("--topics", nargs="+", default=None, metavar="TOPIC")
    ap.add_argument("--remap", nargs="+", default=None, metavar="OLD:=NEW")
    ap.add_argument("--start-offset", type=float, default=None, metavar="SEC",
                    help="skip the first SEC seconds of the bag")
    ap.add_argument("--no-clock", action="store_true", help="do not publish /clock")
    ap.add_argument("--clock-hz", type=float, default=None,
                    help="generated /clock rate when the bag has none (default 100)")
    ap.add_argument("--start-delay", type=float, default=None, metavar="SEC",
                    help="wait for subscribers to match before playing (default 0.5)")
    ap.add_argument("--allow-damaged", action="store_true", default=None,
                    help="play what can be read of a damaged bag (refused otherwise)")
    return ap


def damage_argument(ap: argparse.ArgumentParser) -> None:
    """``--allow-damaged``: use what can be read of a damaged bag, exit 0."""
    ap.add_argument("--allow-damaged", action="store_true",
                    help="read what can be read of a damaged or truncated bag (lost chunks "
                         "and undecodable messages are still reported) and exit 0")


def input_arguments(ap: argparse.ArgumentParser) -> None:
    """Where a bag's signals are and how to read them (see docs/bags.md)."""
    g = ap.add_argument_group("rover and inputs (defaults: our own bags)")
    g.add_argument("--rover", "--description", dest="description", default=None,
                   metavar="ROVER|FILE|bag",
                   help="the rover (--description is the same option): a shipped rover "
                        "of config/rovers/ (eldorado2, rocker_bogie6, skid4; default "
                        "eldorado2, or the bag's /robot_description if it has one), a "
                        "rover file "
                        "(docs/rovers.md), a YAML file (rover_description: ...), a URDF "
                        "file, or 'bag'")
    g.add_argument("--wheel-radius", type=float, default=None, metavar="M",
                   help="replace the description's wheel radius [m]")
    g.add_argument("--shearing-radius", type=float, default=None, metavar="M",
                   help="replace the shearing radius r_s [m] (default: the description's; "
                        "the wheel radius for a URDF)")
    g.add_argument("--joint-states", default=None, metavar="TOPIC",
                   help="JointState topic with the wheel joints (default /joint_states, "
                        "or the only JointState topic)")
    g.add_argument("--motion", default=None, metavar="TOPIC",
                   help="body motion: Odometry, PoseStamped, PoseWithCovarianceStamped, "
                        "TransformStamped, TFMessage or TwistStamped (default /odom, or the "
                        "only such topic)")
    g.add_argument("--motion-frame", default=None, metavar="FRAME",
                   help="child frame to follow in a TFMessage topic (/tf)")
    g.add_argument("--wheel-speed-unit", choices=("rad/s", "rpm", "ticks"), default="rad/s",
                   help="unit of the wheel joints' velocity (and position with "
                        "--wheel-speed-from position): wheel or motor rad/s, motor RPM, "
                        "encoder ticks; see --gear-ratio, --ticks-per-rev")
    g.add_argument("--gear-ratio", type=float, default=1.0, metavar="N",
                   help="motor revolutions per wheel revolution (default 1: the values are "
                        "the wheel's own)")
    g.add_argument("--ticks-per-rev", type=float, default=None, metavar="N",
                   help="encoder ticks per motor revolution (with --wheel-speed-unit ticks)")
    g.add_argument("--wheel-speed-from", choices=("velocity", "position"), default="velocity",
                   help="wheel speed from the joints' velocity (default) or differentiated "
                        "from their position")
    g.add_argument("--window", type=float, default=0.2, metavar="SEC",
                   help="width of the centred local line that smooths and differentiates "
                        "poses and wheel speeds [s] (default 0.2)")
    g.add_argument("--clock-offset", type=float, default=None, metavar="SEC",
                   help="motion clock minus encoder clock [s] (default: estimated)")


def slip_arguments(ap: argparse.ArgumentParser) -> None:
    """The options of ``bag slip`` beyond :func:`input_arguments`."""
    g = ap.add_argument_group("slip estimate")
    g.add_argument("--v-min", type=float, default=0.02, metavar="M/S",
                   help="standstill below this body and wheel speed [m/s] (default 0.02)")
    g.add_argument("--min-turn-radius", type=float, default=None, metavar="M",
                   help="turn radius below which the rover counts as turning in place [m] "
                        "(default: the half track of the description)")
    g.add_argument("--max-gap", type=float, default=0.1, metavar="SEC",
                   help="motion or encoder gaps longer than this are excluded [s] (0.1)")
    g.add_argument("--max-offset", type=float, default=1.0, metavar="SEC",
                   help="search the clock offset within +-SEC (default 1)")
    g.add_argument("--glitch-jump", type=float, default=0.02, metavar="M",
                   help="motion capture: never reject a sample closer than this to the "
                        "running median [m] (default 0.02)")
    g.add_argument("--max-speed", type=float, default=3.0, metavar="M/S",
                   help="motion capture: a faster step between samples is a jump [m/s] (3)")
