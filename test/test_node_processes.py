"""The executables run as processes: ``ros2 run slipctl NODE`` starts, refuses bad
parameters with one clear line and exit 2, and stops cleanly on SIGINT."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from test.rosutil import wait_for_nodes

# processes: every node as its own process
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parent.parent
#: The ROS nodes an executable starts.
NODES = {"controller": ["slip_estimator", "inverse_kinematics", "velocity_compensator",
                        "wheel_command_mux", "soil_estimator"]}


@pytest.fixture(autouse=True)
def _own_domain(own_domain: int) -> int:
    """Every test here in a ROS domain of its own (conftest.own_domain)."""
    return own_domain


def ros2() -> list[str]:
    exe = shutil.which("ros2", path=str(Path(sys.executable).parent))
    return [exe] if exe else [sys.executable, "-m", "slipctl.cli.ros2"]


def start(*args: str) -> subprocess.Popen[str]:
    return subprocess.Popen([*ros2(), "run", "slipctl", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=os.environ.copy())


@pytest.mark.parametrize("exe", ["controller", "slip_estimator", "inverse_kinematics",
                                 "velocity_compensator", "wheel_command_mux", "path_follower",
                                 "sim_bridge", "soil_estimator"])
def test_starts_with_params_file_and_stops_on_sigint(exe: str) -> None:
    proc = start(exe, "--ros-args", "--params-file", str(ROOT / "config" / "controller.yaml"))
    nodes = NODES.get(exe, [exe])
    try:
        # up when its nodes are in the graph (a fixed sleep is too short on a busy machine)
        assert wait_for_nodes(nodes), proc.poll()
        assert proc.poll() is None, proc.communicate()[1]
        proc.send_signal(signal.SIGINT)
        err = stopped_within(proc, 20.0)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "Traceback" not in err


def stopped_within(proc: subprocess.Popen[str], seconds: float) -> str:
    """``proc``'s stderr once it exits within ``seconds`` [s]; else the test fails with
    the stacks of its threads (SIGUSR1: faulthandler, registered by slipctl.ros.entry)
    and its log's end.  (The sim bridge outlived a SIGINT once in a full serial run, in
    lockstep with no controller; not reproduced in 40 trials, 15 of them beside two
    busy loops.)"""
    try:
        return proc.communicate(timeout=seconds)[1]
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGUSR1)
        try:
            err = proc.communicate(timeout=3.0)[1]
        except subprocess.TimeoutExpired:
            proc.kill()
            err = proc.communicate()[1]
        pytest.fail(f"still running {seconds:g} s after SIGINT; its threads and log:\n"
                    f"{err[-6000:]}")


def test_bad_parameter_is_one_clear_line() -> None:
    proc = start("wheel_command_mux", "--ros-args", "-p", "method:=M7")
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 2
    assert "'method' = 'M7'" in err and "M1, M2, M3, SLIP_FF" in err
    assert "Traceback" not in err
