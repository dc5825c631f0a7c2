"""The ``slipctl`` command: one entry point, one subcommand per tool.

Each tool module exposes ``register(subparsers)`` that adds its parser and
sets ``func`` (returning an exit code).  Domain errors (bad presets, bad
input files, out-of-range values) print one clear line and exit 2; no traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from slipctl import __version__
from slipctl.core.errors import DomainError

# tool modules, in the order --help lists them
_TOOLS = (
    "slipctl.cli.terramech",
    "slipctl.cli.experiment",
    "slipctl.cli.quasistatic",
    "slipctl.cli.bag",
    "slipctl.cli.view",
    "slipctl.cli.rover",
)


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser (all subcommands registered)."""
    parser = argparse.ArgumentParser(
        prog="slipctl",
        description="Slip-ratio-coordinated rover control (Ding et al.): terramechanics, "
                    "quasi-static analysis, simulation, bags and paper reproductions.",
        epilog="Run 'slipctl COMMAND --help' for the options of a command.",
    )
    parser.add_argument("--version", action="version", version=f"slipctl {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    import importlib

    for name in _TOOLS:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code: int = args.func(args)
    except (DomainError, OSError) as exc:
        # the domain errors (ParameterError, bag errors, UsageError...): one line, exit 2;
        # anything else is a programming error and keeps its traceback
        print(f"slipctl {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"slipctl {args.command}: interrupted", file=sys.stderr)
        return 130
    return code


if __name__ == "__main__":
    sys.exit(main())
