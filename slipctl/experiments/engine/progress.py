"""Progress of a batch: a tqdm bar with ETA on a terminal, plain lines otherwise."""

from __future__ import annotations

import sys
import time
from typing import IO, Any

from slipctl.experiments.engine.result import RunResult


def _line(r: RunResult) -> str:
    m = r.metrics
    if r.status in ("ok", "stuck", "time_limit") and m.time is not None:
        what = (f"time {m.time:.2f} s, work {m.effective_work or float('nan'):.1f} J, "
                f"{r.sim_time:.1f} s simulated in {r.wall_time:.1f} s")
    else:
        what = (r.error or "").splitlines()[0][:160] if r.error else ""
    return f"{r.spec.label}: {r.status}" + (f" ({what})" if what else "")


class Progress:
    """Counts finished runs; a bar on a terminal, one line per run elsewhere.

    Parameters
    ----------
    title : what the batch is (bar description, first plain line).
    stream : where to write (default stderr).
    bar : True / False to force the bar on or off; None: a bar when ``stream`` is a
        terminal.
    """

    def __init__(self, title: str, stream: IO[str] | None = None,
                 bar: bool | None = None) -> None:
        self.title = title
        self.stream = stream or sys.stderr
        self.bar_on = self.stream.isatty() if bar is None else bar
        self._bar: Any = None
        self.total = 0
        self.count = 0
        self.failed = 0
        self._t0 = time.monotonic()

    def start(self, total: int, skipped: int = 0) -> None:
        """``total`` runs to go; ``skipped`` already have results (resume)."""
        self.total, self._t0 = total, time.monotonic()
        note = f" ({skipped} already done)" if skipped else ""
        if self.bar_on:
            from tqdm import tqdm

            self._bar = tqdm(total=total, desc=self.title, unit="run", file=self.stream,
                             dynamic_ncols=True, smoothing=0.1)
            if note:
                self._bar.write(f"{self.title}: {total} runs to go{note}")
        else:
            self.write(f"{self.title}: {total} runs{note}")

    def write(self, line: str) -> None:
        """A line that does not break the bar."""
        if self._bar is not None:
            self._bar.write(line, file=self.stream)
        else:
            print(line, file=self.stream, flush=True)

    def update(self, result: RunResult) -> None:
        """One more run finished."""
        self.count += 1
        self.failed += result.status != "ok"
        if self._bar is not None:
            self._bar.update(1)
            self._bar.set_postfix(ok=self.count - self.failed, other=self.failed)
            if result.status != "ok":
                self._bar.write(_line(result), file=self.stream)
            return
        elapsed = time.monotonic() - self._t0
        left = self.total - self.count
        eta = elapsed / self.count * left if self.count else float("nan")
        self.write(f"[{self.count}/{self.total}] {_line(result)}; elapsed {_clock(elapsed)}"
                   + (f", ETA {_clock(eta)}" if left else ""))

    def close(self) -> None:
        """End the bar."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None


def _clock(seconds: float) -> str:
    s = round(seconds)
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else \
        f"{s // 60}:{s % 60:02d}"
