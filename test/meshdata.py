"""Tiny mesh files, packages and a mesh rover written by the tests (no third-party file).

The mesh is an axis-aligned box (12 triangles) of size ``(sx, sy, sz)`` [m] centred on
the origin, written as binary STL (with :mod:`struct`), ASCII STL, OBJ or a minimal
COLLADA file.  :func:`mesh_package` writes a ROS package folder (``package.xml``)
with the meshes of :func:`mesh_rover_urdf`: a 4-wheel skid-steer whose chassis has a
COLLADA visual and a binary STL collision, and whose wheels have COLLADA visuals and
cylinder collisions, every mesh by ``package://``.
"""

from __future__ import annotations

import struct
from pathlib import Path

_CORNERS = [(x, y, z) for z in (-1, 1) for y in (-1, 1) for x in (-1, 1)]
#: The box's faces as corner indices, outward by the right-hand rule.
_FACES = [(0, 2, 3), (0, 3, 1), (4, 5, 7), (4, 7, 6), (0, 1, 5), (0, 5, 4),
          (1, 3, 7), (1, 7, 5), (3, 2, 6), (3, 6, 7), (2, 0, 4), (2, 4, 6)]


def box_vertices(size: tuple[float, float, float]) -> list[tuple[float, float, float]]:
    """The 8 corners of a box of ``size`` [m] centred on the origin."""
    return [(0.5 * size[0] * x, 0.5 * size[1] * y, 0.5 * size[2] * z) for x, y, z in _CORNERS]


def write_binary_stl(path: Path, size: tuple[float, float, float]) -> Path:
    """A binary STL: 80-byte header, uint32 count, 50 bytes per triangle."""
    v = box_vertices(size)
    out = bytearray(b"slipctl test box".ljust(80, b"\0"))
    out += struct.pack("<I", len(_FACES))
    for f in _FACES:
        out += struct.pack("<3f", 0.0, 0.0, 0.0)
        for i in f:
            out += struct.pack("<3f", *v[i])
        out += b"\0\0"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(bytes(out))
    return path


def write_ascii_stl(path: Path, size: tuple[float, float, float]) -> Path:
    """The same box as an ASCII STL."""
    v = box_vertices(size)
    lines = ["solid box"]
    for f in _FACES:
        lines += ["  facet normal 0 0 0", "    outer loop"]
        lines += [f"      vertex {v[i][0]:g} {v[i][1]:g} {v[i][2]:g}" for i in f]
        lines += ["    endloop", "  endfacet"]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join([*lines, "endsolid box", ""]))
    return path


def write_obj(path: Path, size: tuple[float, float, float]) -> Path:
    """The same box as a Wavefront OBJ (1-based vertex indices)."""
    v = box_vertices(size)
    lines = [f"v {x:g} {y:g} {z:g}" for x, y, z in v]
    lines += ["f " + " ".join(str(i + 1) for i in f) for f in _FACES]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return path


def write_dae(path: Path, size: tuple[float, float, float]) -> Path:
    """The same box as a minimal COLLADA 1.4.1 file (one <triangles>, metres, Z up)."""
    pos = " ".join(f"{c:g}" for p in box_vertices(size) for c in p)
    idx = " ".join(str(i) for f in _FACES for i in f)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f"""<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit meter="1" name="meter"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries>
    <geometry id="box"><mesh>
      <source id="box-pos"><float_array id="box-pos-a" count="24">{pos}</float_array>
        <technique_common><accessor source="#box-pos-a" count="8" stride="3">
          <param name="X" type="float"/><param name="Y" type="float"/>
          <param name="Z" type="float"/></accessor></technique_common></source>
      <vertices id="box-v"><input semantic="POSITION" source="#box-pos"/></vertices>
      <triangles count="{len(_FACES)}"><input semantic="VERTEX" source="#box-v" offset="0"/>
        <p>{idx}</p></triangles>
    </mesh></geometry>
  </library_geometries>
  <library_visual_scenes><visual_scene id="scene"><node id="n">
    <instance_geometry url="#box"/></node></visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>
""")
    return path


