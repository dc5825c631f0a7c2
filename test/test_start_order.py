"""The controller's bring-up order (issue 28, item 7): the mux first, commanding (zero
wheel speeds: no fresh targets yet) before the other nodes' modules, and numba, are
imported; the others join once built; a stop while they load still exits 0.

The controller runs as a process whose ``later_nodes`` (the other nodes' imports)
first announces itself and then waits for a line on its stdin: the test decides
when the rest of the controller may start, so the order is checked, not timed.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from collections.abc import Iterator

import numpy as np
import pytest
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from slipctl.core.kinematics import _chain_kernels as kernels
from slipctl.core.kinematics.general import ChainKinematics
from slipctl.core.rover.locate import rover_file_path
from slipctl.core.rover.rover_file import load_rover_file
from slipctl.ros import topics
from test.rosutil import Collector, make_executor, ros_context, spin_until

#: The controller with a gate before its later nodes: prints whether numba was
#: imported when they were asked for, then waits for a line on stdin.
GATED = """
import sys
import slipctl.nodes.controller as controller
later = controller.later_nodes
def gated():
    print("later nodes asked; numba imported:", "numba" in sys.modules, flush=True)
    sys.stdin.readline()
    return later()
controller.later_nodes = gated
sys.argv = ["controller"]
sys.exit(controller.main())
"""
LATER = ("slip_estimator", "inverse_kinematics", "velocity_compensator", "soil_estimator")


@pytest.fixture
def gated(own_domain: int) -> Iterator[subprocess.Popen[str]]:
    """The gated controller, in the test's own domain; killed if still running."""
    proc = subprocess.Popen([sys.executable, "-c", GATED], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=os.environ.copy())
    yield proc
    if proc.poll() is None:
        proc.kill()
        proc.wait()


@pytest.mark.slow             # a controller process
def test_the_mux_commands_zero_before_the_other_nodes_exist(gated: subprocess.Popen[str]
                                                             ) -> None:
    assert gated.stdout is not None and gated.stdin is not None
    with ros_context() as ctx:
        probe = Node("start_order_probe", context=ctx)
        wheels = Collector(probe, Float64MultiArray, topics.WHEEL_COMMANDS)
        ex = make_executor(ctx, probe)
        try:
            # the mux is built before the later nodes are asked for, without numba
            assert gated.stdout.readline().strip() == \
                "later nodes asked; numba imported: False"
            # ... and it commands while they do not exist (the gate holds them)
            assert spin_until(ex, lambda: len(wheels.msgs) >= 3, timeout=60.0)
            names = set(probe.get_node_names())
            assert "wheel_command_mux" in names and not names & set(LATER), names
            # no targets: a stop, zero for each of El-Dorado II's four wheels
            assert all(len(m.data) == 4 and np.allclose(m.data, 0.0, atol=0.0)
                       for m in wheels.msgs)
            gated.stdin.write("go\n")
            gated.stdin.flush()
            assert spin_until(ex, lambda: set(LATER) <= set(probe.get_node_names()),
                              timeout=120.0, step=0.1)
            n = len(wheels.msgs)
            assert spin_until(ex, lambda: len(wheels.msgs) > n + 3, timeout=30.0)  # still
        finally:
            ex.shutdown()
            probe.destroy_node()
    gated.send_signal(signal.SIGINT)
    _, err = gated.communicate(timeout=60)
    assert gated.returncode == 0, err
    assert "Traceback" not in err


@pytest.mark.slow             # a controller process
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_stop_while_the_later_nodes_load_exits_0(gated: subprocess.Popen[str],
                                                   sig: signal.Signals) -> None:
    assert gated.stdout is not None and gated.stdin is not None
    assert gated.stdout.readline().startswith("later nodes asked")
    gated.send_signal(sig)          # the mux spins; the rest waits at the gate
    # the gate opens: the loader imports, sees the stop and builds none
    _, err = gated.communicate(input="go\n", timeout=60)
    assert gated.returncode == 0, err
    assert "Traceback" not in err


@pytest.mark.slow             # a controller process
@pytest.mark.parametrize(("param", "says"), [
    ("wheel_command_mux:method:=M7", "'method' = 'M7'"),              # the first node
    ("slip_estimator:sync_tolerance:=-1.0", "'sync_tolerance' refused"),  # a later one
])
def test_a_refused_parameter_of_either_stage_is_one_line_and_exit_2(own_domain: int,
                                                                   param: str,
                                                                   says: str) -> None:
    code = ("import sys; from slipctl.start import controller; "
            f"sys.argv = ['controller', '--ros-args', '-p', {param!r}]; "
            "sys.exit(controller())")
    got = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=False, env=os.environ.copy())
    errors = [line for line in got.stderr.splitlines() if line.startswith("error:")]
    assert got.returncode == 2, got.stderr
    assert len(errors) == 1 and says in errors[0], got.stderr
    assert "Traceback" not in got.stderr


@pytest.mark.parametrize("rover", ["eldorado2", "rocker_bogie6", "skid4"])
def test_the_numpy_zero_configuration_is_the_kernels(rover: str) -> None:
    # ChainKinematics builds its zero configuration without the kernels (no numba at
    # the mux's start); the compiled forward kinematics at q = 0, R = I must agree
    table = load_rover_file(rover_file_path(rover)).joint_table()
    kin = ChainKinematics(table)            # its arrays as built, before any kernel call
    n = table.n_joints
    jp, lp, jr, lr = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 3, 3))
    kernels.forward(np.ascontiguousarray(table.parent, dtype=np.int64),
                    np.ascontiguousarray(table.origin, dtype=float),
                    np.ascontiguousarray(table.axis, dtype=float),
                    np.ascontiguousarray(table.kind, dtype=np.int64), np.eye(3), np.zeros(n),
                    jp, jr, lp, lr)
    # the same products in another order: equal to rounding (1e-12 m, 1e-12)
    for mine, theirs in ((kin._joint_pos, jp), (kin._joint_rot, jr), (kin._link_pos, lp),
                         (kin._link_rot, lr)):
        assert np.allclose(mine, theirs, rtol=0.0, atol=1e-12)


def test_the_mux_and_a_chain_kinematics_are_built_without_numba() -> None:
    code = ("import sys, rclpy\n"
            "from slipctl.nodes.wheel_command_mux import WheelCommandMuxNode\n"
            "from slipctl.core.kinematics.general import ChainKinematics\n"
            "from slipctl.core.rover.rover_file import default_rover\n"
            "ChainKinematics(default_rover().joint_table())\n"
            "rclpy.init(); node = WheelCommandMuxNode(); node.destroy_node(); rclpy.shutdown()\n"
            "print('numba' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True)
    assert out.stdout.strip().splitlines()[-1] == "False", out.stderr
