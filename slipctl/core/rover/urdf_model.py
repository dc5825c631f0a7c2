"""A URDF's kinematic tree, read with :mod:`xml.etree` and checked element by element.

:func:`parse_urdf` turns a URDF text into a :class:`UrdfModel`: its links (inertial,
first cylinder, geometry volume) and joints (kind, parent and child link, ``<origin>``
``xyz`` [m] and fixed-axis ``rpy`` [rad], unit axis, ``<limit>``), and the tree walked
from the root with every joint at zero.  It is the one URDF walker of slipctl: the
rover file (:mod:`slipctl.core.rover.rover_file`) and the bag tools' description
(:mod:`slipctl.core.offline.urdf_wheels`) both read a URDF through it.

Refused, with the element and the reason named (:class:`UrdfError`, never a
traceback): text that is not a ``<robot>``, repeated names, a joint whose link does
not exist, a link that is the child of two joints or a chain of joints that closes
on itself (a closed loop: a URDF is a tree), a zero-length joint axis, a number that
is not finite or is absurd for a rover (see :data:`MAX_LENGTH`, :data:`MAX_MASS`),
negative masses or inertias that no body has (a negative principal moment, or the
triangle inequality broken beyond the rounding that
:func:`slipctl.core.rover.inertia.checked_inertia` repairs: a repaired tensor is kept,
with the change in :attr:`Inertial.repair` and :attr:`UrdfModel.repairs`), ``lower >
upper``, negative effort or velocity limits, a ``<mimic>`` naming no joint of the URDF.

Also read: each joint's ``<mimic joint multiplier offset>`` (:class:`Mimic`) and the
command and state interfaces of the ``<ros2_control>`` and ``<transmission>`` blocks
(:mod:`slipctl.core.rover.urdf_interfaces`).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from slipctl.core.errors import DomainError
from slipctl.core.kinematics.rotations import rotation_from_rpy
from slipctl.core.rover.inertia import InertiaError, InertiaRepair, checked_inertia
from slipctl.core.rover.urdf_interfaces import JointInterfaces, parse_interfaces

FloatArray = NDArray[np.float64]

#: Largest believable offset of a joint origin or shape from its parent [m].
MAX_LENGTH = 100.0
#: Largest believable cylinder radius of a rover part [m].
MAX_RADIUS = 10.0
#: Largest believable mass of one link [kg].
MAX_MASS = 1.0e5
#: Joint kinds a rover's URDF may hold (floating and planar joints are refused).
KINDS = ("revolute", "continuous", "prismatic", "fixed")


class UrdfError(DomainError):
    """A URDF is malformed, ambiguous or implausible; the message names the element."""


@dataclass(frozen=True)
class Cylinder:
    """A ``<cylinder>`` of a link: radius and length [m], pose in the link frame."""

    radius: float
    length: float
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]

    @property
    def axis(self) -> FloatArray:
        """The cylinder's axis (its local z) in the link frame [-]."""
        return np.asarray(rotation_from_rpy(*self.rpy)[:, 2], dtype=float)


@dataclass(frozen=True)
class Inertial:
    """A link's ``<inertial>``: mass [kg], centre of mass in the link frame [m],
    inertia about the centre of mass in the link frame [kg m^2] (3 x 3, nested tuples;
    repaired when the URDF's was a little off the triangle inequality: ``repair`` says
    how, None when it is the URDF's)."""

    mass: float
    com: tuple[float, float, float]
    inertia: tuple[tuple[float, ...], ...]
    repair: InertiaRepair | None = None


@dataclass(frozen=True)
class Mimic:
    """A joint's ``<mimic>``: it follows ``joint`` as ``q = multiplier * q_joint +
    offset`` [rad or m] (URDF spec; multiplier 1 and offset 0 by default)."""

    joint: str
    multiplier: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class UrdfLink:
    """One ``<link>``: its inertial (None when absent), its first cylinder (collision
    first, then visual; None when it has none), the volume of its collision (else
    visual) primitives [m^3] (None when it has no geometry or a mesh) and whether it
    has any geometry at all."""

    name: str
    inertial: Inertial | None
    cylinder: Cylinder | None
    volume: float | None
    has_geometry: bool


