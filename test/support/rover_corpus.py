"""A corpus of rover descriptions in the patterns that public rover URDFs use (issue 26).

Every description is written here, by the tests, from its dimensions: no third-party
file is copied.  Each :class:`CorpusRover` writes its URDF (or xacro), its mesh and
package folders and its rover file into a folder (:meth:`CorpusRover.write`), and says
what ``slipctl rover check`` must understand of it (:class:`Expect`).

The patterns (:data:`PATTERNS`), and the corpus entry that carries each:

===============================================  ==========================================
pattern                                          entries
===============================================  ==========================================
wheel axle along z, origin turned by -pi/2       ``zaxle_bogie6``
about x (a cylinder along its own z)
axle along -y                                    ``neg_y4``
mesh visuals with primitive collisions           ``mesh4``, ``rocker_skid4``
a ``base_footprint`` root                        ``footprint4``, ``inertial_link4``
the chassis inertia on a separate fixed link     ``inertial_link4``
missing limits and missing inertials             ``inertial_link4``, ``bare6``
inertia tensors a little off the triangle        ``zaxle_bogie6``
inequality (CAD rounding)
a mimic differential (frame turned by pi)        ``rocker_skid4``
a triple bogie with deployment joints            ``zaxle_bogie6``, ``triple_bogie6``
a 4-wheel rocker skid-steer                      ``rocker_skid4``
xacro with arguments and ``$(find pkg)``         ``xacro4``
rockers declared fixed (a rigid rover)           ``fixed_rockers4``
===============================================  ==========================================

Sizes are El-Dorado II's class (wheel radius 0.1 m, 20-35 kg), so that the corpus drives
the experiments' terrains with the experiments' soil and wheel presets.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from slipctl.core.rover.urdf_writer import box_inertia
from test import meshdata

Vec = tuple[float, float, float]

#: Wheel radius [m], width [m] and mass [kg] of every corpus wheel.
R_WHEEL, W_WHEEL, M_WHEEL = 0.1, 0.08, 1.0
#: Wheel joint limits where a description gives them: [rad/s], [N m].
WHEEL_VELOCITY, WHEEL_EFFORT = 3.0, 15.0
#: The speed the corpus is driven at in the closed loop [m/s] (top speed 0.3 m/s).
V_D = 0.15

PATTERNS = (
    "axle along z with a rotated origin",
    "axle along -y",
    "mesh wheels with primitive collisions",
    "a base_footprint root",
    "the inertia on a separate fixed link",
    "missing limits and missing inertials",
    "inertia a little off the triangle inequality",
    "a mimic differential",
    "a triple bogie with deployment joints",
    "a 4-wheel rocker skid-steer",
    "xacro with args",
    "rockers declared fixed",
)


# ------------------------------------------------------------------------------ geometry


def _f(v: float) -> str:
    return f"{v:.9g}"


def _v(v: Vec) -> str:
    return " ".join(_f(x) for x in v)


def cylinder_inertia(m: float, r: float, length: float) -> Vec:
    """Principal moments [kg m^2] of a solid cylinder along its own z."""
    side = m * (3 * r * r + length * length) / 12
    return (side, side, m * r * r / 2)


class Urdf:
    """A URDF text written element by element (the corpus's own writer)."""

    def __init__(self, name: str, xacro: bool = False) -> None:
        ns = ' xmlns:xacro="http://www.ros.org/wiki/xacro"' if xacro else ""
        self.parts = [f'<?xml version="1.0"?>\n<robot name="{name}"{ns}>\n']

    def raw(self, text: str) -> None:
        """Append ``text`` as it is."""
        self.parts.append(text)

    def link(self, name: str, mass: float | None = None, inertia: Vec = (0.0, 0.0, 0.0),
             com: Vec = (0.0, 0.0, 0.0), visual: str | None = None,
             collision: str | None = None, rpy: Vec = (0.0, 0.0, 0.0),
             xyz: Vec = (0.0, 0.0, 0.0)) -> None:
        """A link: an ``<inertial>`` when ``mass`` is given, a visual and a collision
        ``<geometry>`` body each when given, both at (``xyz``, ``rpy``)."""
        out = [f'  <link name="{name}">\n']
        if mass is not None:
            out.append(f'    <inertial>\n      <origin xyz="{_v(com)}" rpy="0 0 0"/>\n'
                       f'      <mass value="{_f(mass)}"/>\n      <inertia ixx="{_f(inertia[0])}"'
                       f' ixy="0" ixz="0" iyy="{_f(inertia[1])}" iyz="0" '
                       f'izz="{_f(inertia[2])}"/>\n    </inertial>\n')
        for tag, geom in (("visual", visual), ("collision", collision)):
            if geom is not None:
                out.append(f'    <{tag}>\n      <origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>\n'
                           f"      <geometry>{geom}</geometry>\n    </{tag}>\n")
        out.append("  </link>\n")
        self.parts.append("".join(out))

    def joint(self, name: str, kind: str, parent: str, child: str, xyz: Vec = (0, 0, 0),
              rpy: Vec = (0.0, 0.0, 0.0), axis: Vec | None = None,
              limit: dict[str, float] | None = None, mimic: str | None = None,
              multiplier: float = 1.0) -> None:
        """A joint; ``limit`` the ``<limit>`` attributes (None: no ``<limit>``)."""
        out = [f'  <joint name="{name}" type="{kind}">\n    <parent link="{parent}"/>\n'
               f'    <child link="{child}"/>\n    <origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>\n']
        if axis is not None:
            out.append(f'    <axis xyz="{_v(axis)}"/>\n')
        if limit is not None:
            out.append("    <limit " + " ".join(f'{k}="{_f(v)}"' for k, v in limit.items())
                       + "/>\n")
        if mimic is not None:
            out.append(f'    <mimic joint="{mimic}" multiplier="{_f(multiplier)}" '
                       'offset="0"/>\n')
        out.append("  </joint>\n")
        self.parts.append("".join(out))

    def text(self) -> str:
        """The whole document."""
        return "".join(self.parts) + "</robot>\n"


def cylinder(r: float = R_WHEEL, length: float = W_WHEEL) -> str:
    """A ``<cylinder>`` geometry body."""
    return f'<cylinder radius="{_f(r)}" length="{_f(length)}"/>'


def box(size: Vec) -> str:
    """A ``<box>`` geometry body."""
    return f'<box size="{_v(size)}"/>'


def mesh(uri: str, scale: float | None = None) -> str:
    """A ``<mesh>`` geometry body."""
    s = "" if scale is None else f' scale="{_f(scale)} {_f(scale)} {_f(scale)}"'
    return f'<mesh filename="{uri}"{s}/>'


WHEEL_LIMIT = {"effort": WHEEL_EFFORT, "velocity": WHEEL_VELOCITY}
STEER_LIMIT = {"lower": -1.2, "upper": 1.2, "effort": 10.0, "velocity": 2.0}
#: A free suspension joint's limit (effort 0: passive).
PASSIVE_LIMIT = {"lower": -0.6, "upper": 0.6, "effort": 0.0, "velocity": 5.0}


def wheel_link(u: Urdf, name: str, along: str = "y", mass: bool = True,
               visual: str | None = None, repair: float = 0.0) -> None:
    """A wheel link: a cylinder along its link's y (``along="y"``) or z axis, with a
    solid cylinder's inertia (``repair``: the spin moment raised that fraction above
    the sum of the other two, as CAD rounding leaves it)."""
    ix, iy, iz = cylinder_inertia(M_WHEEL, R_WHEEL, W_WHEEL)
    if repair:
        iz = (1.0 + repair) * (ix + iy)
    inertia = (ix, iz, iy) if along == "y" else (ix, iy, iz)
    rpy = (math.pi / 2, 0.0, 0.0) if along == "y" else (0.0, 0.0, 0.0)
    u.link(name, M_WHEEL if mass else None, inertia, visual=visual or cylinder(),
           collision=cylinder(), rpy=rpy)


def body_link(u: Urdf, name: str, mass: float | None, size: Vec, z: float = 0.0,
              visual: str | None = None) -> None:
    """A box body of ``mass`` [kg] (None: no ``<inertial>``), centred ``z`` above its
    frame."""
    u.link(name, mass, box_inertia(mass or 0.0, size), com=(0.0, 0.0, z),
           visual=visual or box(size), collision=box(size), xyz=(0.0, 0.0, z))


# ------------------------------------------------------------------------------ meshes


def write_stl_box(path: Path, size: Vec) -> None:
    """A binary STL of a box of ``size`` [m], centred on the origin (12 triangles)."""
    hx, hy, hz = (0.5 * s for s in size)
    corners = [(sx * hx, sy * hy, sz * hz) for sx in (-1, 1) for sy in (-1, 1)
               for sz in (-1, 1)]
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4),
             (1, 5, 7, 3)]
    tris = []
    for a, b, c, d in faces:
        tris += [(a, b, c), (a, c, d)]
    out = bytearray(b"corpus box".ljust(80, b" "))
    out += struct.pack("<I", len(tris))
    for t in tris:
        p = [corners[i] for i in t]
        e1 = [p[1][k] - p[0][k] for k in range(3)]
        e2 = [p[2][k] - p[0][k] for k in range(3)]
        n = (e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
             e1[0] * e2[1] - e1[1] * e2[0])
        norm = math.sqrt(sum(v * v for v in n)) or 1.0
        out += struct.pack("<3f", *(v / norm for v in n))
        for q in p:
            out += struct.pack("<3f", *q)
        out += struct.pack("<H", 0)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(bytes(out))


