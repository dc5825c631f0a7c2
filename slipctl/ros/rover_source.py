"""Which rover a controller node drives: its ``rover`` parameter, or the driver's
``/robot_description``.

* ``rover:=FILE`` (a rover file, docs/rovers.md, the bag tools' description YAML,
  docs/bags.md, or the name of a shipped one of config/rovers/): that rover, from the
  start (a description through :mod:`slipctl.core.offline.description_rover`); a
  bad file stops the node at start-up with the parameter, the value and the reason.
* no ``rover``: the default rover, El-Dorado II (config/rovers/eldorado2.yaml), until
  the driver's ``/robot_description`` (std_msgs/String, transient local, as
  robot_state_publisher offers it) arrives; then the rover that URDF describes, read with
  the rover file's defaults (docs/rovers.md, "Defaults"), unless it is driven exactly as
  the rover the node has (:meth:`~slipctl.core.rover.driven.DrivenRover.drives_like`:
  the same joints and the same geometry; joint names alone are not enough).  A
  description that cannot be read is refused and logged; the node keeps what it had.

Whichever it is, the joints the driver sends are checked against it
(:func:`slipctl.core.inputs.joints.joint_mismatch`): a controller never drives a rover
it does not know on a guess.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from slipctl.core.errors import DomainError
from slipctl.core.offline.description_rover import load_controller_rover
from slipctl.core.rover.driven import DrivenRover
from slipctl.core.rover.locate import rover_file_path
from slipctl.core.rover.meshes import resolve_meshes
from slipctl.core.rover.rover_file import (
    RoverModel,
    default_rover,
    rover_from_urdf_text,
)
from slipctl.ros.logs import ProblemLog
from slipctl.ros.paramspec import NodeParameterError, ParamSpec

#: The driver's URDF (std_msgs/String, transient local).
ROBOT_DESCRIPTION = "/robot_description"


def rover_spec() -> ParamSpec:
    """The read-only ``rover`` parameter of the controller nodes."""
    return ParamSpec("rover", "", "rover file (docs/rovers.md), description YAML "
                     "(rover_description:, docs/bags.md) or the name of a shipped "
                     "one (config/rovers/); empty: El-Dorado II "
                     "(config/rovers/eldorado2.yaml) until the driver's /robot_description "
                     "describes another rover", read_only=True)


def description_qos() -> QoSProfile:
    """QoS of ``/robot_description``: the last one, kept for late joiners."""
    return QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def load_rover_param(node: str, spec: str) -> RoverModel:
    """The rover of parameter ``rover`` = ``spec`` of node ``node`` (empty: the default
    rover); NodeParameterError naming the node, the parameter, the value and the reason.
    The rover file's meshes and packages are checked as ``slipctl rover check`` checks
    them (the controller draws none, but a mesh or package that cannot be found is a
    broken rover file: the node refuses to start rather than run on a file the simulator
    and the view refuse)."""
    if not spec:
        return default_rover()
    try:
        model = load_controller_rover(rover_file_path(spec))
        if model.urdf_text is not None:
            resolve_meshes(model.urdf_text, model.packages,
                           model.urdf_path.parent if model.urdf_path is not None else None,
                           f"URDF {model.urdf_path}")
        return model
    except DomainError as exc:
        raise NodeParameterError(f"{node}: parameter 'rover' = {spec!r}: {exc}") from exc


def driven_rover_param(node: str, spec: str) -> DrivenRover:
    """:func:`load_rover_param` as the controller drives it."""
    return DrivenRover.from_model(load_rover_param(node, spec))


class DescriptionWatch:
    """Follows ``/robot_description`` for a node started without a ``rover``:
    ``on_rover(rover)`` for each new URDF text that reads as a rover not driven like
    ``current()`` (the rover the node drives now), logged; a text that does not read is
    logged and ignored."""

    def __init__(self, node: Node, on_rover: Callable[[DrivenRover], None],
                 current: Callable[[], DrivenRover], always: bool = False) -> None:
        self._current = current
        self._on_rover = on_rover
        self._text: str | None = None
        self._log = ProblemLog(node)
        self._node = node
        # always: a managed node takes it also while inactive (slipctl.ros.managed)
        extra: dict[str, Any] = {"when_inactive": True} if always else {}
        self.sub = node.create_subscription(String, ROBOT_DESCRIPTION, self._on_description,
                                            description_qos(), **extra)

    def _on_description(self, msg: String) -> None:
        text = str(msg.data)
        if text == self._text:
            return
        self._text = text
        try:
            model = rover_from_urdf_text(text, source=ROBOT_DESCRIPTION)
            rover = DrivenRover.from_model(model)
        except DomainError as exc:
            self._log.error("robot_description", f"{ROBOT_DESCRIPTION} refused: {exc}")
            return
        if rover.drives_like(self._current()):
            return                         # the rover the node drives already
        self._on_rover(rover)
        self._node.get_logger().info(
            f"rover from {ROBOT_DESCRIPTION}: {model.name}, {len(model.wheel_joints)} "
            f"wheels, {len(model.steering_joints)} steered")