@dataclass(frozen=True)
class UrdfJoint:
    """One ``<joint>``: kind, parent and child link, origin (``xyz`` [m], ``rpy``
    [rad]), unit axis in its own frame [-], limits (None where the URDF gives none:
    ``lower``/``upper`` [rad or m], ``effort`` [N m or N], ``velocity`` [rad/s or m/s])."""

    name: str
    kind: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis: tuple[float, float, float]
    lower: float | None = None
    upper: float | None = None
    effort: float | None = None
    velocity: float | None = None
    mimic: Mimic | None = None

    @property
    def movable(self) -> bool:
        """True for revolute, continuous and prismatic joints."""
        return self.kind != "fixed"

    def origin(self) -> FloatArray:
        """The ``<origin>`` as a 4 x 4 homogeneous transform (parent link -> joint)."""
        T = np.eye(4)
        T[:3, :3] = rotation_from_rpy(*self.rpy)
        T[:3, 3] = self.xyz
        return T


@dataclass(frozen=True, eq=False)
class UrdfModel:
    """A parsed URDF (see the module docstring).

    ``joints`` are in topological order from the root links (a parent before its
    child), ``document_order`` their names as the file lists them; ``poses`` maps
    each link reachable from a root to its frame in that root's
    frame at zero joint values (4 x 4); ``interfaces`` the joints' declared command and
    state interfaces, ``declares_interfaces`` whether the file has any
    ``<ros2_control>``/``<transmission>`` block naming a joint.
    """

    name: str
    links: dict[str, UrdfLink]
    joints: tuple[UrdfJoint, ...]
    roots: tuple[str, ...]
    source: str = "URDF"
    poses: dict[str, FloatArray] = field(default_factory=dict, repr=False)
    document_order: tuple[str, ...] = ()
    interfaces: dict[str, JointInterfaces] = field(default_factory=dict)
    declares_interfaces: bool = False

    @property
    def repairs(self) -> tuple[tuple[str, InertiaRepair], ...]:
        """The links whose inertia tensor was repaired, with the change."""
        return tuple((n, lk.inertial.repair) for n, lk in self.links.items()
                     if lk.inertial is not None and lk.inertial.repair is not None)

    def commands(self, joint: str) -> tuple[str, ...]:
        """The command interfaces the URDF declares for ``joint`` (empty: none)."""
        ji = self.interfaces.get(joint)
        return ji.command if ji is not None else ()

    def joint(self, name: str) -> UrdfJoint:
        """The joint called ``name``; raises UrdfError listing the joints."""
        for j in self.joints:
            if j.name == name:
                return j
        raise UrdfError(f"{self.source}: no joint {name!r} (joints: "
                        + ", ".join(j.name for j in self.joints) + ")")

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Every joint name, in topological order."""
        return tuple(j.name for j in self.joints)

    def parent_joint(self, link: str) -> UrdfJoint | None:
        """The joint whose child is ``link`` (None for a root)."""
        for j in self.joints:
            if j.child == link:
                return j
        return None

    def root_of(self, link: str) -> str:
        """The root link above ``link``."""
        j = self.parent_joint(link)
        while j is not None:
            link = j.parent
            j = self.parent_joint(link)
        return link

    def chain(self, base: str, link: str) -> list[UrdfJoint] | None:
        """The joints from ``base`` down to ``link``, base first; None when ``link`` is
        not below ``base`` (``[]`` when it is ``base``)."""
        out: list[UrdfJoint] = []
        cur = link
        while cur != base:
            j = self.parent_joint(cur)
            if j is None:
                return None
            out.append(j)
            cur = j.parent
        return out[::-1]

    def pose_in(self, base: str, link: str) -> FloatArray:
        """Frame of ``link`` in the frame of ``base`` (same tree) at zero joints (4 x 4)."""
        return np.asarray(np.linalg.solve(self.poses[base], self.poses[link]), dtype=float)

    def axis_in(self, base: str, joint: UrdfJoint) -> FloatArray:
        """A joint's unit axis in the frame of ``base`` at zero joints [-]."""
        T = self.pose_in(base, joint.child)
        return np.asarray(T[:3, :3] @ np.array(joint.axis), dtype=float)


