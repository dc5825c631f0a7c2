"""The sweep engine on real clusters, with short closed-loop runs on flat ground.

A sweep from the command line on a LocalCluster, in a clone of the repository (the
checkout stays clean, the table resumes); the same sweep against ``dask scheduler``
and ``dask worker`` processes started here on localhost; a worker killed mid-sweep.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

# sweep cluster: closed-loop runs on dask clusters
pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[1]
#: Two runs of 0.5 m on flat ground (2.7 s simulated each), metrics over x = 0.2-0.45 m.
QUICK = ["--terrain", "flat,flat?grade_deg=2", "--method", "M1", "--x-end", "0.5",
         "--x-from", "0.2", "--x-to", "0.45"]


def slipctl(*args: str, cwd: Path, timeout: float = 240.0) -> subprocess.CompletedProcess[str]:
    # -P: run the installed slipctl, not a clone's copy in the working folder
    return subprocess.run([sys.executable, "-P", "-m", "slipctl", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout, check=False)


def rows(table: Path) -> list[dict[str, object]]:
    return [json.loads(line) for line in table.read_text().splitlines() if line.strip()]


def test_local_cluster_sweep_leaves_the_checkout_clean(tmp_path: Path) -> None:
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", "--local", str(REPO), str(clone)], check=True,
                   timeout=60)
    out = slipctl("experiment", "sweep", *QUICK, "--jobs", "2", cwd=clone)
    assert out.returncode == 0, out.stderr
    assert "[INFO]" not in out.stderr     # the nodes' INFO lines only with --verbose
    table = clone / "out" / "sweeps" / "flags" / "runs.jsonl"
    got = rows(table)
    assert sorted(r["terrain"] for r in got) == ["flat", "flat?grade_deg=2"]
    assert all(r["status"] == "ok" and Path(str(r["bag"])).is_file() for r in got)
    # a 2 deg grade makes the wheels slip more than flat ground does
    slip = {r["terrain"]: r["true_slip_mean"] for r in got}
    csv_lines = (table.parent / "runs.csv").read_text().splitlines()
    assert len(csv_lines) == 3 and "terrain.grade_deg" in csv_lines[0]
    # the same command again refuses to overwrite; with --resume it has nothing to run
    again = slipctl("experiment", "sweep", *QUICK, cwd=clone)
    assert again.returncode == 2 and "--resume" in again.stderr
    resumed = slipctl("experiment", "sweep", *QUICK, "--resume", cwd=clone)
    assert resumed.returncode == 0, resumed.stderr
    assert "0 runs (2 already done)" in resumed.stderr
    assert rows(table) == got
    # the quick commands that run no closed loop write under out/ too
    fig2 = slipctl("experiment", "fig2", cwd=clone)
    assert fig2.returncode == 0, fig2.stderr
    assert "written: out/fig2/fig2.md, out/fig2/fig2.png" in fig2.stdout
    # the paper's power statement holds for all six wheels of its Table 1 (the TE band
    # does not: docs/results.md)
    report = (clone / "out" / "fig2" / "fig2.md").read_text()
    assert "steeper slope past s = 0.4 for 6 of 6" in report
    assert (clone / "out" / "fig2" / "fig2.png").stat().st_size > 10000
    severity = slipctl("experiment", "severity", "--report-only", cwd=clone)
    assert severity.returncode == 0, severity.stderr
    # --report-only in a fresh clone: the study's report of no runs (nothing simulated),
    # written to its default folder
    report = (clone / "out" / "severity" / "severity.md").read_text()
    assert " 0 in the table, 0 s simulated" in report
    assert (clone / "out" / "severity" / "severity.png").is_file()
    status = subprocess.run(["git", "status", "--porcelain"], cwd=clone, capture_output=True,
                            text=True, check=True).stdout
    assert status == "", status
    assert slip["flat"] is not None and slip["flat?grade_deg=2"] is not None
    assert float(slip["flat?grade_deg=2"]) > float(slip["flat"])    # type: ignore[arg-type]


def _children(pid: int) -> list[tuple[int, str]]:
    """(pid, command line) of the processes whose parent is ``pid``."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            cmd = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except (OSError, IndexError, ValueError):
            continue
        if ppid == pid:
            out.append((int(d.name), cmd))
    return out


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, list[
        subprocess.Popen[bytes]]]]:
    """``dask scheduler`` and two single-threaded ``dask worker`` processes on localhost."""
    folder = tmp_path_factory.mktemp("dask")
    dask = shutil.which("dask", path=str(Path(sys.executable).parent)) or "dask"
    sched_file = folder / "scheduler.json"
    log = (folder / "dask.log").open("w")
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(sched_file)],
                              stdout=log, stderr=log)]
    try:
        deadline = time.monotonic() + 60
        while not sched_file.is_file() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(sched_file.read_text())["address"]
        workers = [subprocess.Popen([dask, "worker", address, "--nthreads", "1", "--no-nanny",
                                     "--no-dashboard", "--host", "127.0.0.1"],
                                    stdout=log, stderr=log) for _ in range(2)]
        procs += workers
        from distributed import Client

        with Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=60)
        yield address, workers
    finally:
        for p in reversed(procs):
            p.send_signal(signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
        log.close()


def test_sweep_on_a_dask_scheduler(cluster: tuple[str, list[subprocess.Popen[bytes]]],
                                   tmp_path: Path) -> None:
    address, _ = cluster
    out = slipctl("experiment", "sweep", *QUICK, "--scheduler", address, "--out",
                  str(tmp_path), "--return-bags", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    got = rows(tmp_path / "runs.jsonl")
    assert len(got) == 2 and all(r["status"] == "ok" for r in got)
    assert all(r["host"] and r["time"] for r in got)
    # --return-bags: the workers sent the bags back; they are where the client asked
    bags = sorted((tmp_path / "bags").glob("*.mcap"))
    assert [str(b) for b in bags] == sorted(str(r["bag"]) for r in got)
    assert all(b.stat().st_size > 10000 for b in bags)


def test_a_worker_killed_mid_sweep(cluster: tuple[str, list[subprocess.Popen[bytes]]],
                                   tmp_path: Path) -> None:
    address, workers = cluster
    terrains = "flat,flat?grade_deg=1,flat?grade_deg=2"
    sweep = subprocess.Popen(
        [sys.executable, "-P", "-m", "slipctl", "experiment", "sweep", "--terrain", terrains,
         "--method", "M1", "--x-end", "0.8", "--no-bags", "--scheduler", address, "--out",
         str(tmp_path)], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True)
    table = tmp_path / "runs.jsonl"
    victim = run_pid = None
    before: list[dict[str, object]] = []
    deadline = time.monotonic() + 180
    while victim is None and time.monotonic() < deadline and sweep.poll() is None:
        time.sleep(0.2)
        before = rows(table) if table.is_file() else []
        if not before:
            continue
        for w in workers:                   # a worker with a run in progress
            runs = [pid for pid, cmd in _children(w.pid) if "experiment run" in cmd]
            if runs and w.poll() is None:
                victim, run_pid = w, runs[0]
                break
    assert victim is not None and run_pid is not None, "no run in progress after the first"
    os.kill(victim.pid, signal.SIGKILL)
    victim.wait(timeout=10)
    _, stderr = sweep.communicate(timeout=240)
    assert sweep.returncode == 0, stderr
    after = rows(table)
    # nothing finished is lost, and the killed worker's run was done again elsewhere
    assert all(r in after for r in before)
    assert len(after) == 3 and all(r["status"] == "ok" for r in after), after
    # the killed worker's run process died with it (no orphan holding a ROS domain)
    time.sleep(1.0)
    assert not Path(f"/proc/{run_pid}").exists() or \
        "zombie" in Path(f"/proc/{run_pid}/status").read_text().lower()


def test_ctrl_c_keeps_what_finished_and_resume_completes(tmp_path: Path) -> None:
    # a terminal's Ctrl-C: SIGINT to the sweep's whole process group
    args = ["experiment", "sweep", "--terrain", "flat,flat?grade_deg=1,flat?grade_deg=2",
            "--method", "M1", "--x-end", "0.6173", "--no-bags", "--jobs", "1", "--out",
            str(tmp_path)]
    with _sigint_not_ignored():
        sweep = subprocess.Popen([sys.executable, "-P", "-m", "slipctl", *args],
                                 cwd=tmp_path, stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True, start_new_session=True)
    table = tmp_path / "runs.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and sweep.poll() is None:
        if table.is_file() and rows(table):
            break
        time.sleep(0.1)
    kept = rows(table)
    assert len(kept) == 1, "the first run did not finish alone"
    os.killpg(sweep.pid, signal.SIGINT)
    _, stderr = sweep.communicate(timeout=60)
    assert sweep.returncode == 130, stderr
    assert "Traceback" not in stderr and "--resume" in stderr
    assert rows(table)[:1] == kept
    # no run process survives the stop (they run in sessions of their own)
    time.sleep(1.0)
    left = [d for d in Path("/proc").iterdir() if d.name.isdigit()
            and b"0.6173" in _cmdline(d) and b"experiment" in _cmdline(d)]
    assert not left
    done = slipctl(*args, "--resume", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert len(rows(table)) == 3 and rows(table)[0] == kept[0]


@contextmanager
def _sigint_not_ignored() -> Iterator[None]:
    """SIGINT caught (not ignored) here while a child starts, so that the child starts
    with it at its default, as a terminal's shell starts a command, and Python turns it
    into KeyboardInterrupt: a test run started in the background of a non-interactive
    shell inherits an ignored SIGINT and would hand it on, and the test's Ctrl-C would
    never arrive. (A caught signal is reset to the default by exec; an ignored one is
    inherited.)"""
    before = signal.getsignal(signal.SIGINT)
    if before is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        if before is signal.SIG_IGN:
            signal.signal(signal.SIGINT, before)


def _cmdline(d: Path) -> bytes:
    try:
        return (d / "cmdline").read_bytes()
    except OSError:
        return b""