def write_dae_triangle(path: Path) -> None:
    """A minimal COLLADA file (one triangle): a visual that pybullet does not read."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        '<?xml version="1.0" encoding="utf-8"?>\n'
        '<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">\n'
        "  <asset><unit meter=\"1\"/><up_axis>Z_UP</up_axis></asset>\n"
        "  <library_geometries><geometry id=\"g\"><mesh>\n"
        '    <source id="p"><float_array id="pa" count="9">0 0 0 0.1 0 0 0 0.1 0'
        '</float_array>\n      <technique_common><accessor source="#pa" count="3" '
        'stride="3"><param name="X" type="float"/><param name="Y" type="float"/>'
        '<param name="Z" type="float"/></accessor></technique_common></source>\n'
        '    <vertices id="v"><input semantic="POSITION" source="#p"/></vertices>\n'
        '    <triangles count="1"><input semantic="VERTEX" source="#v" offset="0"/>'
        "<p>0 1 2</p></triangles>\n"
        "  </mesh></geometry></library_geometries>\n"
        "  <library_visual_scenes><visual_scene id=\"s\"><node><instance_geometry "
        'url="#g"/></node></visual_scene></library_visual_scenes>\n'
        '  <scene><instance_visual_scene url="#s"/></scene>\n</COLLADA>\n')


def write_package(root: Path, name: str) -> Path:
    """A ROS package folder ``root/name`` with its package.xml; returns it."""
    return meshdata.write_package(root / name, name)


# ------------------------------------------------------------------------------ the corpus


@dataclass(frozen=True)
class Expect:
    """What ``rover check`` must understand of a corpus rover.

    ``mass`` [kg] is the URDF's own sum of its ``<inertial>`` masses below the base link
    (massless links count 0, as the URDF spec has them); ``warnings`` are substrings
    that must each appear in one warning; ``rigid``: no passive joint between the body
    and the wheels; ``fixed``: the fixed joints between them that ``rover check`` names.
    """

    wheels: int
    steered: int
    passive: tuple[str, ...] = ()
    held: tuple[str, ...] = ()
    differential: tuple[str, str] | None = None
    mass: float = 0.0
    base_link: str = "base_link"
    warnings: tuple[str, ...] = ()
    rigid: bool = False
    fixed: tuple[str, ...] = ()


@dataclass(frozen=True)
class CorpusRover:
    """One corpus entry: its name, the patterns it carries, a writer of its files into
    a folder (returning the rover file's ``rover:`` mapping) and what must be
    understood of it."""

    name: str
    patterns: tuple[str, ...]
    build: Callable[[Path], dict[str, Any]]
    expect: Expect
    v_d: float = V_D
    extra: dict[str, Any] = field(default_factory=dict)

    def write(self, folder: Path) -> Path:
        """Write the rover's files under ``folder/name`` and return its rover file."""
        out = folder / self.name
        out.mkdir(parents=True, exist_ok=True)
        rover = {"name": self.name, **self.build(out),
                 "wheel": "ElDoradoII", "soil": "hit_lss1_ding2015"}
        path = out / f"{self.name}.yaml"
        path.write_text(yaml.safe_dump({"rover": rover}, sort_keys=False))
        return path


def _four_wheels(u: Urdf, parent: str, z: float, steered: bool, axis: Vec = (0, 1, 0),
                 limits: bool = True, x: float = 0.25, y: float = 0.25) -> None:
    """Four corner wheels (fl, rl, rr, fr) below ``parent`` at ``z`` [m]; steered
    through a vertical steering joint each when ``steered``."""
    for tag, sx, sy in (("fl", 1, 1), ("rl", -1, 1), ("rr", -1, -1), ("fr", 1, -1)):
        at: Vec = (sx * x, sy * y, z)
        above = parent
        if steered:
            u.link(f"{tag}_steer_link", 0.5, (1e-3, 1e-3, 1e-3), visual=box((0.04, 0.04, 0.04)))
            u.joint(f"{tag}_steer_joint", "revolute", parent, f"{tag}_steer_link", at,
                    axis=(0, 0, 1), limit=STEER_LIMIT if limits else None)
            above, at = f"{tag}_steer_link", (0.0, 0.0, 0.0)
        wheel_link(u, f"{tag}_wheel_link")
        u.joint(f"{tag}_wheel_joint", "continuous", above, f"{tag}_wheel_link", at,
                axis=axis, limit=WHEEL_LIMIT if limits else None)


BODY = (0.6, 0.4, 0.15)


def _zaxle_bogie6(out: Path, axle: str = "z") -> dict[str, Any]:
    """A six-wheel planetary testbed on a triple bogie: a left and a right bogie (pitch,
    passive) with two wheels each and a rear transverse bogie (roll, passive) with two;
    on each leg a deployment joint (held), a steering joint and the wheel.  ``axle="z"``:
    the wheel joints are turned by -pi/2 about x and spin about their z (the wheel
    cylinders along their own z); ``"y"``: plain y axles."""
    u = Urdf(f"bogie6_{axle}")
    body_link(u, "base_link", 20.0, BODY, 0.05)
    repair = 0.02 if axle == "z" else 0.0
    legs = (("fl", "bogie_left", (0.15, 0.0, 0.0)), ("ml", "bogie_left", (-0.15, 0.0, 0.0)),
            ("fr", "bogie_right", (0.15, 0.0, 0.0)), ("mr", "bogie_right", (-0.15, 0.0, 0.0)),
            ("rl", "bogie_rear", (0.0, 0.25, 0.0)), ("rr", "bogie_rear", (0.0, -0.25, 0.0)))
    for name, at, axis in (("bogie_left", (0.15, 0.25, -0.02), (0, 1, 0)),
                           ("bogie_right", (0.15, -0.25, -0.02), (0, 1, 0)),
                           ("bogie_rear", (-0.30, 0.0, -0.02), (1, 0, 0))):
        size = (0.34, 0.04, 0.04) if name != "bogie_rear" else (0.04, 0.54, 0.04)
        u.link(f"{name}_link", 1.0, box_inertia(1.0, size), visual=box(size))
        u.joint(f"{name}_joint", "revolute", "base_link", f"{name}_link", at, axis=axis,
                limit=PASSIVE_LIMIT)
    for leg, bogie, at in legs:
        u.link(f"{leg}_deploy_link", 0.4, (1e-3, 1e-3, 1e-3), visual=box((0.03, 0.03, 0.06)))
        u.joint(f"{leg}_deploy_joint", "revolute", f"{bogie}_link", f"{leg}_deploy_link", at,
                axis=(0, 1, 0), limit={"lower": -0.5, "upper": 0.5, "effort": 30.0,
                                       "velocity": 1.0})
        u.link(f"{leg}_steer_link", 0.4, (1e-3, 1e-3, 1e-3), visual=box((0.03, 0.03, 0.03)))
        u.joint(f"{leg}_steer_joint", "revolute", f"{leg}_deploy_link", f"{leg}_steer_link",
                (0.0, 0.0, -0.06), axis=(0, 0, 1), limit=STEER_LIMIT)
        if axle == "z":
            wheel_link(u, f"{leg}_wheel_link", along="z", repair=repair)
            u.joint(f"{leg}_wheel_joint", "continuous", f"{leg}_steer_link",
                    f"{leg}_wheel_link", (0.0, 0.0, -0.08), rpy=(-math.pi / 2, 0.0, 0.0),
                    axis=(0, 0, 1), limit=WHEEL_LIMIT)
        else:
            wheel_link(u, f"{leg}_wheel_link")
            u.joint(f"{leg}_wheel_joint", "continuous", f"{leg}_steer_link",
                    f"{leg}_wheel_link", (0.0, 0.0, -0.08), axis=(0, 1, 0), limit=WHEEL_LIMIT)
    (out / "rover.urdf").write_text(u.text())
    return {"urdf": "rover.urdf"}


def _neg_y4(out: Path) -> dict[str, Any]:
    """Four steered wheels whose joints spin about -y (positive speed rolls backwards)."""
    u = Urdf("neg_y4")
    body_link(u, "base_link", 24.0, BODY, 0.05)
    _four_wheels(u, "base_link", -0.15, steered=True, axis=(0, -1, 0))
    (out / "rover.urdf").write_text(u.text())
    return {"urdf": "rover.urdf"}


def _mesh4(out: Path) -> dict[str, Any]:
    """A rigid four-wheel skid-steer whose visuals are package:// meshes (DAE wheels, an
    STL body) over primitive collisions."""
    pkg = write_package(out / "src", "corpus_mesh4")
    write_dae_triangle(pkg / "meshes" / "wheel.dae")
    write_stl_box(pkg / "meshes" / "body.stl", BODY)
    u = Urdf("mesh4")
    u.link("base_link", 24.0, box_inertia(24.0, BODY), com=(0.0, 0.0, 0.05),
           visual=mesh("package://corpus_mesh4/meshes/body.stl"), collision=box(BODY),
           xyz=(0.0, 0.0, 0.05))
    for tag, sx, sy in (("fl", 1, 1), ("rl", -1, 1), ("rr", -1, -1), ("fr", 1, -1)):
        wheel_link(u, f"{tag}_wheel_link", visual=mesh("package://corpus_mesh4/meshes/wheel.dae"))
        u.joint(f"{tag}_wheel_joint", "continuous", "base_link", f"{tag}_wheel_link",
                (sx * 0.25, sy * 0.25, -0.15), axis=(0, 1, 0), limit=WHEEL_LIMIT)
    (out / "rover.urdf").write_text(u.text())
    return {"urdf": "rover.urdf", "packages": {"corpus_mesh4": "src/corpus_mesh4"}}


def _footprint4(out: Path) -> dict[str, Any]:
    """Four steered wheels under a base_link that hangs below a base_footprint root (the
    ground projection, massless, with a fixed child of its own)."""
    u = Urdf("footprint4")
    u.link("base_footprint")
    body_link(u, "base_link", 24.0, BODY, 0.05)
    u.joint("base_footprint_joint", "fixed", "base_footprint", "base_link", (0.0, 0.0, 0.25))
    u.link("gps_link", 0.1, (1e-5, 1e-5, 1e-5))
    u.joint("gps_joint", "fixed", "base_footprint", "gps_link", (0.0, 0.0, 0.6))
    _four_wheels(u, "base_link", -0.15, steered=True)
    (out / "rover.urdf").write_text(u.text())
    return {"urdf": "rover.urdf"}


def _inertial_link4(out: Path) -> dict[str, Any]:
    """A commercial skid-steer's pattern: base_footprint root; base_link with a large
    collision box and no <inertial>; the chassis mass on a fixed child 'inertial_link';
    sensor frames without <inertial>; continuous wheels without <limit>."""
    u = Urdf("inertial_link4")
    u.link("base_footprint")
    u.link("base_link", None, visual=box((0.7, 0.5, 0.2)), collision=box((0.7, 0.5, 0.2)),
           xyz=(0.0, 0.0, 0.05))
    u.joint("base_footprint_joint", "fixed", "base_footprint", "base_link", (0.0, 0.0, 0.25))
    u.link("inertial_link", 26.0, box_inertia(26.0, BODY), com=(0.0, 0.0, 0.04))
    u.joint("inertial_joint", "fixed", "base_link", "inertial_link")
    for frame in ("imu_link", "top_plate_link"):
        u.link(frame, None, visual=box((0.05, 0.05, 0.01)) if frame == "top_plate_link" else None)
        u.joint(f"{frame}_joint", "fixed", "base_link", frame, (0.0, 0.0, 0.16))
    for tag, sx, sy in (("front_left", 1, 1), ("rear_left", -1, 1), ("rear_right", -1, -1),
                        ("front_right", 1, -1)):
        wheel_link(u, f"{tag}_wheel_link")
        u.joint(f"{tag}_wheel", "continuous", "base_link", f"{tag}_wheel_link",
                (sx * 0.25, sy * 0.28, -0.15), axis=(0, 1, 0))
    (out / "rover.urdf").write_text(u.text())
    return {"urdf": "rover.urdf"}


def _bare6(out: Path) -> dict[str, Any]:
    """A six-wheel rocker-bogie skid-steer with no <limit> on its wheel joints (the URDF
    spec requires one only of revolute and prismatic joints: the rockers and bogies have
    effort 0, passive) and massless rockers and bogies (no <inertial>); the rover file
    names the differential."""
    u = Urdf("bare6")
    body_link(u, "base_link", 22.0, BODY, 0.05)
    for side, sy in (("l", 1), ("r", -1)):
        u.link(f"rocker_{side}_link", visual=box((0.4, 0.03, 0.03)))
        u.joint(f"rocker_{side}_joint", "revolute", "base_link", f"rocker_{side}_link",
                (0.0, sy * 0.25, -0.02), axis=(0, 1, 0), limit=PASSIVE_LIMIT)
        u.link(f"bogie_{side}_link", visual=box((0.3, 0.03, 0.03)))
        u.joint(f"bogie_{side}_joint", "revolute", f"rocker_{side}_link", f"bogie_{side}_link",
                (-0.12, 0.0, -0.05), axis=(0, 1, 0), limit=PASSIVE_LIMIT)
        for tag, parent, at in ((f"f{side}", f"rocker_{side}_link", (0.28, 0.0, -0.13)),
                                (f"m{side}", f"bogie_{side}_link", (0.13, 0.0, -0.08)),
                                (f"r{side}", f"bogie_{side}_link", (-0.15, 0.0, -0.08))):
            wheel_link(u, f"{tag}_wheel_link")
            u.joint(f"{tag}_wheel_joint", "continuous", parent, f"{tag}_wheel_link", at,
                    axis=(0, 1, 0))
    (out / "rover.urdf").write_text(u.text())
    return {"urdf": "rover.urdf", "differential": ["rocker_l_joint", "rocker_r_joint"]}


def _rocker_skid4(out: Path) -> dict[str, Any]:
    """A small four-wheel rocker skid-steer: one rocker a side, the right one's frame
    turned by pi about z and mimicking the left (multiplier 1: in the body they turn
    opposite ways, a differential); DAE visuals through package://, STL collisions on
    the body; wheels with axis y in their (turned, on the right) frames."""
    pkg = write_package(out / "src", "corpus_skid")
    write_dae_triangle(pkg / "meshes" / "rocker.dae")
    write_dae_triangle(pkg / "meshes" / "wheel.dae")
    write_stl_box(pkg / "meshes" / "chassis.stl", BODY)
    u = Urdf("rocker_skid4")
    u.link("base_footprint")
    u.link("base_link", 20.0, box_inertia(20.0, BODY), com=(0.0, 0.0, 0.05),
           visual=mesh("package://corpus_skid/meshes/chassis.stl"),
           collision=mesh("package://corpus_skid/meshes/chassis.stl"), xyz=(0.0, 0.0, 0.05))
    u.joint("base_joint", "fixed", "base_footprint", "base_link", (0.0, 0.0, 0.25))
    for side, sy, yaw in (("L", 1, 0.0), ("R", -1, math.pi)):
        u.link(f"rocker_{side}_link", 1.0, box_inertia(1.0, (0.5, 0.03, 0.03)),
               visual=mesh("package://corpus_skid/meshes/rocker.dae"))
        mimic = None if side == "L" else "rocker_L_joint"
        u.joint(f"rocker_{side}_joint", "revolute", "base_link", f"rocker_{side}_link",
                (0.0, sy * 0.25, -0.02), rpy=(0.0, 0.0, yaw), axis=(0, 1, 0),
                limit={"lower": -0.3, "upper": 0.3, "effort": 0.0, "velocity": 5.0},
                mimic=mimic, multiplier=1.0)
        for tag, x in (("front", 0.25), ("rear", -0.25)):
            wheel_link(u, f"wheel_{side}{tag}_link",
                       visual=mesh("package://corpus_skid/meshes/wheel.dae"))
            # in the right rocker's turned frame the body's forward is -x and left is -y
            u.joint(f"wheel_{side}{tag}_joint", "continuous", f"rocker_{side}_link",
                    f"wheel_{side}{tag}_link", (x if side == "L" else -x, 0.0, -0.13),
                    axis=(0, 1, 0), limit=WHEEL_LIMIT)
    (out / "rover.urdf").write_text(u.text())
    return {"urdf": "rover.urdf", "packages": {"corpus_skid": "src/corpus_skid"}}


def _xacro4(out: Path) -> dict[str, Any]:
    """A four-wheel steered rover written in xacro: a wheel macro included through
    ``$(find corpus_xacro)``, ``xacro:arg``s for the wheel radius and the track, a
    package:// STL visual."""
    pkg = write_package(out / "src", "corpus_xacro")
    write_stl_box(pkg / "meshes" / "body.stl", BODY)
    ix, iy, iz = cylinder_inertia(M_WHEEL, R_WHEEL, W_WHEEL)
    (pkg / "urdf").mkdir(parents=True, exist_ok=True)
    (pkg / "urdf" / "wheel.xacro").write_text(
        '<?xml version="1.0"?>\n<robot xmlns:xacro="http://www.ros.org/wiki/xacro">\n'
        '  <xacro:macro name="corner" params="tag x y r">\n'
        '    <link name="${tag}_steer_link"><inertial><mass value="0.5"/>'
        '<inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>'
        "</link>\n"
        '    <joint name="${tag}_steer_joint" type="revolute"><parent link="base_link"/>'
        '<child link="${tag}_steer_link"/><origin xyz="${x} ${y} -0.15" rpy="0 0 0"/>'
        '<axis xyz="0 0 1"/><limit lower="-1.2" upper="1.2" effort="10" velocity="2"/>'
        "</joint>\n"
        '    <link name="${tag}_wheel_link">\n'
        f'      <inertial><mass value="{_f(M_WHEEL)}"/><inertia ixx="{_f(ix)}" ixy="0" '
        f'ixz="0" iyy="{_f(iz)}" iyz="0" izz="{_f(iy)}"/></inertial>\n'
        '      <visual><origin rpy="${pi/2} 0 0"/><geometry><cylinder radius="${r}" '
        f'length="{_f(W_WHEEL)}"/></geometry></visual>\n'
        '      <collision><origin rpy="${pi/2} 0 0"/><geometry><cylinder radius="${r}" '
        f'length="{_f(W_WHEEL)}"/></geometry></collision>\n'
        "    </link>\n"
        '    <joint name="${tag}_wheel_joint" type="continuous">'
        '<parent link="${tag}_steer_link"/><child link="${tag}_wheel_link"/>'
        '<axis xyz="0 1 0"/>'
        f'<limit effort="{_f(WHEEL_EFFORT)}" velocity="{_f(WHEEL_VELOCITY)}"/></joint>\n'
        "  </xacro:macro>\n</robot>\n")
    bi = box_inertia(24.0, BODY)
    (pkg / "urdf" / "rover.urdf.xacro").write_text(
        '<?xml version="1.0"?>\n<robot name="xacro4" xmlns:xacro="http://www.ros.org/wiki/xacro">\n'
        '  <xacro:arg name="wheel_radius" default="0.2"/>\n'
        '  <xacro:arg name="half_track" default="0.3"/>\n'
        '  <xacro:property name="r" value="$(arg wheel_radius)"/>\n'
        '  <xacro:property name="y" value="$(arg half_track)"/>\n'
        '  <xacro:include filename="$(find corpus_xacro)/urdf/wheel.xacro"/>\n'
        '  <link name="base_link">\n'
        f'    <inertial><origin xyz="0 0 0.05"/><mass value="24"/><inertia ixx="{_f(bi[0])}" '
        f'ixy="0" ixz="0" iyy="{_f(bi[1])}" iyz="0" izz="{_f(bi[2])}"/></inertial>\n'
        '    <visual><origin xyz="0 0 0.05"/><geometry>'
        '<mesh filename="package://corpus_xacro/meshes/body.stl"/></geometry></visual>\n'
        f'    <collision><origin xyz="0 0 0.05"/><geometry><box size="{_v(BODY)}"/></geometry>'
        "</collision>\n  </link>\n"
        '  <xacro:corner tag="fl" x="0.25" y="${y}" r="${r}"/>\n'
        '  <xacro:corner tag="rl" x="-0.25" y="${y}" r="${r}"/>\n'
        '  <xacro:corner tag="rr" x="-0.25" y="${-y}" r="${r}"/>\n'
        '  <xacro:corner tag="fr" x="0.25" y="${-y}" r="${r}"/>\n'
        "</robot>\n")
    return {"urdf": "src/corpus_xacro/urdf/rover.urdf.xacro",
            "xacro_args": {"wheel_radius": R_WHEEL, "half_track": 0.25},
            "packages": {"corpus_xacro": "src/corpus_xacro"}}


def _fixed_rockers4(out: Path) -> dict[str, Any]:
    """A rocker rover whose rockers are declared fixed: a rigid four-wheel skid-steer."""
    u = Urdf("fixed_rockers4")
    body_link(u, "base_link", 20.0, BODY, 0.05)
    for side, sy in (("left", 1), ("right", -1)):
        u.link(f"rocker_{side}_link", 1.0, box_inertia(1.0, (0.5, 0.03, 0.03)),
               visual=box((0.5, 0.03, 0.03)))
        u.joint(f"rocker_{side}_joint", "fixed", "base_link", f"rocker_{side}_link",
                (0.0, sy * 0.25, -0.02))
        for tag, x in (("front", 0.25), ("rear", -0.25)):
            wheel_link(u, f"{tag}_{side}_wheel_link")
            u.joint(f"{tag}_{side}_wheel_joint", "continuous", f"rocker_{side}_link",
                    f"{tag}_{side}_wheel_link", (x, 0.0, -0.13), axis=(0, 1, 0),
                    limit=WHEEL_LIMIT)
    (out / "rover.urdf").write_text(u.text())
    return {"urdf": "rover.urdf"}


_STEER_MASS = 0.5
_BOGIE6_MASS = 20.0 + 3 * 1.0 + 6 * (0.4 + 0.4 + M_WHEEL)

CORPUS: tuple[CorpusRover, ...] = (
    CorpusRover("zaxle_bogie6", (PATTERNS[0], PATTERNS[6], PATTERNS[8]), _zaxle_bogie6,
                Expect(6, 6, passive=("bogie_left_joint", "bogie_right_joint",
                                      "bogie_rear_joint"),
                       held=tuple(f"{leg}_deploy_joint"
                                  for leg in ("fl", "ml", "fr", "mr", "rl", "rr")),
                       mass=_BOGIE6_MASS, warnings=("inerti",))),
    CorpusRover("triple_bogie6", (PATTERNS[8],), lambda out: _zaxle_bogie6(out, "y"),
                Expect(6, 6, passive=("bogie_left_joint", "bogie_right_joint",
                                      "bogie_rear_joint"),
                       held=tuple(f"{leg}_deploy_joint"
                                  for leg in ("fl", "ml", "fr", "mr", "rl", "rr")),
                       mass=_BOGIE6_MASS)),
    CorpusRover("neg_y4", (PATTERNS[1],), _neg_y4,
                Expect(4, 4, mass=24.0 + 4 * (_STEER_MASS + M_WHEEL), rigid=True)),
    CorpusRover("mesh4", (PATTERNS[2],), _mesh4,
                Expect(4, 0, mass=24.0 + 4 * M_WHEEL, rigid=True)),
    CorpusRover("footprint4", (PATTERNS[3],), _footprint4,
                Expect(4, 4, mass=24.0 + 4 * (_STEER_MASS + M_WHEEL), rigid=True)),
    CorpusRover("inertial_link4", (PATTERNS[3], PATTERNS[4], PATTERNS[5]), _inertial_link4,
                Expect(4, 0, mass=26.0 + 4 * M_WHEEL, rigid=True, warnings=("limit",))),
    CorpusRover("bare6", (PATTERNS[5],), _bare6,
                Expect(6, 0, passive=("rocker_l_joint", "rocker_r_joint", "bogie_l_joint",
                                      "bogie_r_joint"),
                       differential=("rocker_l_joint", "rocker_r_joint"),
                       mass=22.0 + 6 * M_WHEEL, warnings=("limit",))),
    CorpusRover("rocker_skid4", (PATTERNS[2], PATTERNS[3], PATTERNS[7], PATTERNS[9]),
                _rocker_skid4,
                Expect(4, 0, passive=("rocker_L_joint", "rocker_R_joint"),
                       differential=("rocker_L_joint", "rocker_R_joint"),
                       mass=20.0 + 2 * 1.0 + 4 * M_WHEEL)),
    CorpusRover("xacro4", (PATTERNS[10], PATTERNS[2]), _xacro4,
                Expect(4, 4, mass=24.0 + 4 * (_STEER_MASS + M_WHEEL), rigid=True)),
    CorpusRover("fixed_rockers4", (PATTERNS[11],), _fixed_rockers4,
                Expect(4, 0, mass=20.0 + 2 * 1.0 + 4 * M_WHEEL, rigid=True,
                       fixed=("rocker_left_joint", "rocker_right_joint"))),
)


def corpus_rover(name: str) -> CorpusRover:
    """The corpus entry called ``name``."""
    for c in CORPUS:
        if c.name == name:
            return c
    raise KeyError(f"no corpus rover {name!r} (corpus: {', '.join(c.name for c in CORPUS)})")


def write_corpus(folder: Path) -> dict[str, Path]:
    """Write every corpus rover under ``folder``; name -> rover file."""
    return {c.name: c.write(folder) for c in CORPUS}


def main(argv: list[str] | None = None) -> int:
    """``python -m test.support.rover_corpus FOLDER``: write the corpus there."""
    import sys
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m test.support.rover_corpus FOLDER", file=sys.stderr)
        return 2
    for name, path in write_corpus(Path(args[0])).items():
        print(f"{name}: {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
