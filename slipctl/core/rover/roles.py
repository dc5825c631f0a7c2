"""What each joint of a rover's URDF does: wheel, steering, passive or held.

:func:`assign_roles` reads a :class:`~slipctl.core.rover.urdf_model.UrdfModel` and the
names a rover file gives (any of them may be omitted), and fills the rest with the
defaults that work on plain URDFs:

* **wheels**: every ``continuous`` joint whose child link has a cylinder, in the
  order of the file; the radius
  is the cylinder's (all wheels within 1 %); the centre is the wheel joint's frame
  origin in the base link's frame with every joint at zero [m];
* **passive** (free suspension) joints: every other movable joint with ``<limit
  effort="0">``, both joints of a ``<mimic>`` pair whose axes are not vertical (a
  rocker pair: :mod:`slipctl.core.rover.couplings`), and, in a URDF with
  ``<ros2_control>`` or ``<transmission>`` blocks, every movable joint they give no
  command interface;
* **steering**: for each wheel, the nearest revolute or continuous joint above it
  (between the base and the wheel) that is neither passive nor held and whose axis
  is within :data:`STEERING_CONE_DEG` of the base link's z axis; none if there is none;
* **held**: every other movable joint (a deployment or walking joint), held at 0.

Where the URDF declares command interfaces (:mod:`slipctl.core.rover.urdf_interfaces`)
and some wheel candidate has one, the wheels are the candidates with a command
interface (a velocity one, for our driver interface); a candidate without one is a
free wheel, passive.  Interfaces decide over ``effort="0"``.

Refused, naming the joint and the reason (:class:`UrdfError`): no wheels; wheel radii
differing beyond 1 %; a wheel with no chain of joints to the base link; a wheel whose
cylinder is not about its joint axis or not centred on it; a wheel above another; a
steering joint shared by two wheels or not above its wheel; a joint in two roles; a
continuous joint with a cylinder and effort 0 (a free wheel or a driven one?) unless
named.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from slipctl.core.rover.urdf_model import UrdfError, UrdfJoint, UrdfModel

#: Largest angle between a steering axis and the base z axis [deg].
STEERING_CONE_DEG = 30.0
#: Largest relative difference of the wheel radii [-].
RADIUS_TOLERANCE = 0.01
#: Largest angle between a wheel's cylinder axis and its joint axis [deg].
WHEEL_AXIS_TOLERANCE_DEG = 5.0
#: Largest offset of a wheel's cylinder centre from its joint axis [m].
WHEEL_CENTRE_TOLERANCE = 1e-3


@dataclass(frozen=True)
class WheelRole:
    """One wheel: its joint and link, radius [m], centre in the base frame at zero
    joints [m], steering joint (None: not steered) and chain (joint names from the
    base to the wheel joint, inclusive)."""

    joint: str
    link: str
    radius: float
    position: tuple[float, float, float]
    steering_joint: str | None
    chain: tuple[str, ...]


@dataclass(frozen=True)
class Roles:
    """The role of every movable joint below the base link."""

    base_link: str
    wheels: tuple[WheelRole, ...]
    passive_joints: tuple[str, ...]
    held_joints: tuple[str, ...]

    @property
    def steering_joints(self) -> tuple[str, ...]:
        """The steering joints, in wheel order (wheels without one skipped)."""
        return tuple(w.steering_joint for w in self.wheels if w.steering_joint is not None)


def _base(model: UrdfModel, base_link: str | None) -> str:
    src = model.source
    if base_link is not None:
        if base_link not in model.links:
            raise UrdfError(f"{src}: base link {base_link!r} is not a <link> of the URDF")
        return base_link
    if "base_link" in model.links:
        return "base_link"
    if len(model.roots) == 1:
        return model.roots[0]
    raise UrdfError(f"{src}: {len(model.roots)} root links ({', '.join(model.roots)}) and no "
                    "base_link: name the body's link (base_link:)")


def _names(model: UrdfModel, names: Sequence[str] | None, what: str) -> list[str]:
    if names is None:
        return []
    out = [str(n) for n in names]
    for n in out:
        model.joint(n)  # raises, naming the joints the URDF has
    dup = sorted({n for n in out if out.count(n) > 1})
    if dup:
        raise UrdfError(f"{model.source}: {what} joints named twice: {', '.join(dup)}")
    return out


def _default_wheels(model: UrdfModel, taken: set[str]) -> list[str]:
    out = []
    cands = [j for j in map(model.joint, model.document_order or model.joint_names)
             if j.kind == "continuous" and model.links[j.child].cylinder is not None
             and j.name not in taken]
    if model.declares_interfaces and any(model.commands(j.name) for j in cands):
        return [j.name for j in cands if model.commands(j.name)]
    for j in cands:
        if j.effort == 0.0:
            raise UrdfError(f"{model.source}: joint {j.name!r} is continuous with a cylinder "
                            "(a wheel) but has effort limit 0 (passive): name the wheels "
                            "(wheel_joints:) or the free wheels (passive_joints:)")
        out.append(j.name)
    return out


def _wheel(model: UrdfModel, base: str, j: UrdfJoint) -> WheelRole:
    src = model.source
    if j.kind not in ("continuous", "revolute"):
        raise UrdfError(f"{src}: wheel joint {j.name!r} is {j.kind}, not a continuous or "
                        "revolute joint")
    chain = model.chain(base, j.child)
    if chain is None:
        raise UrdfError(f"{src}: wheel joint {j.name!r} has no chain of joints to the base "
                        f"link {base!r} (it hangs below the root {model.root_of(j.child)!r})")
    cyl = model.links[j.child].cylinder
    if cyl is None:
        raise UrdfError(f"{src}: wheel joint {j.name!r}: its link {j.child!r} has no cylinder "
                        "to take the wheel radius from")
    axis = np.array(j.axis)
    cos = abs(float(cyl.axis @ axis))
    if cos < math.cos(math.radians(WHEEL_AXIS_TOLERANCE_DEG)):
        raise UrdfError(f"{src}: wheel joint {j.name!r}: the cylinder of link {j.child!r} has "
                        f"its axis along {np.round(cyl.axis, 4).tolist()}, "
                        f"{math.degrees(math.acos(min(cos, 1.0))):.1f} deg from the joint "
                        f"axis {list(j.axis)}: the wheel would not roll")
    c = np.array(cyl.xyz)
    off = float(np.linalg.norm(c - (c @ axis) * axis))
    if off > WHEEL_CENTRE_TOLERANCE:
        raise UrdfError(f"{src}: wheel joint {j.name!r}: the cylinder of link {j.child!r} is "
                        f"centred {off * 1e3:.1f} mm off the joint axis (an eccentric wheel)")
    p = model.pose_in(base, j.child)[:3, 3]
    return WheelRole(j.name, j.child, cyl.radius, (round(float(p[0]), 12),
                                                   round(float(p[1]), 12), round(float(p[2]), 12)),
                     None, tuple(c.name for c in chain))


def _mimic_pairs(model: UrdfModel, base: str) -> set[str]:
    """The joints of ``<mimic>`` pairs whose axes are both off the vertical (rockers)."""
    out: set[str] = set()
    for j in model.joints:
        if j.mimic is None:
            continue
        other = model.joint(j.mimic.joint)
        if (model.chain(base, j.child) is not None and model.chain(base, other.child)
                is not None and not _is_vertical(model, base, j)
                and not _is_vertical(model, base, other)):
            out |= {j.name, other.name}
    return out


def _is_vertical(model: UrdfModel, base: str, j: UrdfJoint) -> bool:
    z = float(model.axis_in(base, j)[2])
    return abs(z) >= math.cos(math.radians(STEERING_CONE_DEG))


def _steering(model: UrdfModel, base: str, wheels: list[WheelRole],
              explicit: Mapping[str, str | None], excluded: set[str]) -> list[WheelRole]:
    src = model.source
    unknown = sorted(set(explicit) - {w.joint for w in wheels})
    if unknown:
        raise UrdfError(f"{src}: steering_joints names {', '.join(unknown)}, which are not "
                        "wheel joints (wheels: " + ", ".join(w.joint for w in wheels) + ")")
    out = []
    for w in wheels:
        above = w.chain[:-1]
        if w.joint in explicit:
            s = explicit[w.joint]
            if s is not None:
                sj = model.joint(s)
                if s not in above or sj.kind not in ("revolute", "continuous"):
                    raise UrdfError(f"{src}: steering joint {s!r} of wheel {w.joint!r} is "
                                    "not a revolute joint between the base and the wheel "
                                    f"(its chain: {', '.join(w.chain)})")
        else:
            s = None
            for name in reversed(above):
                j = model.joint(name)
                if (j.kind in ("revolute", "continuous") and name not in excluded
                        and _is_vertical(model, base, j)):
                    s = name
                    break
        out.append(WheelRole(w.joint, w.link, w.radius, w.position, s, w.chain))
    seen: dict[str, str] = {}
    for w in out:
        if w.steering_joint is None:
            continue
        if w.steering_joint in seen:
            raise UrdfError(f"{src}: joint {w.steering_joint!r} would steer both wheels "
                            f"{seen[w.steering_joint]!r} and {w.joint!r}: ambiguous; name the "
                            "steering joints (steering_joints:) or make it passive or held")
        seen[w.steering_joint] = w.joint
    return out


def assign_roles(model: UrdfModel, base_link: str | None = None,
                 wheel_joints: Sequence[str] | None = None,
                 steering_joints: Mapping[str, str | None] | None = None,
                 passive_joints: Sequence[str] | None = None,
                 held_joints: Sequence[str] | None = None) -> Roles:
    """The roles of the joints (see the module docstring); raises UrdfError.

    ``steering_joints`` maps a wheel joint to its steering joint (None: not steered);
    wheels it does not name get the default.
    """
    src = model.source
    base = _base(model, base_link)
    lists = {"wheel": _names(model, wheel_joints, "wheel"),
             "passive": _names(model, passive_joints, "passive"),
             "held": _names(model, held_joints, "held"),
             "steering": _names(model, [s for s in (steering_joints or {}).values()
                                        if s is not None], "steering")}
    role_of: dict[str, str] = {}
    for role, names in lists.items():
        for n in names:
            if n in role_of:
                raise UrdfError(f"{src}: joint {n!r} is named both {role_of[n]} and {role}: "
                                "ambiguous roles")
            role_of[n] = role
    for role in ("passive", "held"):
        for n in lists[role]:
            if not model.joint(n).movable:
                raise UrdfError(f"{src}: {role} joint {n!r} is a fixed joint")
    names = lists["wheel"] or _default_wheels(model, set(role_of))
    if not names:
        raise UrdfError(f"{src}: no wheels (no continuous joint whose child link has a "
                        "cylinder); name them (wheel_joints:)")
    wheels = [_wheel(model, base, model.joint(n)) for n in names]
    for w in wheels:
        inner = [o.joint for o in wheels if o.joint != w.joint and o.joint in w.chain]
        if inner:
            raise UrdfError(f"{src}: wheel joint {w.joint!r} is below wheel joint "
                            f"{inner[0]!r}: a wheel cannot carry another")
    radii = [w.radius for w in wheels]
    r0 = float(np.mean(radii))
    if max(radii) - min(radii) > RADIUS_TOLERANCE * r0:
        raise UrdfError(f"{src}: the wheel radii differ beyond 1 %: " + ", ".join(
            f"{w.joint} {w.radius:g} m" for w in wheels))
    below = {j.name for j in model.joints if model.chain(base, j.child) is not None}
    wheel_set = {w.joint for w in wheels}
    coupled = _mimic_pairs(model, base)
    passive = list(lists["passive"]) + [
        j.name for j in model.joints if j.movable and j.name in below
        and (j.effort == 0.0 or j.name in coupled
             or (model.declares_interfaces and not model.commands(j.name)))
        and j.name not in wheel_set and j.name not in role_of]
    excluded = set(passive) | set(lists["held"]) | wheel_set
    wheels = _steering(model, base, wheels, dict(steering_joints or {}), excluded)
    steer = {w.steering_joint for w in wheels if w.steering_joint is not None}
    for s in steer:
        if s in lists["passive"] or s in lists["held"]:
            raise UrdfError(f"{src}: joint {s!r} is named {role_of[s]} and steering: "
                            "ambiguous roles")
    held = [j.name for j in model.joints if j.movable and j.name in below
            and j.name not in wheel_set | steer | set(passive)]
    return Roles(base, tuple(wheels), tuple(passive), tuple(held))


def spin_sign(model: UrdfModel, base: str, joint: str) -> int:
    """+1 when the wheel joint's axis points along +y of ``base`` at zero joints (a
    positive speed rolls it forward: heading ``s x z`` along +x), -1 along -y."""
    return 1 if float(model.axis_in(base, model.joint(joint))[1]) >= 0.0 else -1
