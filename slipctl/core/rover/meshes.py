"""A URDF's ``<mesh>`` elements: which files they are and what is in them (pure).

:func:`mesh_refs` lists every ``<visual>``/``<collision>`` mesh of a URDF text by
link; :func:`resolve_meshes` finds each file (:func:`slipctl.core.rover.packages.
resolve_uri`: ``package://`` by the rover file's ``packages:`` map, the ament index or
ROS_PACKAGE_PATH; ``file://``; paths relative to the URDF), refusing with one line
naming the link and the file; :func:`mesh_format` tells the file's format from its
bytes (an STL is binary or ASCII whatever its name says); :func:`rewrite_mesh_uris`
rewrites the ``filename``s of a text in place, the rest of it untouched.
"""

from __future__ import annotations

import re
import struct
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import escape, unescape

from slipctl.core.rover.packages import PackageError, resolve_uri

#: COLLADA primitives made of faces (what a collision shape is built from).
DAE_FACES = ("triangles", "polylist", "polygons", "trifans", "tristrips")
_MESH_FILENAME = re.compile(r"""(<mesh\b[^>]*?\bfilename\s*=\s*)(["'])(.*?)\2""", re.S)


class MeshError(PackageError):
    """A mesh file cannot be used; the message names the link, the file and the fix."""


@dataclass(frozen=True)
class MeshRef:
    """One ``<mesh>``: its link, ``role`` (``visual`` or ``collision``) and the
    ``filename`` as the URDF writes it."""

    link: str
    role: str
    uri: str

    @property
    def where(self) -> str:
        """``link 'NAME' <ROLE> mesh``, for messages."""
        return f"link {self.link!r} <{self.role}> mesh"


def mesh_refs(text: str) -> list[MeshRef]:
    """Every visual and collision ``<mesh filename>`` of the URDF ``text``, document
    order (a text that is not XML has none: the URDF parser reports it)."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError:
        return []
    out = []
    for link in root.iter("link"):
        for role in ("visual", "collision"):
            for el in link.findall(role):
                mesh = el.find("geometry/mesh")
                if mesh is not None:
                    out.append(MeshRef(link.get("name", ""), role, mesh.get("filename", "")))
    return out


def resolve_meshes(text: str, packages: Mapping[str, Path] | None, base_dir: Path | None,
                   source: str = "URDF", env: Mapping[str, str] | None = None,
                   strict: bool = True) -> dict[str, Path]:
    """Each mesh ``filename`` of ``text`` -> its file (checked to exist and be
    readable); PackageError naming ``source``, the link and the file otherwise (not
    ``strict``: the meshes not found are left out).  ``base_dir`` is the URDF's folder
    (relative paths), None for a bare text."""
    out: dict[str, Path] = {}
    seen: set[str] = set()
    for ref in mesh_refs(text):
        if ref.uri in seen:
            continue
        seen.add(ref.uri)
        try:
            if not ref.uri:
                raise MeshError(f"{source}: {ref.where} has no filename")
            out[ref.uri] = resolve_uri(ref.uri, packages, base_dir,
                                       f"{source}: {ref.where}", env)
        except PackageError:
            if strict:
                raise
    return out


def mesh_format(path: Path) -> str:
    """The format of a mesh file from its bytes: ``stl`` (binary), ``stl-ascii``,
    ``obj``, ``dae`` (COLLADA with faces), ``dae-empty`` (COLLADA without faces), or
    the lower-case suffix without its dot for anything else."""
    suffix = path.suffix.lower().lstrip(".")
    if suffix == "stl":
        data = path.read_bytes()
        if len(data) >= 84 and len(data) == 84 + 50 * struct.unpack_from("<I", data, 80)[0]:
            return "stl"
        return "stl-ascii" if data.lstrip()[:5].lower() == b"solid" else "stl-broken"
    if suffix == "obj":
        lines = path.read_text(errors="replace").splitlines()
        return "obj" if any(ln.startswith("f ") for ln in lines) else "obj-empty"
    if suffix == "dae":
        try:
            root = ET.parse(path).getroot()
        except ET.ParseError:
            return "dae-broken"
        faces = any(el.tag.rsplit("}", 1)[-1] in DAE_FACES for el in root.iter())
        return "dae" if faces else "dae-empty"
    return suffix


def rewrite_mesh_uris(text: str, fn: Callable[[str], str]) -> str:
    """``text`` with every ``<mesh filename="X">`` made ``fn(X)``; nothing else of the
    text changes (a text without meshes is returned as it is)."""
    def sub(m: re.Match[str]) -> str:
        new = escape(fn(unescape(m.group(3))), {'"': "&quot;", "'": "&apos;"})
        return f"{m.group(1)}{m.group(2)}{new}{m.group(2)}"

    return _MESH_FILENAME.sub(sub, text)
