"""Start, step and stop of M3 on every shipped rover, flat and bumped (issue 28).

One scheduled run per rover, terrain and law through the whole ROS graph
(:mod:`slipctl.experiments.studies.start_step`: v_d 0.2 m/s from standstill, 0.1 m/s at
6 s, 0.2 m/s at 10 s, a stop at 14 s), one after the other; a table per rover and
terrain of the peak over v_d, the floor after 0.95 v_d, each step's overshoot, a
reversal, the command step RMS, and a plot under ``--out``.

Each run of a law in ``--reference-laws`` (default: ``after``) gets its reference runs
(:func:`slipctl.experiments.studies.start_step.with_references`: the same rover, ground
and law at each step's new v_d from the start) for each step's own overshoot, shown
next to its largest excess over v_d.

Run: ``python -m benchmarks.start_step [--rovers eldorado2,skid4] [--terrains flat]
[--laws after,before] [--reference-laws after] [--write-docs]`` (``--write-docs``
rewrites the section ``start-step`` of docs/controller-core.md and copies the plot to
docs/start_step.png; without it the plot stays under ``--out``, out/ by default).
About 16.5 s of simulated time a run and 14-22 s a reference run: 12 runs and 12
reference runs for the defaults, about 8 min of wall time at load 6.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

DOC = Path(__file__).resolve().parent.parent / "docs" / "controller-core.md"


def main(argv: list[str] | None = None) -> int:
    """The command line (module docstring)."""
    from slipctl.experiments.studies import start_step as study
    from slipctl.experiments.studies.rovers import shipped_rovers

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n", maxsplit=1)[0])
    ap.add_argument("--rovers", default=",".join(shipped_rovers()),
                    help="shipped rovers or rover files, comma-separated (default: all)")
    ap.add_argument("--terrains", default=",".join(study.TERRAINS))
    ap.add_argument("--laws", default="after,before",
                    help=f"of {', '.join(study.LAWS)} (default after,before)")
    ap.add_argument("--reference-laws", default="after",
                    help="laws whose runs get reference runs for each step's own overshoot "
                         "(default after; empty: none)")
    ap.add_argument("--out", type=Path, default=Path("out"))
    ap.add_argument("--write-docs", action="store_true",
                    help="rewrite the start-step section of docs/controller-core.md")
    ns = ap.parse_args(argv)
    laws = [s for s in ns.laws.split(",") if s]
    referenced = {s for s in ns.reference_laws.split(",") if s}
    bad = [s for s in [*laws, *sorted(referenced)] if s not in study.LAWS]
    if bad:
        print(f"start_step: unknown law(s) {', '.join(bad)}; known: "
              f"{', '.join(study.LAWS)}", file=sys.stderr)
        return 2
    bags = ns.out / "start_step"
    rows = []
    t0 = time.monotonic()
    for rover in [s for s in ns.rovers.split(",") if s]:
        for terrain in [s for s in ns.terrains.split(",") if s]:
            for law in laws:
                name = f"{Path(rover).stem}_{terrain}_{law}"
                row = study.run_one(rover, terrain, law, bags / f"{name}.mcap")
                if law in referenced:
                    row = study.with_references(row, bags)
                rows.append(row)
                print(f"[{time.monotonic() - t0:6.0f} s] {name}: peak {row.figures.peak:.3f}",
                      file=sys.stderr, flush=True)
    png = study.plot(rows, ns.out / "start_step.png")
    print(study.markdown(rows, png))
    if ns.write_docs:
        import shutil

        from slipctl.docsgen import update_section

        shutil.copyfile(png, DOC.parent / "start_step.png")
        update_section(DOC, study.SECTION, study.markdown(rows, Path("start_step.png")))
        print(f"wrote section {study.SECTION} of {DOC}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
