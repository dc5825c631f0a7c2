"""The README's way of running the stack: `ros2 run slipctl controller` and
`ros2 run slipctl path_follower` as their own processes, driving the sim bridge
(in this process, lockstep) through DDS only."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from rclpy.parameter import Parameter

from sim_bridge.node import SimBridgeNode
from slipctl.ros.entry import make_executor
from test.rosutil import ros_context

# processes: the controller graph as processes driving the sim
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parent.parent


def _ros2() -> list[str]:
    exe = shutil.which("ros2", path=str(Path(sys.executable).parent))
    return [exe] if exe else [sys.executable, "-m", "slipctl.cli.ros2"]


@pytest.fixture
def graph(own_domain: int, tmp_path: Path) -> Iterator[list[Path]]:
    """The controller and the path follower as processes; the value is their stderr
    logs (files, not pipes: a pipe nobody reads blocks a process that logs 64 KB)."""
    # (a node-specific entry of a params file beats a plain -p, as in ROS 2 generally,
    # so the follower's speed is set without the params file)
    params = ["--params-file", str(ROOT / "config" / "controller.yaml")]
    logs, procs = [], []
    for exe, extra in (("controller", params), ("path_follower", ["-p", "speed:=0.2"])):
        log = tmp_path / f"{exe}.stderr"
        logs.append(log)
        with log.open("w") as err:
            procs.append(subprocess.Popen(
                [*_ros2(), "run", "slipctl", exe, "--ros-args", *extra,
                 "-p", "use_sim_time:=true"],
                stdout=subprocess.DEVNULL, stderr=err, text=True, env=os.environ.copy()))
    time.sleep(3.0)
    try:
        for p, log in zip(procs, logs, strict=True):
            assert p.poll() is None, log.read_text()
        yield logs
    finally:
        for p in procs:
            p.send_signal(signal.SIGINT)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def _report(logs: list[Path], **facts: object) -> str:
    """What a failure shows: the run's figures and the tail of each process's log."""
    lines = [f"{k}: {v}" for k, v in facts.items()]
    for log in logs:
        text = log.read_text() if log.exists() else ""
        lines += [f"--- {log.name} ({len(text)} chars), last 40 lines:",
                  *text.splitlines()[-40:]]
    return "\n".join(lines)


#: Periods (10 ms of sim time each) the controller process may take to drive: its mux
#: answers zeros while its other nodes are still being built, which took over 4 s of
#: sim time on a loaded 2-core machine (the rover still at rest at period 400).
START_PERIODS = 3000
#: Periods driven after the rover first moved; the last LATE of them are judged.
DRIVEN, LATE = 600, 400


def test_controller_processes_drive_the_sim(graph: list[Path]) -> None:
    with ros_context() as ctx:
        bridge = SimBridgeNode(context=ctx, parameter_overrides=[
            Parameter("terrain", value="flat"), Parameter("lockstep_timeout", value=2.0)])
        ex = make_executor("events", context=ctx)
        ex.add_node(bridge)
        speeds: list[float] = []
        moving = None                       # the period the rover first moved
        while (len(speeds) < START_PERIODS if moving is None
               else len(speeds) < moving + DRIVEN):
            st = bridge.step_period(ex)
            speeds.append(float(st.linear_velocity_body[0]))
            if moving is None and speeds[-1] > 0.02:
                moving = len(speeds) - 1
        x = float(bridge.last_state.position[0]) if bridge.last_state else 0.0
        counters = bridge.counters
        ex.shutdown()
        bridge.destroy_node()
    late = speeds[-LATE:]
    why = _report(graph, counters=counters, moving_from_period=moving, x=x,
                  late_speed=sum(late) / len(late),
                  speeds_every_50=[round(v, 3) for v in speeds[::50]])
    assert moving is not None, why
    # M3 (the params file's method) holds v_d = 0.2 m/s once up to speed: the last 4 s,
    # 2 s after the rover first moved
    assert sum(late) / len(late) == pytest.approx(0.2, rel=0.05), why
    # those 4 s alone at 0.2 m/s -5 % cover 0.76 m (from rest at x = 0)
    assert x > 0.76, why
    # every period but the first few (discovery) was answered by the controller process
    assert counters["lockstep_timeouts"] <= 3, why
    assert counters["wheel_commands"] >= len(speeds) - 10, why
