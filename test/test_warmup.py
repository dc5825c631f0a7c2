"""The kernel warm-up covers every argument-type combination the running controller
uses, so no node compiles anything at its first message (a multi-second stall on a
fresh install)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

# process: the controller nodes for 3 s in a fresh process
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]

# In a fresh process (the test session's own process has compiled whatever earlier
# tests called): warm up, list every compiled signature of the project's kernels,
# run the four controller nodes against the stand-in driver for 3 s, list again.
SCRIPT = """
import json, sys
from numba.core.registry import CPUDispatcher
from slipctl.ros.warmup import warm_up

def signatures():
    out = {}
    for name, mod in list(sys.modules.items()):
        if mod is None or not name.startswith(("slipctl", "sim_bridge")):
            continue
        for obj in list(vars(mod).values()):
            if isinstance(obj, CPUDispatcher):
                # keyed by where the kernel is defined: a module imported later that
                # imports the same kernel shares its compiled signatures
                f = obj.py_func
                out[f.__module__ + "." + f.__qualname__] = sorted(
                    str(s) for s in obj.signatures)
    return out

took = warm_up()
before = signatures()
import rclpy
from rclpy.context import Context
from test.faults.rig import controller
ctx = Context()
rclpy.init(context=ctx)
with controller(ctx, imu=True) as rig:
    rig.spin(3.0)
    commands = len(rig.rover.commands)
rclpy.shutdown(context=ctx)
after = signatures()
new = {k: [s for s in v if s not in before.get(k, [])] for k, v in after.items()}
print(json.dumps({"new": {k: v for k, v in new.items() if v}, "commands": commands,
                  "kernels": sorted(k for k, v in before.items() if v), "took": took}))
"""


def test_no_kernel_compiles_after_the_warm_up() -> None:
    out = subprocess.run([sys.executable, "-c", SCRIPT], cwd=ROOT, env=dict(os.environ),
                         capture_output=True, text=True, timeout=240, check=True).stdout
    got = json.loads(out.strip().splitlines()[-1])
    assert got["commands"] > 20                 # the loop ran (20 Hz odometry for 3 s)
    # the warm-up compiled (or loaded) the general Eq. 14-18 kernels the IK and the
    # estimator call: the command (Eq. 18) and the measured contact velocities (Eq. 17)
    chain = "slipctl.core.kinematics._chain_kernels."
    assert {chain + "command", chain + "measured"} <= set(got["kernels"]), got["kernels"]
    assert got["new"] == {}, got["new"]
