"""The engine's task: one run in its own process and ROS domain, on whatever host runs it.

:func:`execute` runs on a dask worker (or anywhere): it claims a free ROS domain of
the host (:mod:`slipctl.domains` flocks), starts ``python -m slipctl experiment run
--spec-json ... --json`` with that domain and waits for it, and returns the run's
table row (plain data: this is a process boundary).  A run that fails, is killed
or passes the wall-time limit still returns a row, with the status and the reason.
The run's process dies with the process that started it (Linux ``PR_SET_PDEATHSIG``,
set by the child itself: :func:`bind_to_parent`), so a killed worker leaves no
orphan run holding a domain; a stop flag (a ``distributed.Event``) polled every
second ends a run when its sweep is stopped.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from slipctl.domains import claim_domain
from slipctl.experiments.engine.result import RunResult
from slipctl.experiments.engine.spec import RunSpec

#: Set in the run's environment: the PID of the process that must outlive it.
PARENT_ENV = "SLIPCTL_PARENT_PID"
POLL = 1.0          # s between checks of the stop flag and the wall-time limit
TAIL = 1500         # characters of the run's stderr kept as the reason of a failure


def bind_to_parent() -> None:
    """In a run's process: die when the process named by ``SLIPCTL_PARENT_PID`` dies.

    Does nothing when the variable is unset or not on Linux.  Exits at once when the
    parent is already gone (it died before the binding took effect).
    """
    want = os.environ.get(PARENT_ENV)
    if not want or not sys.platform.startswith("linux"):
        return
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)
    pr_set_pdeathsig = 1
    libc.prctl(pr_set_pdeathsig, signal.SIGKILL)
    if str(os.getppid()) != want:
        os._exit(137)


def _stop_flag(name: str | None) -> Callable[[], bool]:
    """``is_set`` of the named distributed.Event, or never when not on a worker."""
    if not name:
        return lambda: False
    try:
        from distributed import Event, get_worker

        get_worker()
    except (ImportError, ValueError):
        return lambda: False
    event = Event(name)

    def is_set() -> bool:
        try:
            return bool(event.is_set())
        except (OSError, TimeoutError):
            return False
    return is_set


def _reason(code: int, stderr: str) -> str:
    if code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        head = f"run process killed by {name}"
    else:
        head = f"run process exited with code {code}"
    tail = stderr.strip()[-TAIL:]
    return f"{head}: {tail}" if tail else head


def execute(spec_data: dict[str, Any], *, verbose: bool = False, timeout: float = 3600.0,
            stop: str | None = None, return_bag: bool = False
            ) -> tuple[dict[str, Any], bytes | None]:
    """Run one spec (the plain mapping of :meth:`RunSpec.to_dict`) to its row.

    Parameters
    ----------
    verbose : let the run's stderr (its nodes' INFO lines, progress) through to this
        process's stderr; otherwise it is kept, and its end is the reason of a failure.
    timeout : wall time [s] after which the run is killed (status ``timeout``).
    stop : name of the distributed.Event that stops the run (status ``interrupted``).
    return_bag : write the bag to a temporary file on this host and return its bytes
        (workers on other hosts without a shared folder); the row keeps the bag path
        the spec asked for.

    Returns ``(row, bag bytes or None)``.
    """
    spec = RunSpec.from_dict(spec_data)
    host = socket.gethostname()
    is_stopped = _stop_flag(stop)
    tmp = tempfile.TemporaryDirectory(prefix="slipctl-bag-") if return_bag else None
    try:
        with claim_domain() as claim:
            run = spec.placed(domain_id=claim.domain,
                              bag=str(Path(tmp.name) / "run.mcap") if tmp else None)
            env = {**os.environ, "ROS_DOMAIN_ID": str(claim.domain),
                   "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", PARENT_ENV: str(os.getpid())}
            cmd = [sys.executable, "-P", "-m", "slipctl", "experiment", "run", "--json",
                   "--spec-json", json.dumps(run.to_dict())]
            cmd.append("--verbose" if verbose else "--quiet")
            # -P: the folder the worker runs in must not shadow the installed slipctl
            t0 = time.monotonic()
            status, out, err, code = _wait(cmd, env, verbose, timeout, is_stopped)
            wall = time.monotonic() - t0
        if status is not None:
            why = (f"stopped with the sweep after {wall:.0f} s" if status == "interrupted"
                   else f"no result after {timeout:g} s of wall time: killed")
            return RunResult.failed(spec, status, why, wall_time=wall,
                                    host=host).to_row(), None
        try:
            row = json.loads(out)
            result = RunResult.from_row(row)
        except (json.JSONDecodeError, KeyError, TypeError, ValueError):
            status = "killed" if code < 0 else "error"
            return RunResult.failed(spec, status, _reason(code, err), wall_time=wall,
                                    host=host).to_row(), None
        data = None
        if tmp is not None and result.bag and Path(result.bag).is_file():
            data = Path(result.bag).read_bytes()
        row = result.to_row()
        row["bag"] = spec.bag
        row["host"] = host
        return row, data
    finally:
        if tmp is not None:
            tmp.cleanup()


def _wait(cmd: list[str], env: dict[str, str], verbose: bool, timeout: float,
          is_stopped: Callable[[], bool]) -> tuple[str | None, str, str, int]:
    """Start and wait for the run; ``(None | 'timeout' | 'interrupted', out, err, code)``."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE,
                            stderr=None if verbose else subprocess.PIPE, text=True, env=env,
                            start_new_session=True)   # the terminal's Ctrl-C is the engine's
    deadline = time.monotonic() + timeout
    outs: list[str] = []
    errs: list[str] = []
    try:
        while True:
            try:
                out, err = proc.communicate(timeout=POLL)
                outs.append(out or "")
                errs.append(err or "")
                return None, "".join(outs), "".join(errs), int(proc.returncode)
            except subprocess.TimeoutExpired:
                pass
            for why, hit in (("interrupted", is_stopped()),
                             ("timeout", time.monotonic() > deadline)):
                if hit:
                    proc.kill()
                    proc.communicate()
                    return why, "", "", int(proc.returncode)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
