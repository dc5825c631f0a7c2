"""Small helpers shared by the command-line tools."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

import numpy as np

from slipctl.core.errors import DomainError


class UsageError(DomainError):
    """A command-line value is refused; the message names the option and the value."""


def parse_range(text: str) -> np.ndarray:
    """``START:STOP:STEP`` (STOP included) or a comma list, as a float array.

    Raises UsageError (a DomainError) with the offending text.
    """
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) != 3:
                raise ValueError
            start, stop, step = parts
            if step <= 0.0 or stop < start:
                raise ValueError
            count = math.floor((stop - start) / step + 1e-9) + 1
            return np.round(start + step * np.arange(count), 12)
        return np.array([float(p) for p in text.split(",") if p.strip()], dtype=float)
    except ValueError:
        raise UsageError(
            f"bad range {text!r}: use START:STOP:STEP with STEP > 0 (e.g. 0:0.9:0.02) "
            "or a comma list (e.g. 0.1,0.2,0.3)") from None


def positive_float(text: str) -> float:
    """argparse type: a finite float > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value) or value <= 0.0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number > 0")
    return value


def _clean(obj: Any) -> Any:
    """JSON-safe copy: numpy scalars to Python, NaN/inf to None."""
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, np.bool_ | bool):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        f = float(obj)
        return f if math.isfinite(f) else None
    return obj


def print_json(obj: Any) -> None:
    """Print an object as indented JSON (NaN and inf as null)."""
    json.dump(_clean(obj), sys.stdout, indent=2)
    sys.stdout.write("\n")


Subparsers = argparse._SubParsersAction  # argparse's type of add_subparsers()


def command_group(sub: Subparsers[argparse.ArgumentParser], name: str, summary: str,
                  description: str, metavar: str = "SUBCOMMAND"
                  ) -> Subparsers[argparse.ArgumentParser]:
    """Add the command ``name`` (``summary`` in the command list, ``description`` in its
    --help) whose subcommands are required; returns its subparsers."""
    p = sub.add_parser(name, help=summary, description=description)
    return p.add_subparsers(dest=f"{name}_command", metavar=metavar, required=True)
