"""The bag tools' description YAML as a rover the controller drives (issue 29, item 4).

docs/rovers.md promises one rover format for every tool: ``-p rover:=FILE`` of the
controller nodes takes a rover file (docs/rovers.md) or the bag tools' description
(``rover_description:``, docs/bags.md).  A description gives what the controller
needs and nothing of what the simulator needs: the wheel joints, their centres in the
base frame, their steering joints, the wheel and shearing radii, the wheel kinds and
the effective track.  It becomes the one rover model (:class:`RoverModel`) through a
URDF written from it (:func:`description_urdf`), which is exactly that rover:

* the base link (the description's ``base_frame``), massless;
* per steered wheel, a revolute steering joint about z at the wheel centre (its angle
  limits left out: :mod:`slipctl.core.rover.limits`' default, with a warning), then
  the wheel;
* per wheel, a continuous joint with its axle along +y (``spin`` +1) or -y (``spin``
  -1, a mirrored wheel: a positive joint speed rolls it backwards), and a cylinder of
  the wheel radius, so the wheel radius is read back as for any URDF; no ``<limit>``
  (valid for a continuous joint): the default speed limit, with a warning that says
  to set it (the wheel command mux's ``omega_max``, or a rover file).

The rover is rigid (a description has no suspension: docs/bags.md).  What the
description does not carry is taken from the rover file's defaults, each with a
warning in the model: the soil (:data:`~slipctl.core.rover.rover_file.DEFAULT_SOIL`),
the wheel width (:data:`ASSUMED_WIDTH`, used by the terramechanics only), the speed
and steering limits.  The shearing radius ``r_s`` is kept exactly: a lugged wheel of
lug height ``r_s - r`` and lug-effect coefficient 1.
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import yaml

from slipctl.core.offline.description import (
    DescriptionError,
    RoverDescription,
    description_from_mapping,
)
from slipctl.core.rover.limits import DEFAULT_WHEEL_EFFORT, DEFAULT_WHEEL_VELOCITY
from slipctl.core.rover.rover_file import RoverModel, load_rover_file, rover_from_urdf_text

#: Wheel width [m] taken for a description (which gives none): the terramechanics' b.
ASSUMED_WIDTH = 0.1
#: Mass [kg] of the wheel links of the written URDF: the URDF spec reads a link
#: without <inertial> as massless, which the controller does not mind; a token mass
#: keeps the wheels physical for any tool that loads the text.
TOKEN_MASS = 0.01


def _xyz(v: tuple[float, float, float] | list[float]) -> str:
    return " ".join(repr(float(x)) for x in v)


def _joint(robot: ET.Element, name: str, kind: str, parent: str, child: str,
           xyz: tuple[float, float, float], axis: tuple[float, float, float],
           limit: dict[str, str] | None) -> None:
    joint = ET.SubElement(robot, "joint", name=name, type=kind)
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    ET.SubElement(joint, "origin", xyz=_xyz(xyz), rpy="0 0 0")
    ET.SubElement(joint, "axis", xyz=_xyz(axis))
    if limit is not None:
        ET.SubElement(joint, "limit", attrib=limit)


def _wheel_link(robot: ET.Element, name: str, radius: float) -> None:
    link = ET.SubElement(robot, "link", name=name)
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "mass", value=repr(TOKEN_MASS))
    moment = TOKEN_MASS * radius**2 / 2.0
    ET.SubElement(inertial, "inertia", ixx=repr(moment), iyy=repr(moment),
                  izz=repr(moment), ixy="0", ixz="0", iyz="0")
    collision = ET.SubElement(link, "collision")
    ET.SubElement(collision, "origin", xyz="0 0 0", rpy=f"{math.pi / 2!r} 0 0")
    geometry = ET.SubElement(collision, "geometry")
    ET.SubElement(geometry, "cylinder", radius=repr(float(radius)),
                  length=repr(ASSUMED_WIDTH))


def description_urdf(desc: RoverDescription) -> str:
    """The URDF text of a description (see the module docstring)."""
    robot = ET.Element("robot", name=desc.name)
    ET.SubElement(robot, "link", name=desc.base_frame)
    # no limits written: the rover file's defaults fill them, each with its warning
    steer_limit = {"effort": repr(DEFAULT_WHEEL_EFFORT), "velocity": repr(DEFAULT_WHEEL_VELOCITY)}
    for w in desc.wheels:
        parent, at = desc.base_frame, w.position
        if w.steering_joint is not None:
            ET.SubElement(robot, "link", name=f"{w.steering_joint}_link")
            _joint(robot, w.steering_joint, "revolute", parent, f"{w.steering_joint}_link", at,
                   (0.0, 0.0, 1.0), steer_limit)
            parent, at = f"{w.steering_joint}_link", (0.0, 0.0, 0.0)
        _wheel_link(robot, f"{w.joint}_link", desc.wheel_radius)
        _joint(robot, w.joint, "continuous", parent, f"{w.joint}_link", at,
               (0.0, float(w.spin), 0.0), None)
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def _options(desc: RoverDescription) -> dict[str, Any]:
    """The rover file's keys that carry the rest of the description."""
    where = desc.source or f"rover_description {desc.name}"
    lug = desc.shearing_radius - desc.wheel_radius
    if lug < -1e-12:
        raise DescriptionError(f"{where}: shearing_radius {desc.shearing_radius!r} m is below "
                               f"wheel_radius {desc.wheel_radius!r} m: r_s = r + lambda_s * h "
                               "is never smaller than r")
    wheel = {"name": f"{desc.name}_wheel", "b": ASSUMED_WIDTH, "h": max(lug, 0.0),
             "n_lugs": 1 if lug > 0.0 else 0, "lambda_s": 1.0 if lug > 0.0 else 0.0}
    options: dict[str, Any] = {
        "name": desc.name, "base_link": desc.base_frame, "wheel": wheel,
        "wheel_joints": list(desc.wheel_joints),
        "steering_joints": dict(zip(desc.wheel_joints, desc.steering_joints, strict=True)),
    }
    kinds = {w.joint: {"kind": w.kind, "roller_angle": w.roller_angle}
             for w in desc.wheels if w.kind != "standard"}
    if kinds:
        options["wheel_kinds"] = kinds
    if desc.effective_track is not None:
        options["effective_track"] = desc.effective_track
    return options


def rover_from_description(desc: RoverDescription) -> RoverModel:
    """The rover model of a description (see the module docstring); DomainError naming
    the description and the problem."""
    source = desc.source or f"rover_description {desc.name}"
    model = rover_from_urdf_text(description_urdf(desc), _options(desc), source=source)
    note = (f"a rover_description: rigid, wheel width {ASSUMED_WIDTH:g} m assumed (the "
            "terramechanics' b; the controller does not use it)")
    return dataclasses.replace(model, warnings=(note, *model.warnings))


def load_controller_rover(path: str | Path) -> RoverModel:
    """The rover of a file a controller node is given: a rover file (``rover:``,
    docs/rovers.md) or the bag tools' description (``rover_description:``,
    docs/bags.md).  Raises a DomainError naming the file."""
    p = Path(path)
    try:
        doc = yaml.safe_load(p.read_text())
    except (OSError, yaml.YAMLError):
        doc = None                  # load_rover_file names the file and the problem
    if isinstance(doc, dict) and "rover_description" in doc and "rover" not in doc:
        return rover_from_description(description_from_mapping(doc["rover_description"],
                                                               source=f"rover description {p}"))
    return load_rover_file(p)
