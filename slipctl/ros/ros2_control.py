"""The ros2_control controllers YAML that gives a real rover our driver interface.

:func:`controllers_yaml` writes, for a rover file's joints, the controller_manager
parameters of three stock controllers whose topics are exactly the driver interface of
docs/interfaces.md (:mod:`slipctl.ros.topics`):

* ``joint_state_broadcaster`` (joint_state_broadcaster/JointStateBroadcaster):
  ``/joint_states``, every joint with state interfaces (wheels, steering, passive);
* ``wheel_velocity_controller`` (velocity_controllers/JointGroupVelocityController):
  ``/wheel_velocity_controller/commands`` [rad/s], the wheel joints in wheel order;
* ``steering_position_controller`` (position_controllers/JointGroupPositionController):
  ``/steering_position_controller/commands`` [rad], the steering joints in wheel order
  (left out for a rover without steering: a forward controller needs a joint).

The controller names are taken from the topic constants, so the two cannot drift.

Where the URDF declares its joints' interfaces (``<ros2_control>`` or ROS-1
``<transmission>`` blocks, :mod:`slipctl.core.rover.urdf_interfaces`), the YAML only
uses joints with the right one: each wheel needs a ``velocity`` command interface and
each steering joint a ``position`` one.  Anything else (a wheel with only an
``effort`` interface, say) is refused with :class:`InterfaceError`, one line saying
what our driver interface needs, since a controller_manager could not load the YAML.
"""

from __future__ import annotations

from typing import Any

import yaml

from slipctl.core.errors import DomainError
from slipctl.core.rover.rover_file import RoverModel
from slipctl.ros.topics import JOINT_STATES, STEERING_COMMANDS, WHEEL_COMMANDS

JOINT_STATE_BROADCASTER = "joint_state_broadcaster"


class InterfaceError(DomainError):
    """The URDF's declared command interfaces do not fit our driver interface."""


def check_interfaces(rover: RoverModel) -> None:
    """Raise InterfaceError when the URDF declares interfaces and a wheel lacks a
    velocity command interface or a steering joint a position one (module docstring)."""
    u = rover.urdf
    if not u.declares_interfaces:
        return
    bad = []
    for joints, needed in ((rover.wheel_joints, "velocity"),
                           (rover.steering_joints, "position")):
        for j in joints:
            if needed not in u.commands(j):
                bad.append(f"{j} (command: {', '.join(u.commands(j)) or 'none'})")
    if bad:
        raise InterfaceError(
            f"{rover.urdf.source}: the URDF's <ros2_control>/<transmission> interfaces do not "
            f"fit slipctl's driver interface: {'; '.join(bad)}. It needs a velocity command "
            "interface on each wheel joint and a position one on each steering joint "
            "(JointGroupVelocityController, JointGroupPositionController): add "
            "<command_interface name=\"velocity\"/> (or \"position\") to those joints, or "
            "put a velocity loop in the hardware interface")


def forward_controller_name(topic: str) -> str:
    """The name of the forward command controller that subscribes to ``topic``
    (``/NAME/commands``); raises DomainError for any other shape."""
    parts = topic.strip("/").split("/")
    if len(parts) != 2 or parts[1] != "commands" or not topic.startswith("/"):
        raise DomainError(f"topic {topic!r} is not a forward controller's /NAME/commands")
    return parts[0]


WHEEL_CONTROLLER = forward_controller_name(WHEEL_COMMANDS)
STEERING_CONTROLLER = forward_controller_name(STEERING_COMMANDS)


def controllers_mapping(rover: RoverModel, update_rate: int = 100) -> dict[str, Any]:
    """The controllers YAML as a mapping (see the module docstring); ``update_rate``
    of the controller_manager [Hz]."""
    cm: dict[str, Any] = {
        "update_rate": int(update_rate),
        JOINT_STATE_BROADCASTER: {"type": "joint_state_broadcaster/JointStateBroadcaster"},
        WHEEL_CONTROLLER: {"type": "velocity_controllers/JointGroupVelocityController"}}
    out: dict[str, Any] = {"controller_manager": {"ros__parameters": cm},
                           WHEEL_CONTROLLER: {"ros__parameters": {
                               "joints": list(rover.wheel_joints)}}}
    if rover.steering_joints:
        cm[STEERING_CONTROLLER] = {
            "type": "position_controllers/JointGroupPositionController"}
        out[STEERING_CONTROLLER] = {"ros__parameters": {
            "joints": list(rover.steering_joints)}}
    return out


def controllers_yaml(rover: RoverModel, update_rate: int = 100) -> str:
    """The controllers YAML text, with a header saying what each joint needs (and what
    the URDF declares); raises InterfaceError (see :func:`check_interfaces`)."""
    check_interfaces(rover)

    def names(seq: tuple[str, ...]) -> str:
        return ", ".join(seq) or "none"

    head = [
        f"# ros2_control controllers for {rover.name}, written by "
        "'slipctl rover ros2-control' from",
        f"# {rover.path or rover.urdf.source}. Topics = slipctl's driver interface "
        "(docs/interfaces.md):",
        f"#   {JOINT_STATES} <- {JOINT_STATE_BROADCASTER}",
        f"#   {WHEEL_COMMANDS} -> {WHEEL_CONTROLLER} [rad/s]",
        f"#   {STEERING_COMMANDS} -> {STEERING_CONTROLLER} [rad]"
        + ("" if rover.steering_joints else " (none: this rover has no steering)"),
        "# The <ros2_control> tag of the URDF must give:",
        f"#   wheels ({names(rover.wheel_joints)}): command velocity; state position, "
        "velocity, effort",
        f"#   steering ({names(rover.steering_joints)}): command position; state position",
        f"#   passive ({names(rover.roles.passive_joints)}): state position, velocity",
        f"#   held at 0 by the hardware, not commanded ({names(rover.roles.held_joints)})",
        "# Also needed beside it: /odom (nav_msgs/Odometry) from the rover's odometry."]
    if rover.urdf.declares_interfaces:
        head.append("# The URDF declares (<ros2_control>/<transmission>):")
        head += [f"#   {n}: {i.describe()}" for n, i in rover.urdf.interfaces.items()]
    body = yaml.safe_dump(controllers_mapping(rover, update_rate), sort_keys=False,
                          default_flow_style=False)
    return "\n".join(head) + "\n" + body