# ------------------------------------------------------------------------------- parsing


def _num(text: str | None, what: str, default: float | None = None) -> float:
    if text is None:
        if default is None:
            raise UrdfError(f"{what}: missing")
        return default
    try:
        v = float(text)
    except ValueError:
        raise UrdfError(f"{what} = {text!r} is not a number") from None
    if not math.isfinite(v):
        raise UrdfError(f"{what} = {text!r} is not finite")
    return v


def _triple(text: str | None, what: str, default: tuple[float, float, float] = (0.0, 0.0, 0.0),
            bound: float | None = None) -> tuple[float, float, float]:
    if text is None:
        return default
    try:
        vals = [float(v) for v in text.split()]
    except ValueError:
        raise UrdfError(f"{what} = {text!r} is not three numbers") from None
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise UrdfError(f"{what} = {text!r} is not three finite numbers")
    if bound is not None and max(abs(v) for v in vals) > bound:
        raise UrdfError(f"{what} = {text!r}: beyond {bound:g} m, absurd for a rover")
    return vals[0], vals[1], vals[2]


def _origin(el: ET.Element, what: str) -> tuple[tuple[float, float, float],
                                                  tuple[float, float, float]]:
    o = el.find("origin")
    if o is None:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    return (_triple(o.get("xyz"), f"{what} <origin xyz>", bound=MAX_LENGTH),
            _triple(o.get("rpy"), f"{what} <origin rpy>", bound=1000.0))


def _inertial(link: ET.Element, name: str) -> Inertial | None:
    el = link.find("inertial")
    if el is None:
        return None
    what = f"link {name!r} <inertial>"
    m_el = el.find("mass")
    m = _num(m_el.get("value") if m_el is not None else None, f"{what} <mass value>")
    if not 0.0 <= m <= MAX_MASS:
        raise UrdfError(f"{what} <mass value> = {m:g} kg is outside [0, {MAX_MASS:g}] kg")
    xyz, rpy = _origin(el, what)
    i_el = el.find("inertia")
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    vals = {k: _num(i_el.get(k) if i_el is not None else None, f"{what} <inertia {k}>", 0.0)
            for k in keys}
    I = np.array([[vals["ixx"], vals["ixy"], vals["ixz"]],
                  [vals["ixy"], vals["iyy"], vals["iyz"]],
                  [vals["ixz"], vals["iyz"], vals["izz"]]])
    if np.max(np.abs(I)) > MAX_MASS * MAX_LENGTH:
        raise UrdfError(f"{what} <inertia>: {vals} kg m^2 is absurd for a rover")
    try:
        I, repair = checked_inertia(I)
    except InertiaError as exc:
        raise UrdfError(f"{what} <inertia>: {exc}") from None
    R = rotation_from_rpy(*rpy)
    Ib = R @ I @ R.T
    return Inertial(m, xyz, tuple(tuple(float(v) for v in row) for row in Ib), repair)


