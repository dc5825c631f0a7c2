"""Joint tables for the kinematics tests and benchmarks: a minimal URDF reader (the
rover file's parser is the product's; this one only needs the shipped test models)
and URDF texts of sample rovers made from round public-class dimensions."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from slipctl.core.kinematics.chain import FIXED, PRISMATIC, REVOLUTE, JointTable
from slipctl.core.kinematics.rotations import rotation_from_rpy

ROOT = Path(__file__).resolve().parents[2]
ELDORADO_URDF = ROOT / "config" / "rovers" / "eldorado2.urdf"
_KINDS = {"fixed": FIXED, "revolute": REVOLUTE, "continuous": REVOLUTE,
          "prismatic": PRISMATIC}


def _floats(text: str | None, default: str) -> np.ndarray:
    return np.array([float(v) for v in (text or default).split()])


def table_from_urdf(text: str) -> JointTable:
    """A JointTable from URDF text: wheels are continuous joints whose child link has a
    cylinder (in URDF order), steering the nearest revolute joint above a wheel with an
    axis within 30 deg of the base z at zero configuration."""
    root = ET.fromstring(text)
    links = {ln.get("name"): ln for ln in root.findall("link")}
    joints = root.findall("joint")
    child_of = {j.find("child").get("link"): j for j in joints}  # type: ignore[union-attr]
    base = next(n for n in links if n not in child_of)
    order: list[ET.Element] = []
    frontier = [base]
    while frontier:
        link = frontier.pop(0)
        for j in joints:
            if j.find("parent").get("link") == link:  # type: ignore[union-attr]
                order.append(j)
                frontier.append(j.find("child").get("link"))  # type: ignore[union-attr]
    index = {j.find("child").get("link"): k for k, j in enumerate(order)}  # type: ignore[union-attr]
    n = len(order)
    parent = np.empty(n, dtype=np.int64)
    origin = np.tile(np.eye(4), (n, 1, 1))
    axis = np.zeros((n, 3))
    kind = np.empty(n, dtype=np.int64)
    for k, j in enumerate(order):
        parent[k] = index.get(j.find("parent").get("link"), -1)  # type: ignore[union-attr]
        o = j.find("origin")
        origin[k, :3, 3] = _floats(None if o is None else o.get("xyz"), "0 0 0")
        origin[k, :3, :3] = rotation_from_rpy(*_floats(None if o is None else o.get("rpy"),
                                                       "0 0 0"))
        kind[k] = _KINDS[j.get("type", "")]
        if kind[k] != FIXED:
            a = j.find("axis")
            v = _floats(None if a is None else a.get("xyz"), "1 0 0")
            axis[k] = v / np.linalg.norm(v)
    rot = np.empty((n, 3, 3))
    for k in range(n):
        rot[k] = (np.eye(3) if parent[k] < 0 else rot[parent[k]]) @ origin[k, :3, :3]
    wheels, steering, radius = [], [], []
    for k, j in enumerate(order):
        child = links[j.find("child").get("link")]  # type: ignore[union-attr]
        cyl = child.find(".//cylinder")
        if j.get("type") != "continuous" or cyl is None:
            continue
        wheels.append(k)
        radius.append(float(cyl.get("radius", "nan")))
        s, p = -1, int(parent[k])
        while p >= 0:
            if kind[p] == REVOLUTE and abs((rot[p] @ axis[p])[2]) > np.cos(np.radians(30)):
                s = p
                break
            p = int(parent[p])
        steering.append(s)
    return JointTable(tuple(j.get("name", "") for j in order), parent, origin, axis, kind,
                      np.array(wheels, dtype=np.int64), np.array(steering, dtype=np.int64),
                      np.array(radius))


def eldorado_table() -> JointTable:
    """El-Dorado II from the simulator's URDF (wheels 1 FL, 2 RL, 3 RR, 4 FR)."""
    return table_from_urdf(ELDORADO_URDF.read_text())


def _joint(name: str, kind: str, parent: str, child: str, xyz: Sequence[float],
           axis: Sequence[float] = (0, 1, 0), rpy: Sequence[float] = (0, 0, 0)) -> str:
    f = " ".join
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{f(map(str, xyz))}" '
            f'rpy="{f(map(str, rpy))}"/><axis xyz="{f(map(str, axis))}"/>'
            '<limit lower="-1" upper="1" effort="0" velocity="5"/></joint>')


