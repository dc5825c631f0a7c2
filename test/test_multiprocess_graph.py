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
def graph(own_domain: int) -> Iterator[None]:
    # (a node-specific entry of a params file beats a plain -p, as in ROS 2 generally,
    # so the follower's speed is set without the params file)
    params = ["--params-file", str(ROOT / "config" / "controller.yaml")]
    procs = [subprocess.Popen(
        [*_ros2(), "run", "slipctl", exe, "--ros-args", *extra, "-p", "use_sim_time:=true"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=os.environ.copy())
        for exe, extra in (("controller", params), ("path_follower", ["-p", "speed:=0.2"]))]
    time.sleep(3.0)
    try:
        for p in procs:
            assert p.poll() is None, p.communicate()[1]
        yield
    finally:
        for p in procs:
            p.send_signal(signal.SIGINT)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def test_controller_processes_drive_the_sim(graph: None) -> None:
    with ros_context() as ctx:
        bridge = SimBridgeNode(context=ctx, parameter_overrides=[
            Parameter("terrain", value="flat"), Parameter("lockstep_timeout", value=2.0)])
        ex = make_executor("events", context=ctx)
        ex.add_node(bridge)
        speeds = []
        for _ in range(800):                      # 8 s of sim time
            st = bridge.step_period(ex)
            speeds.append(float(st.linear_velocity_body[0]))
        x = float(bridge.last_state.position[0]) if bridge.last_state else 0.0
        counters = bridge.counters
        ex.shutdown()
        bridge.destroy_node()
    # M3 (the params file's method) holds v_d = 0.2 m/s once up to speed
    late = speeds[400:]
    assert sum(late) / len(late) == pytest.approx(0.2, rel=0.05)
    # the late 4 s alone at 0.2 m/s -5 % cover 0.76 m (the start may wait: the
    # controller's mux commands zeros while its other nodes are still being built)
    assert x > 0.76
    # every period but the first few (discovery) was answered by the controller process
    assert counters["lockstep_timeouts"] <= 3
    assert counters["wheel_commands"] >= 790