def write_package(root: Path, name: str) -> Path:
    """A ROS package folder ``root`` with a package.xml naming it ``name``."""
    root.mkdir(parents=True, exist_ok=True)
    (root / "package.xml").write_text(
        f'<?xml version="1.0"?>\n<package format="3">\n  <name>{name}</name>\n'
        "  <version>0.0.1</version>\n  <description>test rover</description>\n"
        "  <maintainer email='t@example.com'>t</maintainer>\n"
        "  <license>BSD</license>\n</package>\n")
    return root


CHASSIS = (0.5, 0.3, 0.1)       # [m]
RADIUS, TRACK, BASE = 0.1, 0.4, 0.4


def mesh_rover_urdf(pkg: str = "demo_description", collision: str = "chassis.stl") -> str:
    """A 4-wheel skid-steer rover (12 kg) with ``package://PKG/meshes/...`` meshes."""
    wheels = []
    for n, (x, y) in {"fl": (BASE / 2, TRACK / 2), "fr": (BASE / 2, -TRACK / 2),
                      "rl": (-BASE / 2, TRACK / 2), "rr": (-BASE / 2, -TRACK / 2)}.items():
        wheels.append(f"""
  <link name="wheel_{n}">
    <visual><geometry><mesh filename="package://{pkg}/meshes/wheel.dae"/></geometry></visual>
    <collision><origin rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="{RADIUS}" length="0.08"/></geometry></collision>
    <inertial><mass value="0.5"/>
      <inertia ixx="0.0015" iyy="0.0025" izz="0.0015" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="wheel_{n}_joint" type="continuous">
    <parent link="base_link"/><child link="wheel_{n}"/>
    <origin xyz="{x} {y} 0"/><axis xyz="0 1 0"/><limit effort="20" velocity="10"/>
  </joint>""")
    return f"""<?xml version="1.0"?>
<robot name="mesh_rover">
  <link name="base_link">
    <visual><geometry><mesh filename="package://{pkg}/meshes/chassis.dae"/></geometry>
    </visual>
    <collision><origin xyz="0 0 0.05"/>
      <geometry><mesh filename="package://{pkg}/meshes/{collision}"/></geometry></collision>
    <inertial><origin xyz="0 0 0.05"/><mass value="10"/>
      <inertia ixx="0.083" iyy="0.217" izz="0.283" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>{"".join(wheels)}
</robot>
"""


def mesh_package(root: Path, name: str = "demo_description") -> Path:
    """The package ``name`` at ``root``: package.xml, urdf/mesh_rover.urdf and the
    meshes (chassis.dae, chassis.stl binary, chassis_ascii.stl, wheel.dae)."""
    write_package(root, name)
    write_dae(root / "meshes" / "chassis.dae", CHASSIS)
    write_binary_stl(root / "meshes" / "chassis.stl", CHASSIS)
    write_ascii_stl(root / "meshes" / "chassis_ascii.stl", CHASSIS)
    write_dae(root / "meshes" / "wheel.dae", (2 * RADIUS, 0.08, 2 * RADIUS))
    (root / "urdf").mkdir(exist_ok=True)
    (root / "urdf" / "mesh_rover.urdf").write_text(mesh_rover_urdf(name))
    return root


def rover_file(path: Path, urdf: str, packages: dict[str, str] | None = None,
               extra: str = "") -> Path:
    """A rover file at ``path`` naming ``urdf`` (relative to it) and ``packages``."""
    lines = ["rover:", "  name: mesh_rover", f"  urdf: {urdf}", "  wheel: ElDoradoII",
             "  soil: hit_lss1_ding2015"]
    if packages:
        lines.append("  packages:")
        lines += [f"    {k}: {v}" for k, v in packages.items()]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n" + extra)
    return path