def _shapes(link: ET.Element, name: str) -> tuple[Cylinder | None, float | None, bool]:
    cylinder: Cylinder | None = None
    has_geometry = False
    volume: float | None = None
    volume_set = False
    for tag in ("collision", "visual"):
        vol: float | None = 0.0
        found = False
        for k, el in enumerate(link.findall(tag)):
            geom = el.find("geometry")
            if geom is None or len(geom) == 0:
                continue
            found = has_geometry = True
            shape = geom[0]
            what = f"link {name!r} <{tag}> #{k + 1} <{shape.tag}>"
            xyz, rpy = _origin(el, f"link {name!r} <{tag}> #{k + 1}")
            v: float | None = None
            if shape.tag == "cylinder":
                r = _num(shape.get("radius"), f"{what} radius")
                length = _num(shape.get("length"), f"{what} length", 0.0)
                if not 0.0 < r <= MAX_RADIUS or not 0.0 <= length <= MAX_LENGTH:
                    raise UrdfError(f"{what}: radius {r:g} m, length {length:g} m are not "
                                    f"in (0, {MAX_RADIUS:g}] m and [0, {MAX_LENGTH:g}] m")
                if cylinder is None:
                    cylinder = Cylinder(r, length, xyz, rpy)
                v = math.pi * r * r * length
            elif shape.tag == "box":
                size = _triple(shape.get("size"), f"{what} size", bound=MAX_LENGTH)
                if min(size) < 0:
                    raise UrdfError(f"{what} size = {shape.get('size')!r}: negative")
                v = size[0] * size[1] * size[2]
            elif shape.tag == "sphere":
                r = _num(shape.get("radius"), f"{what} radius")
                if not 0.0 < r <= MAX_RADIUS:
                    raise UrdfError(f"{what} radius = {r:g} m is not in (0, "
                                    f"{MAX_RADIUS:g}] m")
                v = 4.0 / 3.0 * math.pi * r ** 3
            vol = None if v is None or vol is None else vol + v
        if found and not volume_set:
            volume, volume_set = vol, True
    return cylinder, volume, has_geometry


def _joint(el: ET.Element) -> UrdfJoint:
    name = el.get("name") or ""
    what = f"joint {name!r}"
    kind = el.get("type", "")
    if kind not in KINDS:
        raise UrdfError(f"{what}: type {kind!r} is not one of {', '.join(KINDS)} (the body's "
                        "own motion comes from odometry, not from a floating joint)")
    parent, child = el.find("parent"), el.find("child")
    if parent is None or child is None or not parent.get("link") or not child.get("link"):
        raise UrdfError(f"{what} lacks <parent link> or <child link>")
    xyz, rpy = _origin(el, what)
    axis = (0.0, 0.0, 0.0)
    if kind != "fixed":
        a_el = el.find("axis")
        a = _triple(a_el.get("xyz") if a_el is not None else None, f"{what} <axis xyz>",
                    (1.0, 0.0, 0.0))
        n = math.sqrt(sum(v * v for v in a))
        if n < 1e-9:
            raise UrdfError(f"{what} <axis xyz> = {a_el.get('xyz') if a_el is not None else ''!r}"
                            ": zero-length axis")
        axis = (a[0] / n, a[1] / n, a[2] / n)
    lim = el.find("limit")
    vals: dict[str, float | None] = dict.fromkeys(("lower", "upper", "effort", "velocity"))
    if lim is not None:
        for k in vals:
            if lim.get(k) is not None:
                vals[k] = _num(lim.get(k), f"{what} <limit {k}>")
        for k in ("effort", "velocity"):
            v = vals[k]
            if v is not None and not 0.0 <= v <= 1.0e7:
                raise UrdfError(f"{what} <limit {k}> = {v:g} is outside [0, 1e7]")
        lo, hi = vals["lower"], vals["upper"]
        if lo is not None and hi is not None and lo > hi:
            raise UrdfError(f"{what} <limit>: lower {lo:g} > upper {hi:g}")
    mimic = None
    m_el = el.find("mimic")
    if m_el is not None:
        if not m_el.get("joint"):
            raise UrdfError(f"{what} <mimic> has no joint attribute")
        mimic = Mimic(str(m_el.get("joint")),
                      _num(m_el.get("multiplier"), f"{what} <mimic multiplier>", 1.0),
                      _num(m_el.get("offset"), f"{what} <mimic offset>", 0.0))
    return UrdfJoint(name, kind, parent.get("link", ""), child.get("link", ""), xyz, rpy,
                     axis, vals["lower"], vals["upper"], vals["effort"], vals["velocity"],
                     mimic)


