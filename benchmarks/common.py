"""Shared bits of the benchmark scripts: machine description, timing, docs output."""

from __future__ import annotations

import argparse
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path

BENCHMARKS_MD = Path(__file__).resolve().parent.parent / "docs" / "BENCHMARKS.md"


def machine() -> str:
    """One line describing the CPU, core count and Python."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}"


def best_time(fn: Callable[[], object], repeat: int = 5, number: int = 1) -> float:
    """Best wall time [s] of ``number`` calls of ``fn`` over ``repeat`` runs, per call."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best


def write_section(name: str, markdown: str) -> None:
    """Rewrite section ``name`` of docs/BENCHMARKS.md."""
    from slipctl.docsgen import update_section

    update_section(BENCHMARKS_MD, name, markdown, title="Benchmarks")


def graph_main(doc: str, run: Callable[[int, int], str], section: str, title: str) -> None:
    """The command line of a graph benchmark: ``--periods``, ``--runs``, ``--write``
    (section ``section`` of docs/BENCHMARKS.md, headed ``title``); the process pinned to
    a free core as every experiment run process pins itself."""
    ap = argparse.ArgumentParser(description=doc.split("\n\n", maxsplit=1)[0])
    ap.add_argument("--periods", type=int, default=1000)
    ap.add_argument("--runs", type=int, default=2)
    ap.add_argument("--write", action="store_true", help="update docs/BENCHMARKS.md")
    ns = ap.parse_args()
    from slipctl.domains import pin_to_free_cpu

    claim = pin_to_free_cpu()
    text = run(ns.periods, ns.runs)
    if claim is not None:
        text += f"\n\nThe benchmark process was pinned to core {claim.domain}, as runs are."
    print(text)
    if ns.write:
        write_section(section, f"## {title}\n\n" + text)


def study_outputs(ap: argparse.ArgumentParser, default: Path, what: str) -> None:
    """``--out`` (the folder of the bags and the JSON, ``default``), ``--reuse`` (replay
    a ``what``'s bag found there instead of recording it) and ``--json``."""
    ap.add_argument("--out", type=Path, default=default,
                    help=f"folder of the bags and the JSON (default {default})")
    ap.add_argument("--reuse", action="store_true",
                    help=f"replay a {what}'s bag found in --out instead of recording it")
    ap.add_argument("--json", action="store_true", help="also print the results as JSON")


def number_list(ap: argparse.ArgumentParser, option: str, text: str,
                kind: Callable[[str], float], what: str = "numbers") -> list[float]:
    """The comma-separated ``what`` ``text`` of ``option``, each read by ``kind``; a bad
    one ends the command with ``ap.error`` naming the option and the text."""
    try:
        return [kind(s) for s in text.split(",")]
    except ValueError:
        ap.error(f"{option} {text!r} must be {what} separated by commas")
