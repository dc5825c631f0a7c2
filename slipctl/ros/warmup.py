"""The controller's compiled kernels made ready before the first message arrives.

numba compiles a kernel at its first call for each set of argument types (or loads
it from its on-disk cache, ``__pycache__``).  On a fresh install that first call
takes seconds, and without a warm-up it would fall on the first /odom message of a
real rover: the wheel commands would stall behind a compiler.  :func:`warm_up` runs
the nodes' own paths once, with the argument types they use at run time (odometry
read off serialized bytes, so a read-only attitude matrix, joint values as tuples),
at node construction, once per process.
"""

from __future__ import annotations

import functools
import itertools
import sys
import time

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.serialization import serialize_message

from slipctl.core.control.slip_estimation import ChainSlipEstimator, SlipEstimatorParams
from slipctl.core.inputs.plausibility import InputLimits
from slipctl.core.kinematics.general import ChainKinematics
from slipctl.core.rover.rover_file import default_rover
from slipctl.ros.convert import odom_sample


@functools.cache
def warm_up() -> float:
    """Run the slip estimator's and inverse kinematics' maths once; the seconds it
    took [s] (the first call of a process only: later calls return the same figure)."""
    t0 = time.monotonic()
    rover = default_rover()
    kin = ChainKinematics(rover.joint_table())
    n, w, k = kin.table.n_joints, kin.table.n_wheels, len(kin.steered)
    msg = Odometry()
    msg.pose.pose.orientation.w = 1.0
    msg.twist.twist.linear.x = 0.1
    for raw in (serialize_message(msg), msg):        # raw subscriptions, message objects
        odom = odom_sample(raw, InputLimits())
        q, q_dot = np.zeros(n), np.zeros(n)
        for rates, beta in itertools.product((None, q_dot), (None, np.zeros(w))):
            kin.command(odom.R, q, 0.1, 0.0, w_body=odom.w_body, q_dot=rates, beta=beta,
                        delta_fallback=np.zeros(k), steering_limit=np.full(k, 0.5))
        est = ChainSlipEstimator(kin, SlipEstimatorParams(r_s=rover.wheel.r_s))
        # the initialising and a filter step [s], with and without joint rates
        for dt, rates in itertools.product((0.0, 0.01), (q_dot, None)):
            est.update(R=odom.R, v_body=odom.v_body, omega_body=odom.w_body, q=q,
                       omega_wheels=(1.0,) * w, dt=dt, q_dot=rates)
    return time.monotonic() - t0


#: A warm-up longer than this [s] is logged: the kernels were compiled, not loaded.
SLOW_WARM_UP = 0.5


def ready_kernels(node: Node) -> None:
    """:func:`warm_up` from a node's constructor; says so in the node's log when it
    compiled (a first start after an install or a change of the maths)."""
    first = warm_up.cache_info().currsize == 0
    took = warm_up()
    if first and took > SLOW_WARM_UP:
        node.get_logger().info(f"compiled the kinematics kernels in {took:.1f} s (numba; "
                               "cached for the next start)")


def main() -> int:
    """``python -m slipctl.ros.warmup``: compile the kernels now (or load them from
    numba's cache) and say how long it took; run by scripts/env.sh after an install,
    so that the first ``ros2 run slipctl controller`` only loads them."""
    took = warm_up()
    print(f"slipctl: kinematics kernels ready in {took:.1f} s (numba cache warm)",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
