"""A batch's tidy result table: one row per run, JSON lines and CSV, written as runs finish.

``runs.jsonl`` is the record (one :meth:`RunResult.to_row` mapping a line, appended
and flushed as each run finishes, so a crash loses at most the line being written);
``runs.csv`` holds the same rows for spreadsheets and pandas: the columns are every
row field, plus the terrain-parameter (``terrain.NAME``) and override
(``param.NODE.NAME``) columns of the batch; lists and mappings as JSON text, None as
an empty cell.  On resume the CSV is rewritten from the JSON lines first.
"""

from __future__ import annotations

import csv
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import IO, Any

from slipctl.core.errors import DomainError
from slipctl.experiments.engine.result import FINISHED, RunResult
from slipctl.experiments.engine.spec import RunSpec


class TableError(DomainError):
    """A result table cannot be read or is not a table of runs."""


class ResultTable:
    """``folder/NAME.jsonl`` and ``folder/NAME.csv``."""

    def __init__(self, folder: str | Path, name: str = "runs") -> None:
        self.folder = Path(folder)
        self.jsonl = self.folder / f"{name}.jsonl"
        self.csv = self.folder / f"{name}.csv"
        self._columns: list[str] = []
        self._csv_fh: IO[str] | None = None
        self._writer: Any = None

    def exists(self) -> bool:
        """The table holds at least one row."""
        return self.jsonl.is_file() and self.jsonl.stat().st_size > 0

    def rows(self) -> list[dict[str, Any]]:
        """The recorded rows; a damaged line (a run killed mid-write) is reported, skipped."""
        if not self.jsonl.is_file():
            return []
        out, bad = [], 0
        for line in self.jsonl.read_text().splitlines():
            if not line.strip():
                continue
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                bad += 1
                continue
            if isinstance(row, dict) and "key" in row and "status" in row:
                out.append(row)
            else:
                bad += 1
        if bad:
            print(f"{self.jsonl}: skipped {bad} unreadable line(s)", file=sys.stderr)
        return out

    def results(self) -> list[RunResult]:
        """The recorded results, last row per run key winning."""
        by_key: dict[str, RunResult] = {}
        for row in self.rows():
            try:
                by_key[str(row["key"])] = RunResult.from_row(row)
            except DomainError as exc:
                raise TableError(f"{self.jsonl}: row {row.get('label')!r}: {exc}") from exc
        return list(by_key.values())

    def start(self, specs: Sequence[RunSpec], *, resume: bool) -> dict[str, RunResult]:
        """Open the table for ``specs``; returns the finished results to reuse (resume).

        Without ``resume`` the table starts empty.  With it, rows of finished runs are
        kept and returned by key; rows of failed runs stay in the record but their runs
        are run again.
        """
        self.folder.mkdir(parents=True, exist_ok=True)
        previous = self.rows() if resume else []
        if not resume:
            self.jsonl.write_text("")
        columns: dict[str, None] = {}
        for row in previous:
            columns.update(dict.fromkeys(row))
        for spec in specs:
            columns.update(dict.fromkeys(RunResult.failed(spec, "error", "").to_row()))
        self._columns = list(columns)
        self._csv_fh = self.csv.open("w", newline="")
        self._writer = csv.DictWriter(self._csv_fh, fieldnames=self._columns,
                                      extrasaction="ignore")
        self._writer.writeheader()
        for row in previous:
            self._writer.writerow(_cells(row))
        self._csv_fh.flush()
        done: dict[str, RunResult] = {}
        for r in (RunResult.from_row(row) for row in previous):
            if r.status in FINISHED:
                done[r.spec.key] = r
        return done

    def add(self, result: RunResult) -> None:
        """Append one result to both files and flush them."""
        row = result.to_row()
        with self.jsonl.open("a") as fh:
            fh.write(json.dumps(row, sort_keys=False) + "\n")
        if self._writer is not None and self._csv_fh is not None:
            new = [k for k in row if k not in self._columns]
            if new:                   # a column no spec announced: rewrite with it
                self._columns += new
                self._rewrite_csv()
            else:
                self._writer.writerow(_cells(row))
                self._csv_fh.flush()

    def _rewrite_csv(self) -> None:
        assert self._csv_fh is not None
        self._csv_fh.close()
        self._csv_fh = self.csv.open("w", newline="")
        self._writer = csv.DictWriter(self._csv_fh, fieldnames=self._columns,
                                      extrasaction="ignore")
        self._writer.writeheader()
        for row in self.rows():
            self._writer.writerow(_cells(row))
        self._csv_fh.flush()

    def close(self) -> None:
        """Close the CSV file (the JSON lines are closed after every row)."""
        if self._csv_fh is not None:
            self._csv_fh.close()
            self._csv_fh = None


def _cells(row: dict[str, Any]) -> dict[str, Any]:
    return {k: ("" if v is None else json.dumps(v) if isinstance(v, list | dict) else v)
            for k, v in row.items()}
