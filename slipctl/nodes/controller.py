"""``controller``: the four controller nodes in one process, on one executor.

slip_estimator, inverse_kinematics, velocity_compensator and wheel_command_mux (and
soil_estimator, idle unless ``-p soil_estimation:=true``: docs/soil.md), spun by
``rclpy.experimental.EventsExecutor`` (about 10x the message throughput
of SingleThreadedExecutor here; docs/BENCHMARKS.md).  ``SLIPCTL_EXECUTOR=single``
selects SingleThreadedExecutor.  The nodes share their messages in process
(:mod:`slipctl.ros.inprocess`; the topics are published as well), the estimators'
inputs taken after the period's wheel command has left (``SLIPCTL_INPROCESS=off``: DDS
only, as a split deployment).  Parameters come as usual:
``ros2 run slipctl controller --ros-args --params-file config/controller.yaml``.
"""

from __future__ import annotations

from slipctl.nodes.inverse_kinematics import InverseKinematicsNode
from slipctl.nodes.slip_estimator import SlipEstimatorNode
from slipctl.nodes.soil_estimator import OptionalSoilEstimator
from slipctl.nodes.velocity_compensator import VelocityCompensatorNode
from slipctl.nodes.wheel_command_mux import WheelCommandMuxNode
from slipctl.ros.entry import run_nodes
from slipctl.ros.inprocess import InProcessBus

CONTROLLER_NODES = (SlipEstimatorNode, InverseKinematicsNode, VelocityCompensatorNode,
                    WheelCommandMuxNode)
#: The nodes whose inputs wait for the command path (their estimates feed the next one).
LATER = ("slip_estimator", "soil_estimator")


def main(args: list[str] | None = None) -> int:
    """``ros2 run slipctl controller``."""
    return run_nodes((*CONTROLLER_NODES, OptionalSoilEstimator), args,
                     bus=InProcessBus.for_controller(LATER))


if __name__ == "__main__":
    import sys

    sys.exit(main())
