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
  The rover in force never changes under a moving rover (:class:`DescriptionWatch`):
  a description is taken only while the rover is stopped, only the first one unless
  ``follow_robot_description:=true``, and never one that contradicts the joint states
  or (following) the joints of the rover in force; every change is a WARN on
  /diagnostics.

Whichever it is, the joints the driver sends are checked against it
(:func:`slipctl.core.inputs.joints.joint_mismatch`): a controller never drives a rover
it does not know on a guess.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from slipctl.core.errors import DomainError
from slipctl.core.inputs.joints import JointHistory, joint_mismatch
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


#: The parameter that lets a node follow every new /robot_description (while stopped).
FOLLOW = ParamSpec("follow_robot_description", False,
                   "without a rover parameter: false, the first /robot_description is "
                   "taken (while the rover is stopped) and later ones refused; true, every "
                   "new one is taken while the rover is stopped, if it has the joints of "
                   "the rover in force", read_only=True)

#: [rad/s, m/s] the joint velocities below which the rover counts as stopped.
AT_REST = 0.01


def at_rest(joints: JointHistory | None) -> bool:
    """Whether the newest joint samples say nothing moves: every finite joint velocity
    below :data:`AT_REST` (no samples: nothing known to move)."""
    if joints is None or not joints.names:
        return True
    names = sorted(joints.names)
    velocity = joints.pick(names, "velocity").values
    return all(abs(v) < AT_REST for v in velocity if math.isfinite(v))


class DescriptionWatch:
    """Follows ``/robot_description`` for a node started without a ``rover`` (the rover
    in force never changes under a moving rover, issue 28 item 5):

    * a description is taken only while ``stopped()`` (the node inactive, the mux's
      wheels at zero, the joint states at rest: :func:`at_rest`); one that comes while
      the rover moves waits (the latest one) and is taken at the first :meth:`poll`
      that finds it stopped;
    * the first description is taken, later ones only with ``follow`` (the
      ``follow_robot_description`` parameter), and only with the joints of the rover
      in force (a second robot's description in the same domain is refused);
    * a description whose joints contradict the driver's joint states
      (``joint_names()``, :func:`slipctl.core.inputs.joints.joint_mismatch`) is
      refused;
    * a description that reads as the rover driven now
      (:meth:`~slipctl.core.rover.driven.DrivenRover.drives_like`) changes nothing.

    A change calls ``on_rover(rover)``, is logged as a warning and is a WARN of the
    node's ``rover`` status on /diagnostics (``node.health``, a managed node's); a
    refusal is logged (throttled) and counted in its ``problems``.  ``current()``: the
    rover driven now.
    """

    def __init__(self, node: Node, on_rover: Callable[[DrivenRover], None],
                 current: Callable[[], DrivenRover], always: bool = False,
                 follow: bool = False, stopped: Callable[[], bool] | None = None,
                 joint_names: Callable[[], frozenset[str]] | None = None) -> None:
        self._current = current
        self._on_rover = on_rover
        self._follow, self._stopped, self._joint_names = follow, stopped, joint_names
        self._text: str | None = None
        self._pending: DrivenRover | None = None
        self.taken = 0                           # descriptions taken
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
            rover = DrivenRover.from_model(rover_from_urdf_text(text, source=ROBOT_DESCRIPTION))
        except DomainError as exc:
            self._log.error("robot_description", f"{ROBOT_DESCRIPTION} refused: {exc}")
            return
        if rover.drives_like(self._current()):
            self._pending = None
            self.taken = max(self.taken, 1)    # the rover driven now is described
            return                             # the rover the node drives already
        why = self._refusal(rover)
        if why:
            self._log.warn("robot_description", f"{ROBOT_DESCRIPTION} ({rover.name}) "
                           f"refused: {why}; the node keeps {self._current().name}")
            return
        self._pending = rover
        self.poll()

    def _refusal(self, rover: DrivenRover) -> str:
        """Why ``rover`` may not replace the rover in force (empty: it may)."""
        if self.taken and not self._follow:
            return ("a description was taken already (a second robot in this ROS "
                    "domain?); set follow_robot_description:=true to follow a new one")
        current = self._current()
        if self.taken and set(rover.required_joints) != set(current.required_joints):
            return (f"its joints are not those of the rover in force ({current.name}): "
                    f"{joint_mismatch(current.required_joints, rover.required_joints)}")
        seen = self._joint_names() if self._joint_names is not None else frozenset()
        mismatch = joint_mismatch(rover.required_joints, seen, rover.other_joints) if seen else ""
        if mismatch:
            return f"it contradicts the driver's /joint_states: {mismatch}"
        return ""

    def _tell(self, key: str, value: Any) -> None:
        health = getattr(self._node, "health", None)        # a managed node's
        if health is not None:
            setattr(health, key, value)

    def poll(self) -> None:
        """Take the waiting description if the rover is stopped now."""
        rover = self._pending
        if rover is None:
            return
        if self._stopped is not None and not self._stopped():
            self._log.info("robot_description-wait", f"{ROBOT_DESCRIPTION} ({rover.name}) "
                           "waits until the rover is stopped")
            self._tell("rover_pending", rover.name)
            return
        self._pending = None
        self._tell("rover_pending", None)
        old = self._current().name
        self._on_rover(rover)
        self.taken += 1
        health = getattr(self._node, "health", None)
        if health is not None:
            health.rover_changed(old, rover.name, ROBOT_DESCRIPTION)
        self._node.get_logger().warning(
            f"rover from {ROBOT_DESCRIPTION}: {rover.name} (was {old}), {rover.n_wheels} "
            f"wheels, {rover.n_steering} steered")
