"""Where an experiment command writes: its folder under ``out/``, and the docs on request.

Every report and plot goes to the command's output folder (``out/NAME`` by
default, ignored by git), so running a command leaves the checkout as it was.
Regenerating the documentation is an explicit option (``--write-docs``): then the
report's sections are also written into ``docs/results.md`` (and the benchmark
sections into ``docs/BENCHMARKS.md``) and the plots copied into ``docs/``, where the
sections' image links expect them.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

from slipctl.docsgen import update_section


@dataclass(frozen=True)
class Outputs:
    """The output folder of a command, and the docs folder when it regenerates them.

    Attributes
    ----------
    folder : the command's own output folder (created on first write).
    docs : the documentation folder (``docs``) to update too; None: leave it alone.
    """

    folder: Path
    docs: Path | None = None

    def path(self, name: str) -> Path:
        """A file of the output folder (the folder is created)."""
        self.folder.mkdir(parents=True, exist_ok=True)
        return self.folder / name

    def report(self, name: str, section: str, markdown: str,
               plots: tuple[Path, ...] = ()) -> list[Path]:
        """Write ``markdown`` as ``NAME.md``; with docs, as section ``section`` of
        docs/results.md, its plots copied beside it.  Returns the files written."""
        written = [self.path(f"{name}.md")]
        written[0].write_text(markdown.rstrip() + "\n")
        if self.docs is not None:
            self.docs.mkdir(parents=True, exist_ok=True)
            results = self.docs / "results.md"
            update_section(results, section, markdown, title="Results")
            written.append(results)
            for p in plots:
                if p.parent.resolve() != self.docs.resolve():
                    shutil.copyfile(p, self.docs / p.name)
                written.append(self.docs / p.name)
        return written

    def plots(self, plots: tuple[Path, ...]) -> list[Path]:
        """With docs, copy ``plots`` into the docs folder (no section changes)."""
        if self.docs is None:
            return []
        self.docs.mkdir(parents=True, exist_ok=True)
        for p in plots:
            if p.parent.resolve() != self.docs.resolve():
                shutil.copyfile(p, self.docs / p.name)
        return [self.docs / p.name for p in plots]

    def benchmark(self, section: str, markdown: str) -> list[Path]:
        """Write a benchmark section to ``NAME.md`` and, with docs, docs/BENCHMARKS.md."""
        written = [self.path(f"{section}.md")]
        written[0].write_text(markdown.rstrip() + "\n")
        if self.docs is not None:
            target = self.docs / "BENCHMARKS.md"
            update_section(target, section, markdown, title="Benchmarks")
            written.append(target)
        return written
