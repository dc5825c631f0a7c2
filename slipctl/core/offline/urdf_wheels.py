"""A :class:`~slipctl.core.offline.description.RoverDescription` from a URDF text.

The kinematic tree is walked from the root with every joint at zero (URDF
``origin`` = parent link -> joint frame, ``xyz`` [m] and fixed-axis ``rpy``
[rad], :func:`slipctl.core.kinematics.rotations.rotation_from_rpy`).  Then:

* wheels: the joints named by the caller, else every ``continuous`` joint whose
  child link has a ``cylinder`` (collision first, then visual);
* wheel centre: the joint frame's origin expressed in the base frame (the
  ``base_frame`` link if the URDF has it, else the root link);
* wheel radius: the cylinder radius (all wheels must agree within 1 %);
* steering joint: the nearest ``revolute``/``continuous`` joint between the base
  and the wheel whose axis is within 30 deg of the base z axis.

The shearing radius is not in a URDF: it is the wheel radius unless given.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from slipctl.core.kinematics.rotations import rotation_from_rpy
from slipctl.core.offline.description import DescriptionError, RoverDescription, WheelDescription

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class _Joint:
    name: str
    kind: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis: tuple[float, float, float]


def _triple(text: str | None, default: tuple[float, float, float], what: str
            ) -> tuple[float, float, float]:
    if text is None:
        return default
    try:
        vals = [float(v) for v in text.split()]
    except ValueError:
        raise DescriptionError(f"URDF: {what} = {text!r} is not three numbers") from None
    if len(vals) != 3 or not all(np.isfinite(vals)):
        raise DescriptionError(f"URDF: {what} = {text!r} is not three finite numbers")
    return vals[0], vals[1], vals[2]


def _parse(text: str) -> tuple[dict[str, ET.Element], dict[str, _Joint], str]:
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise DescriptionError(f"URDF: not well-formed XML ({exc})") from None
    if root.tag != "robot":
        raise DescriptionError(f"URDF: the root element is <{root.tag}>, not <robot>")
    links = {ln.get("name", ""): ln for ln in root.findall("link")}
    joints: dict[str, _Joint] = {}
    for j in root.findall("joint"):
        name = j.get("name", "")
        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None:
            raise DescriptionError(f"URDF: joint {name!r} lacks <parent> or <child>")
        origin = j.find("origin")
        axis = j.find("axis")
        joints[name] = _Joint(
            name, j.get("type", ""), parent.get("link", ""), child.get("link", ""),
            _triple(origin.get("xyz") if origin is not None else None, (0.0, 0.0, 0.0),
                    f"joint {name} origin xyz"),
            _triple(origin.get("rpy") if origin is not None else None, (0.0, 0.0, 0.0),
                    f"joint {name} origin rpy"),
            _triple(axis.get("xyz") if axis is not None else None, (1.0, 0.0, 0.0),
                    f"joint {name} axis"))
    return links, joints, root.get("name", "robot")


def _cylinder_radius(link: ET.Element | None) -> float | None:
    if link is None:
        return None
    for tag in ("collision", "visual"):
        for el in link.findall(tag):
            cyl = el.find("geometry/cylinder")
            if cyl is not None and cyl.get("radius") is not None:
                try:
                    return float(cyl.get("radius", ""))
                except ValueError:
                    raise DescriptionError(f"URDF: link {link.get('name')!r}: cylinder "
                                           f"radius {cyl.get('radius')!r}") from None
    return None


def _poses(joints: dict[str, _Joint], root: str) -> dict[str, tuple[FloatArray, FloatArray]]:
    """Link name -> (rotation, origin) in the root link's frame, joints at zero."""
    by_parent: dict[str, list[_Joint]] = {}
    for j in joints.values():
        by_parent.setdefault(j.parent, []).append(j)
    out = {root: (np.eye(3), np.zeros(3))}
    stack = [root]
    while stack:
        link = stack.pop()
        R, p = out[link]
        for j in by_parent.get(link, []):
            if j.child in out:
                raise DescriptionError(f"URDF: link {j.child!r} has two parents (a loop)")
            out[j.child] = (R @ rotation_from_rpy(*j.rpy), p + R @ np.array(j.xyz))
            stack.append(j.child)
    return out


def description_from_urdf(text: str, wheel_joints: Sequence[str] | None = None,
                          base_frame: str = "base_link", shearing_radius: float | None = None,
                          source: str = "URDF") -> RoverDescription:
    """The wheels of a URDF (see the module docstring); raises DescriptionError."""
    links, joints, robot = _parse(text)
    children = {j.child for j in joints.values()}
    roots = [name for name in links if name not in children]
    if len(roots) != 1:
        raise DescriptionError(f"URDF: expected one root link, found {roots}")
    poses = _poses(joints, roots[0])
    base = base_frame if base_frame in poses else roots[0]
    Rb, pb = poses[base]
    if wheel_joints is None:
        names = [j.name for j in joints.values()
                 if j.kind == "continuous" and _cylinder_radius(links.get(j.child)) is not None]
        if not names:
            raise DescriptionError("URDF: no wheels found (no continuous joint whose child "
                                   "link has a cylinder); name them explicitly")
    else:
        names = list(wheel_joints)
        missing = [n for n in names if n not in joints]
        if missing:
            raise DescriptionError("URDF: no joints " + ", ".join(missing) + " (joints: "
                                   + ", ".join(sorted(joints)) + ")")
    parent_joint = {j.child: j for j in joints.values()}
    wheels, radii = [], []
    for name in names:
        j = joints[name]
        _, p = poses[j.child]
        pos = Rb.T @ (p - pb)
        r = _cylinder_radius(links.get(j.child))
        if r is None:
            raise DescriptionError(f"URDF: wheel joint {name}: its link {j.child!r} has no "
                                   "cylinder to take the wheel radius from")
        radii.append(r)
        steer = None
        link = j.parent
        while link != base and link in parent_joint:
            pj = parent_joint[link]
            if pj.kind in ("revolute", "continuous"):
                Rp, _ = poses[pj.parent]
                axis = Rb.T @ Rp @ rotation_from_rpy(*pj.rpy) @ np.array(pj.axis)
                n = float(np.linalg.norm(axis))
                if n > 0 and abs(axis[2]) / n >= np.cos(np.radians(30.0)):
                    steer = pj.name
                    break
            link = pj.parent
        wheels.append(WheelDescription(name, (float(pos[0]), float(pos[1]), float(pos[2])),
                                       steer))
    r0 = float(np.mean(radii))
    if max(radii) - min(radii) > 0.01 * r0:
        raise DescriptionError("URDF: the wheel radii differ: " + ", ".join(
            f"{n} {r:g} m" for n, r in zip(names, radii, strict=True)))
    return RoverDescription(robot, tuple(wheels), r0,
                            shearing_radius if shearing_radius is not None else r0,
                            base, source)
