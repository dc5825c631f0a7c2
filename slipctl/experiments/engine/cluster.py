"""The batch engine of every experiment command: runs on dask.distributed.

By default a LocalCluster of ``jobs`` single-threaded worker processes on this host;
with ``scheduler`` an existing cluster (``dask scheduler`` + ``dask worker``
processes, docs/sweeps.md).  Each run is one task, :func:`slipctl.experiments.engine.task.execute`:
its own process and ROS domain on the worker's host.  Results arrive as runs
finish: each goes to the result table (when given) and the progress display at
once, so a stopped or crashed sweep keeps every finished run.  A worker that dies
mid-run has its run rescheduled by the scheduler (up to its ``allowed-failures``);
past that the run is recorded as ``killed`` with the reason.  Ctrl-C sets a stop
flag the running tasks poll, closes the cluster and re-raises KeyboardInterrupt.
"""

from __future__ import annotations

import logging
import signal
import threading
import uuid
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from slipctl.core.errors import DomainError
from slipctl.experiments.engine.progress import Progress
from slipctl.experiments.engine.result import FINISHED, RunResult
from slipctl.experiments.engine.spec import RunSpec
from slipctl.experiments.engine.table import ResultTable


class EngineError(DomainError):
    """The engine cannot start: a bad scheduler address, no workers, bad options."""


@dataclass(frozen=True)
class EngineOptions:
    """How to run a batch.

    Attributes
    ----------
    jobs : worker processes of the LocalCluster (runs at a time); ignored with
        ``scheduler``, whose workers decide.
    scheduler : address of an existing dask scheduler (``tcp://HOST:PORT``); None: a
        LocalCluster on this host.
    verbose : pass the runs' stderr (node INFO lines, progress) through.
    run_timeout : wall time [s] after which one run is killed.
    return_bags : the workers send every bag back to this process, which writes it at
        the spec's path (workers on other hosts without a shared folder).
    worker_wait : how long to wait for the first worker of a scheduler [s].
    """

    jobs: int = 2
    scheduler: str | None = None
    verbose: bool = False
    run_timeout: float = 3600.0
    return_bags: bool = False
    worker_wait: float = 60.0

    def __post_init__(self) -> None:
        if self.jobs < 1:
            raise EngineError(f"jobs = {self.jobs!r} must be >= 1")
        if self.run_timeout <= 0:
            raise EngineError(f"run_timeout = {self.run_timeout!r} must be > 0")
        if self.scheduler is not None and "://" not in self.scheduler:
            raise EngineError(f"scheduler {self.scheduler!r} is not an address like "
                              "tcp://HOST:8786")


@contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored while the block starts processes (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


@contextmanager
def dask_client(options: EngineOptions) -> Iterator[Any]:
    """A distributed.Client on a LocalCluster or the given scheduler, closed afterwards."""
    from distributed import Client, LocalCluster

    if options.scheduler is None:
        with _sigint_ignored(), warnings.catch_warnings():
            # SIGINT ignored: the workers inherit it, Ctrl-C is the client's to handle;
            # the scheduler's HTTP server moving off a busy port 8787 is no news
            warnings.filterwarnings("ignore", message="Port .* is already in use")
            cluster = LocalCluster(n_workers=options.jobs, threads_per_worker=1,
                                   processes=True, dashboard_address=None,
                                   silence_logs=logging.ERROR)
        client = Client(cluster)
    else:
        cluster = None
        try:
            client = Client(options.scheduler, timeout=options.worker_wait)
        except (OSError, TimeoutError) as exc:
            raise EngineError(f"cannot reach the dask scheduler {options.scheduler}: "
                              f"{exc}") from exc
        try:
            client.wait_for_workers(1, timeout=options.worker_wait)
        except TimeoutError as exc:
            client.close()
            raise EngineError(f"the dask scheduler {options.scheduler} has no worker after "
                              f"{options.worker_wait:g} s") from exc
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_specs(specs: Sequence[RunSpec], *, options: EngineOptions | None = None,
              table: ResultTable | None = None, resume: bool = False,
              progress: Progress | None = None,
              on_result: Callable[[RunResult], None] | None = None) -> list[RunResult]:
    """Run ``specs``; their results in the order given.

    With ``table`` every result is appended as it arrives; with ``resume`` the runs
    whose spec already has a finished result there (status ok, stuck or time_limit)
    are not run again and their recorded results are returned.  Raises
    KeyboardInterrupt after a clean stop (the table keeps what finished).
    """
    opts = options or EngineOptions()
    keys = [s.key for s in specs]
    if len(set(keys)) != len(keys):
        dup = sorted({s.label for s in specs if keys.count(s.key) > 1})
        raise EngineError(f"the batch holds the same run twice: {', '.join(dup)}")
    done: dict[str, RunResult] = {}
    if table is not None:
        done = table.start(specs, resume=resume)
    results: list[RunResult | None] = [done.get(k) for k in keys]
    todo = [i for i, r in enumerate(results) if r is None]
    if progress is not None:
        progress.start(len(todo), skipped=len(specs) - len(todo))
    try:
        if todo:
            for i, result in _stream([specs[i] for i in todo], todo, opts):
                results[i] = result
                if table is not None:
                    table.add(result)
                if progress is not None:
                    progress.update(result)
                if on_result is not None:
                    on_result(result)
    finally:
        if progress is not None:
            progress.close()
        if table is not None:
            table.close()
    return [r for r in results if r is not None]


def _stream(specs: Sequence[RunSpec], index: Sequence[int], opts: EngineOptions
            ) -> Iterator[tuple[int, RunResult]]:
    """(index, result) pairs as the runs finish."""
    from distributed import Event, KilledWorker, as_completed

    from slipctl.experiments.engine.task import execute

    stop = f"slipctl-stop-{uuid.uuid4().hex}"
    with dask_client(opts) as client:
        futures = {}
        for i, spec in zip(index, specs, strict=True):
            placed = spec.placed(bag=str(Path(spec.bag).resolve())) if spec.bag else spec
            fut = client.submit(execute, placed.to_dict(), verbose=opts.verbose,
                                timeout=opts.run_timeout, stop=stop,
                                return_bag=opts.return_bags, pure=False,
                                key=f"run-{spec.label}-{uuid.uuid4().hex[:8]}")
            futures[fut] = (i, placed)
        try:
            for fut in as_completed(futures):
                i, spec = futures.pop(fut)
                try:
                    row, data = fut.result()
                    result = RunResult.from_row(row)
                    if data is not None and spec.bag:
                        Path(spec.bag).parent.mkdir(parents=True, exist_ok=True)
                        Path(spec.bag).write_bytes(data)
                except KilledWorker as exc:
                    result = RunResult.failed(spec, "killed", "the workers running it died "
                                              f"(the scheduler gave up: {exc})")
                except Exception as exc:   # a task's failure on its worker: that run's result
                    result = RunResult.failed(spec, "error", f"{type(exc).__name__}: {exc}")
                yield i, result
        except KeyboardInterrupt:
            Event(stop, client=client).set()
            client.cancel(list(futures))
            raise


def finished(results: Sequence[RunResult]) -> list[RunResult]:
    """The results of runs that ended by themselves (not failed or killed)."""
    return [r for r in results if r.status in FINISHED]
