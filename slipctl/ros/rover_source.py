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
  The rover in force never changes under a moving rover (:class:`DescriptionWatch`,
  the rule :mod:`slipctl.core.control.rover_change`): a description is taken only
  while the rover is stopped, only the first one unless
  ``follow_robot_description:=true``, and never one that contradicts the joint states
  or (following) the joints of the rover in force; every change and every refusal is
  a WARN on /diagnostics and one log line.

Whichever it is, the joints the driver sends are checked against it
(:func:`slipctl.core.inputs.joints.joint_mismatch`): a controller never drives a rover
it does not know on a guess.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from slipctl.core.control.rover_change import (
    RoverFacts,
    Verdict,
    joints_at_rest,
    judge_description,
)
from slipctl.core.errors import DomainError
from slipctl.core.inputs.joints import JointHistory
from slipctl.core.offline.description_rover import load_controller_rover
from slipctl.core.rover.driven import DrivenRover
from slipctl.core.rover.locate import rover_file_path
from slipctl.core.rover.meshes import resolve_meshes
from slipctl.core.rover.rover_file import (
    RoverModel,
    default_rover,
    rover_from_urdf_text,
)
from slipctl.ros import topics
from slipctl.ros.convert import joint_arrays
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


def driven_rover_param(node: str, spec: str, warm_up: bool = True) -> DrivenRover:
    """:func:`load_rover_param` as the controller drives it (``warm_up``:
    :meth:`DrivenRover.from_model`'s)."""
    return DrivenRover.from_model(load_rover_param(node, spec), warm_up)


#: The parameter that lets a node follow every new /robot_description (while stopped).
FOLLOW = ParamSpec("follow_robot_description", False,
                   "without a rover parameter: false, the first /robot_description is "
                   "taken (once the rover is stopped) and later ones refused; true, every "
                   "new one is taken once the rover is stopped (wheel and steering joint "
                   "velocities below 0.01 rad/s, the mux's wheels at zero), if it has the "
                   "joints of the rover in force", read_only=True)