def _urdf(name: str, joints: list[str], links: list[str], wheels: list[str],
          radius: float) -> str:
    out = [f'<robot name="{name}">',
           '<link name="base_link"><inertial><mass value="20"/>'
           '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>']
    for ln in links:
        geom = (f'<collision><geometry><cylinder radius="{radius}" length="0.1"/>'
                '</geometry></collision>' if ln in wheels else "")
        out.append(f'<link name="{ln}"><inertial><mass value="1"/><inertia ixx="0.01" '
                   f'ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>{geom}</link>')
    out.extend(joints)
    out.append("</robot>")
    return "\n".join(out)


def rocker_bogie_urdf() -> str:
    """6-wheel rocker-bogie, four steered corners, middle wheels fixed (Open Source Rover
    class: about 0.6 m wheelbase, 0.5 m track, 0.065 m wheels)."""
    joints, links, wheels = [], [], []
    for side, sy in (("left", 1), ("right", -1)):
        rocker, bogie = f"rocker_{side}", f"bogie_{side}"
        links += [rocker, bogie]
        joints.append(_joint(f"{rocker}_joint", "revolute", "base_link", rocker,
                             (0.05, sy * 0.25, 0)))
        joints.append(_joint(f"{bogie}_joint", "revolute", rocker, bogie, (-0.15, 0, -0.05)))
        # every wheel centre 0.22 m below the rocker pivot at zero angles
        for pos, par, xyz, steer in (("front", rocker, (0.28, 0, -0.1), True),
                                     ("middle", bogie, (0.1, 0, -0.05), False),
                                     ("rear", bogie, (-0.2, 0, -0.05), True)):
            wl = f"wheel_{pos}_{side}"
            links.append(wl)
            wheels.append(wl)
            if steer:
                st = f"steer_{pos}_{side}"
                links.append(st)
                joints.append(_joint(f"{st}_joint", "revolute", par, st, xyz, (0, 0, 1)))
                joints.append(_joint(f"{wl}_joint", "continuous", st, wl,
                                     (0, 0, -0.12)))
            else:
                joints.append(_joint(f"{wl}_joint", "continuous", par, wl,
                                     (xyz[0], xyz[1], xyz[2] - 0.12)))
    return _urdf("rocker_bogie6", joints, links, wheels, 0.065)


def skid_steer_urdf() -> str:
    """4-wheel skid-steer, no suspension (0.5 m wheelbase, 0.55 m track, 0.12 m wheels);
    the wheel joints are written URDF-style with their frame's z as the spin axis."""
    joints, links = [], []
    for name, x, y in (("fl", 0.25, 0.275), ("rl", -0.25, 0.275), ("rr", -0.25, -0.275),
                       ("fr", 0.25, -0.275)):
        links.append(f"wheel_{name}")
        joints.append(_joint(f"wheel_{name}_joint", "continuous", "base_link",
                             f"wheel_{name}", (x, y, -0.08), (0, 0, 1),
                             (-np.pi / 2, 0, 0)))
    return _urdf("skid4", joints, links, links, 0.12)


def tilted_steering_urdf(tilt: float = 0.26) -> str:
    """4 wheels on a rigid body, each steered about an axis tilted by ``tilt`` [rad]
    outwards (kingpin inclination) that passes through the wheel centre."""
    joints, links, wheels = [], [], []
    for name, x, y in (("fl", 0.3, 0.25), ("rl", -0.3, 0.25), ("rr", -0.3, -0.25),
                       ("fr", 0.3, -0.25)):
        st, wl = f"steer_{name}", f"wheel_{name}"
        links += [st, wl]
        wheels.append(wl)
        joints.append(_joint(f"{st}_joint", "revolute", "base_link", st, (x, y, 0.0),
                             (0, 0, 1), (np.sign(y) * tilt, 0, 0)))
        joints.append(_joint(f"{wl}_joint", "continuous", st, wl, (0, 0, -0.15)))
    return _urdf("tilted4", joints, links, wheels, 0.1)
