"""The URDF text pybullet loads: only the meshes it reads, by absolute path (pure XML).

pybullet 3.2.7 resolves a mesh ``filename`` against the URDF's folder only (a
``package://`` prefix is stripped, not looked up), and the simulator loads a URDF
written to a temporary folder; what it cannot read it skips *silently*: an ASCII STL
or a file that is no mesh gives a link without a collision shape.  Measured on
pybullet 3.2.7 (test/test_rover_meshes.py): binary STL, OBJ and COLLADA (triangles,
polylists; ``<unit>`` and node matrices applied) load as collision shapes; an ASCII
STL loads as nothing.  So :func:`pybullet_meshes` gives pybullet:

* every mesh ``filename`` as an absolute path, each found first
  (:func:`slipctl.core.rover.meshes.resolve_meshes`: the rover file's ``packages:``,
  the ament index, ROS_PACKAGE_PATH, ``file://``, paths relative to the URDF);
* collision meshes in :data:`COLLISION_FORMATS` kept; any other collision mesh is
  refused (:class:`MeshError`, naming the link, the file and what to give instead),
  never a rover that would fall through the ground;
* visual meshes in :data:`VISUAL_FORMATS` kept; the others (COLLADA, ASCII STL...)
  dropped, and a link left without a visual gets its collision shapes as visuals
  (the simulator draws what it collides with; it renders nothing in DIRECT mode).

A URDF without meshes is returned as it is (the shipped rovers: bit-identical).
"""

from __future__ import annotations

import copy
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path

from slipctl.core.rover.meshes import MeshError, mesh_format, mesh_refs, resolve_meshes

#: Collision mesh formats pybullet reads (:func:`mesh_format` names).
COLLISION_FORMATS = frozenset({"stl", "obj", "dae"})
#: Visual mesh formats kept in the simulator's URDF.
VISUAL_FORMATS = frozenset({"stl", "obj"})
_WHY = {
    "stl-ascii": "an ASCII STL, which pybullet cannot read (the link would have no "
                 "collision): save it as a binary STL or an OBJ",
    "stl-broken": "not an STL (no 'solid' header and a size no binary STL has): "
                  "re-export it as a binary STL or an OBJ",
    "obj-empty": "an OBJ without faces: re-export it",
    "dae-broken": "not valid COLLADA XML: give a binary STL or an OBJ collision mesh",
    "dae-empty": "a COLLADA file without faces: give a binary STL or an OBJ collision "
                 "mesh",
}


def _format(path: Path, where: str) -> str:
    try:
        return mesh_format(path)
    except OSError as exc:
        raise MeshError(f"{where}: {path} cannot be read ({exc.strerror or exc})") from None


def pybullet_meshes(text: str, packages: Mapping[str, Path] | None, base_dir: Path | None,
                    source: str = "URDF", env: Mapping[str, str] | None = None) -> str:
    """The URDF ``text`` as pybullet should load it (module docstring).

    ``packages`` is the rover file's map, ``base_dir`` the URDF's folder (None for a
    text without one).  Raises MeshError / PackageError (DomainError) naming the link
    and the file.
    """
    if not mesh_refs(text):
        return text
    files = resolve_meshes(text, packages, base_dir, source, env)
    formats: dict[str, str] = {}
    root = ET.fromstring(text)
    for link in root.iter("link"):
        name = link.get("name", "")
        dropped = False
        for role in ("collision", "visual"):
            for el in link.findall(role):
                mesh = el.find("geometry/mesh")
                if mesh is None:
                    continue
                uri = mesh.get("filename", "")
                path = files[uri]
                where = f"{source}: link {name!r} <{role}> mesh {uri!r}"
                fmt = formats.setdefault(uri, _format(path, where))
                if role == "collision" and fmt not in COLLISION_FORMATS:
                    raise MeshError(f"{where} ({path}) is " + _WHY.get(
                        fmt, f"a .{fmt or '?'} file: pybullet reads binary STL, OBJ and "
                        "COLLADA collision meshes; convert it or use a primitive"))
                if role == "visual" and fmt not in VISUAL_FORMATS:
                    link.remove(el)
                    dropped = True
                    continue
                mesh.set("filename", str(path))
        if dropped and link.find("visual") is None:
            for col in link.findall("collision"):
                vis = ET.SubElement(link, "visual")
                for part in ("origin", "geometry"):
                    sub = col.find(part)
                    if sub is not None:
                        vis.append(copy.deepcopy(sub))
    return ET.tostring(root, encoding="unicode")


def describe_meshes(text: str, packages: Mapping[str, Path] | None, base_dir: Path | None,
                    source: str = "URDF") -> str | None:
    """One line for ``slipctl rover check``: the visual and collision meshes by format
    and what the simulator does with them; None without meshes.  Raises as
    :func:`pybullet_meshes` does (a mesh or package not found, a collision pybullet
    cannot read)."""
    refs = mesh_refs(text)
    if not refs:
        return None
    pybullet_meshes(text, packages, base_dir, source)
    files = resolve_meshes(text, packages, base_dir, source)
    parts = []
    for role in ("visual", "collision"):
        count: dict[str, int] = {}
        for r in refs:
            if r.role == role:
                fmt = mesh_format(files[r.uri])
                count[fmt] = count.get(fmt, 0) + 1
        if count:
            kinds = ", ".join(f"{k} {n}" for k, n in sorted(count.items()))
            dropped = role == "visual" and set(count) - VISUAL_FORMATS
            parts.append(f"{sum(count.values())} {role} ({kinds})" + (
                "; the simulator draws its collision shapes for "
                + ", ".join(sorted(dropped)) if dropped else ""))
    return "; ".join(parts) + ", all found"