class DescriptionWatch:
    """Follows ``/robot_description`` for a node started without a ``rover``, by the
    one rule of :func:`slipctl.core.control.rover_change.judge_description` (the rover
    in force never changes under a moving rover, issue 28 item 5): a description is
    taken only while the rover is stopped (the node inactive, or ``commanding()``
    false and the driver's wheel and steering joints at rest); one that comes while
    the rover moves waits (the latest one) and is judged again at each :meth:`poll`;
    the first one is taken, later ones only with ``follow`` and the joints of the
    rover in force; one that contradicts the driver's joint states is refused.

    ``joints()``: the node's joint samples; a node without them (the mux) gets the
    newest ``/joint_states`` from a subscription of its own (the bytes kept, read only
    when a description is judged).  ``current()``: the rover driven now;
    ``on_rover(rover)`` makes a new one the rover in force; :attr:`warm_up`: the
    descriptions' rovers with their kernels loaded (set false for the mux, which calls
    none).  Every change and every
    refusal is one log line (a warning; a wait one information line) and a WARN of the
    node's ``rover`` status on /diagnostics (``node.health``, a managed node's).
    """

    def __init__(self, node: Node, on_rover: Callable[[DrivenRover], None],
                 current: Callable[[], DrivenRover], always: bool = False,
                 follow: bool = False, active: Callable[[], bool] = lambda: True,
                 commanding: Callable[[], bool] = lambda: False,
                 joints: Callable[[], JointHistory] | None = None) -> None:
        self._current, self._on_rover = current, on_rover
        self.warm_up = True                # false: the mux's rovers, no kernels (no numba)
        self._follow, self._active, self._commanding = follow, active, commanding
        self._text: str | None = None
        self._pending: DrivenRover | None = None
        self.taken = 0                           # descriptions taken (or found in force)
        self._node = node
        self._logger = node.get_logger()
        # always: a managed node takes it also while inactive (slipctl.ros.managed)
        extra: dict[str, Any] = {"when_inactive": True} if always else {}
        self.sub = node.create_subscription(String, ROBOT_DESCRIPTION, self._on_description,
                                            description_qos(), **extra)
        self._joints = joints
        self._joint_bytes: bytes | None = None
        if joints is None:                       # the newest sample's bytes, nothing more
            make = getattr(node, "create_sensor_subscription", None)
            if make is not None:         # a managed node: no executor event per copy
                make(JointState, topics.JOINT_STATES, self._keep_joints, 1, tracked=False)
            else:
                node.create_subscription(JointState, topics.JOINT_STATES, self._keep_joints,
                                         1, raw=True, **extra)

    def _keep_joints(self, data: bytes) -> None:
        self._joint_bytes = data

    def _joint_history(self) -> JointHistory:
        if self._joints is not None:
            return self._joints()
        history = JointHistory()
        if self._joint_bytes is not None:          # a bad sample: as none (others log it)
            with contextlib.suppress(DomainError):
                history.update(*joint_arrays(self._joint_bytes))
        return history

    def facts(self) -> RoverFacts:
        """What the node knows now (:class:`~slipctl.core.control.rover_change.RoverFacts`)."""
        joints = self._joint_history()
        return RoverFacts(taken=self.taken, follow=self._follow, active=self._active(),
                          commanding=self._commanding(),
                          joints_at_rest=joints_at_rest(joints, self._current()),
                          joint_names=joints.names)

    @property
    def pending(self) -> DrivenRover | None:
        """The description waiting for the rover to stop (None: none)."""
        return self._pending

    def _health(self) -> Any:
        return getattr(self._node, "health", None)        # a managed node's

    def _on_description(self, msg: String) -> None:
        text = str(msg.data)
        if text == self._text:
            return
        self._text = text
        try:
            rover = DrivenRover.from_model(rover_from_urdf_text(text, source=ROBOT_DESCRIPTION),
                                           self.warm_up)
        except DomainError as exc:
            self._logger.error(f"{ROBOT_DESCRIPTION} refused: {exc}")
            self._refused("?", f"it does not read as a rover: {exc}")
            return
        self._judge(rover, fresh=True)

    def poll(self) -> None:
        """Judge the waiting description again (taken if the rover is stopped now)."""
        if self._pending is not None:
            self._judge(self._pending, fresh=False)

    def _judge(self, rover: DrivenRover, fresh: bool) -> None:
        verdict, why = judge_description(rover, self._current(), self.facts())
        if verdict is not Verdict.WAIT and not (fresh and verdict is Verdict.REFUSE):
            self._set_pending(None)           # a refused newcomer leaves the waiting one
        if verdict is Verdict.SAME:
            self.taken = max(self.taken, 1)
        elif verdict is Verdict.REFUSE:
            self._logger.warning(f"{ROBOT_DESCRIPTION} ({rover.name}) refused: {why}; "
                                 f"the node keeps {self._current().name}")
            self._refused(rover.name, why)
        elif verdict is Verdict.WAIT:
            if fresh or self._pending is None:
                self._logger.info(f"{ROBOT_DESCRIPTION} ({rover.name}) waits: {why}")
            self._set_pending(rover)
        else:
            self._take(rover)

    def _set_pending(self, rover: DrivenRover | None) -> None:
        self._pending = rover
        health = self._health()
        if health is not None:
            health.rover_pending = None if rover is None else rover.name

    def _refused(self, name: str, why: str) -> None:
        health = self._health()
        if health is not None:
            health.rover_refused(name, why)

    def _take(self, rover: DrivenRover) -> None:
        old = self._current().name
        self._on_rover(rover)
        self.taken += 1
        health = self._health()
        if health is not None:
            health.rover_changed(old, rover.name, ROBOT_DESCRIPTION)
        self._logger.warning(
            f"rover from {ROBOT_DESCRIPTION}: {rover.name} (was {old}), {rover.n_wheels} "
            f"wheels, {rover.n_steering} steered; taken with the rover stopped")