def _walk(source: str, links: dict[str, UrdfLink], joints: list[UrdfJoint]
          ) -> tuple[tuple[UrdfJoint, ...], tuple[str, ...], dict[str, FloatArray]]:
    parent_of: dict[str, UrdfJoint] = {}
    kinds = {j.name: j.kind for j in joints}
    for j in joints:
        if j.mimic is not None:
            if j.mimic.joint not in kinds or j.mimic.joint == j.name:
                raise UrdfError(f"{source}: joint {j.name!r} <mimic joint="
                                f"{j.mimic.joint!r}>: no such other joint in the URDF")
            if j.kind == "fixed" or kinds[j.mimic.joint] == "fixed":
                raise UrdfError(f"{source}: joint {j.name!r} <mimic joint="
                                f"{j.mimic.joint!r}>: a fixed joint cannot mimic or be "
                                "mimicked")
        for end in (j.parent, j.child):
            if end not in links:
                raise UrdfError(f"{source}: joint {j.name!r}: link {end!r} is not a <link> "
                                "of the URDF")
        if j.parent == j.child:
            raise UrdfError(f"{source}: joint {j.name!r} joins link {j.child!r} to itself "
                            "(a closed loop)")
        if j.child in parent_of:
            raise UrdfError(f"{source}: link {j.child!r} is the child of joints "
                            f"{parent_of[j.child].name!r} and {j.name!r}: a closed loop "
                            "(a URDF is a tree: remove one of the two joints)")
        parent_of[j.child] = j
    roots = tuple(n for n in links if n not in parent_of)
    by_parent: dict[str, list[UrdfJoint]] = {}
    for j in joints:
        by_parent.setdefault(j.parent, []).append(j)
    order: list[UrdfJoint] = []
    poses: dict[str, FloatArray] = {}
    for root in roots:
        poses[root] = np.eye(4)
        stack = [root]
        while stack:
            link = stack.pop(0)
            for j in by_parent.get(link, []):
                poses[j.child] = poses[link] @ j.origin()
                order.append(j)
                stack.append(j.child)
    loose = [n for n in links if n not in poses]
    if loose:
        raise UrdfError(f"{source}: links {', '.join(loose)} form a closed loop of joints "
                        "(no root above them; a URDF is a tree)")
    if not roots:
        raise UrdfError(f"{source}: no root link")
    return tuple(order), roots, poses


def parse_urdf(text: str, source: str = "URDF") -> UrdfModel:
    """Parse and check a URDF text (see the module docstring); raises UrdfError."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise UrdfError(f"{source}: not well-formed XML ({exc})") from None
    if root.tag != "robot":
        raise UrdfError(f"{source}: the root element is <{root.tag}>, not <robot>")
    links: dict[str, UrdfLink] = {}
    for el in root.findall("link"):
        name = el.get("name") or ""
        if not name:
            raise UrdfError(f"{source}: a <link> without a name")
        if name in links:
            raise UrdfError(f"{source}: two links named {name!r}")
        try:
            cyl, volume, has_geom = _shapes(el, name)
            links[name] = UrdfLink(name, _inertial(el, name), cyl, volume, has_geom)
        except UrdfError as exc:
            raise UrdfError(f"{source}: {exc}") from None
    if not links:
        raise UrdfError(f"{source}: no <link>")
    joints: list[UrdfJoint] = []
    for el in root.findall("joint"):
        try:
            j = _joint(el)
        except UrdfError as exc:
            raise UrdfError(f"{source}: {exc}") from None
        if not j.name:
            raise UrdfError(f"{source}: a <joint> without a name")
        if any(o.name == j.name for o in joints):
            raise UrdfError(f"{source}: two joints named {j.name!r}")
        joints.append(j)
    order, roots, poses = _walk(source, links, joints)
    interfaces, declared = parse_interfaces(root)
    return UrdfModel(root.get("name", "robot"), links, order, roots, source, poses,
                     tuple(j.name for j in joints), interfaces, declared)
