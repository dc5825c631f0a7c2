"""The command and state interfaces a URDF declares for its joints.

Two forms are read (every other tag is left alone, as :mod:`xml.etree` does):

* ``<ros2_control>`` blocks (ROS 2)::

      <ros2_control name="hw" type="system">
        <joint name="wheel_fl_joint">
          <command_interface name="velocity"/>
          <state_interface name="position"/> <state_interface name="velocity"/>
        </joint>
      </ros2_control>

* ROS-1 ``<transmission>`` blocks: each ``<joint name>``'s ``<hardwareInterface>``
  (``hardware_interface/VelocityJointInterface`` -> command ``velocity``,
  ``PositionJointInterface`` -> ``position``, ``EffortJointInterface`` ->
  ``effort``; state: position, velocity and effort, as ROS-1 joint handles have).

Several blocks naming one joint (a simulation and a hardware block) are joined.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

#: ROS-1 hardware interface -> the command interface it is (transmission blocks).
ROS1_INTERFACES = {"VelocityJointInterface": "velocity", "PositionJointInterface": "position",
                   "EffortJointInterface": "effort"}
#: A ROS-1 joint handle's state interfaces.
ROS1_STATE = ("position", "velocity", "effort")


@dataclass(frozen=True)
class JointInterfaces:
    """A joint's declared ``command`` and ``state`` interface names (``velocity``,
    ``position``, ``effort``, ...) and the blocks that declare them (``source``)."""

    command: tuple[str, ...] = ()
    state: tuple[str, ...] = ()
    source: tuple[str, ...] = ()

    def joined(self, other: JointInterfaces) -> JointInterfaces:
        """Both declarations together (order kept, no repeats)."""
        def union(a: tuple[str, ...], b: tuple[str, ...]) -> tuple[str, ...]:
            return tuple(dict.fromkeys((*a, *b)))

        return JointInterfaces(union(self.command, other.command),
                               union(self.state, other.state), union(self.source, other.source))

    def describe(self) -> str:
        """``command velocity; state position, velocity``."""
        return (f"command {', '.join(self.command) or 'none'}; "
                f"state {', '.join(self.state) or 'none'}")


def _names(el: ET.Element, tag: str) -> tuple[str, ...]:
    return tuple(n for c in el.findall(tag) if (n := (c.get("name") or "").strip()))


def parse_interfaces(root: ET.Element) -> tuple[dict[str, JointInterfaces], bool]:
    """Per joint name, its declared interfaces, and whether the URDF has any
    ``<ros2_control>`` or ``<transmission>`` block naming a joint at all."""
    out: dict[str, JointInterfaces] = {}

    def add(name: str, ji: JointInterfaces) -> None:
        out[name] = out[name].joined(ji) if name in out else ji

    for block in root.findall("ros2_control"):
        src = f"<ros2_control name={block.get('name', '')!r}>"
        for j in block.findall("joint"):
            name = (j.get("name") or "").strip()
            if name:
                add(name, JointInterfaces(_names(j, "command_interface"),
                                          _names(j, "state_interface"), (src,)))
    for block in root.findall("transmission"):
        src = f"<transmission name={block.get('name', '')!r}>"
        for j in block.findall("joint"):
            name = (j.get("name") or "").strip()
            if not name:
                continue
            cmds = []
            for hw in j.findall("hardwareInterface"):
                kind = (hw.text or "").strip().rsplit("/", 1)[-1]
                if kind in ROS1_INTERFACES:
                    cmds.append(ROS1_INTERFACES[kind])
            add(name, JointInterfaces(tuple(cmds), ROS1_STATE if cmds else (), (src,)))
    return out, bool(out)
