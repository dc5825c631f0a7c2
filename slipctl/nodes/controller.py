"""``controller``: the four controller nodes in one process, on one executor.

slip_estimator, inverse_kinematics, velocity_compensator and wheel_command_mux (and
soil_estimator, idle unless ``-p soil_estimation:=true``: docs/soil.md), spun by
``rclpy.experimental.EventsExecutor`` (about 10x the message throughput
of SingleThreadedExecutor here; docs/BENCHMARKS.md).  ``SLIPCTL_EXECUTOR=single``
selects SingleThreadedExecutor.  Parameters come as usual:
``ros2 run slipctl controller --ros-args --params-file config/controller.yaml``.

The mux starts first and alone: its module imports no numba, and it commands (the
stop of its watchdog: no fresh targets yet, so zero wheel speeds) while the other
nodes' modules are imported and the nodes built in a thread of their own
(:func:`slipctl.ros.entry.run_nodes`, ``later``); they join the executor once all are
built.  Launch to the first wheel command: docs/BENCHMARKS.md, "The controller's start".
The nodes share their messages in process (:mod:`slipctl.ros.inprocess`; the topics
are published as well), the estimators' inputs taken after the period's wheel command
has left, and the garbage collector's young passes too (``SLIPCTL_INPROCESS=off``: DDS
only, as a split deployment).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from slipctl.nodes.wheel_command_mux import WheelCommandMuxNode
from slipctl.ros import topics
from slipctl.ros.entry import run_nodes
from slipctl.ros.inprocess import InProcessBus

#: The nodes whose inputs wait for the command path (their estimates feed the next one).
LATER = ("slip_estimator", "soil_estimator")


def later_nodes() -> tuple[Callable[..., Any], ...]:
    """The controller's nodes after the mux (their modules imported here: numba, the
    kernels): the compensator, the slip estimator, the inverse kinematics and the
    optional soil estimator.  Built in this order, the nodes' /odom readers get each
    message IK first, compensator next, estimator last (measured: the middleware
    delivers to the newest reader first, then in the order they were made): the IK has
    the sample when the compensator's callback runs the command path, and the
    estimator's delivery, taken after the command, holds nothing back."""
    from slipctl.nodes.inverse_kinematics import InverseKinematicsNode
    from slipctl.nodes.slip_estimator import SlipEstimatorNode
    from slipctl.nodes.soil_estimator import OptionalSoilEstimator
    from slipctl.nodes.velocity_compensator import VelocityCompensatorNode

    return (VelocityCompensatorNode, SlipEstimatorNode, InverseKinematicsNode,
            OptionalSoilEstimator)


def __getattr__(name: str) -> Any:
    """``CONTROLLER_NODES``: the four controller nodes' classes, the mux last (their
    modules imported at the first read, not with this module's)."""
    if name == "CONTROLLER_NODES":
        return (*later_nodes()[:3], WheelCommandMuxNode)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def main(args: list[str] | None = None) -> int:
    """``ros2 run slipctl controller``: the mux first, the others built while it spins."""
    return run_nodes([WheelCommandMuxNode], args, later=later_nodes,
                     bus=InProcessBus.for_controller(LATER, (topics.WHEEL_COMMANDS,)),
                     publication="ASYNCHRONOUS")   # the command sent while estimators run


if __name__ == "__main__":
    import sys

    sys.exit(main())
