"""Where a URDF's files are: ``package://`` URIs, ``file://`` URIs and paths (pure).

A ROS description names its meshes (and a xacro its includes, ``$(find pkg)``) by
package.  :func:`find_package` answers where package ``NAME`` is, in this order:

1. the rover file's ``packages: {NAME: folder}`` map (folders relative to the rover
   file; :func:`slipctl.core.rover.file_options.packages_option`);
2. the ament index of every prefix of ``AMENT_PREFIX_PATH``: the marker file
   ``PREFIX/share/ament_index/resource_index/packages/NAME`` means the package is
   ``PREFIX/share/NAME`` (how ``ament_index_python`` and ``ros2 pkg prefix`` find it);
3. ``ROS_PACKAGE_PATH``: each folder (searched below, to :data:`SEARCH_DEPTH` levels)
   for a folder with a ``package.xml`` whose ``<name>`` is NAME, or a folder named
   NAME (the ROS 1 rule, and what Foxglove's desktop app does).

:func:`resolve_uri` turns a mesh ``filename`` into a file: ``package://NAME/rest``
(``rest`` below the package folder), ``file:///abs/path``, an absolute path, or a
path relative to the URDF's folder.  A package that cannot be found, a URI of another
scheme or a file that is not there is a :class:`PackageError` naming the element,
the value and what to do.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path
from urllib.parse import unquote, urlparse

from slipctl.core.errors import DomainError

#: How deep below each ROS_PACKAGE_PATH folder a package.xml is looked for.
SEARCH_DEPTH = 4
_MARKER = Path("share") / "ament_index" / "resource_index" / "packages"


class PackageError(DomainError, FileNotFoundError):
    """A package or file a URDF names cannot be found; the message names it."""


def _xml_name(package_xml: Path) -> str | None:
    try:
        el = ET.parse(package_xml).getroot().find("name")
    except (OSError, ET.ParseError):
        return None
    return el.text.strip() if el is not None and el.text else None


def _search(root: Path, name: str, depth: int, by_xml: bool) -> Path | None:
    """A folder below ``root`` (``depth`` levels) that is package ``name``: by its
    package.xml's ``<name>`` (``by_xml``) or by its folder name."""
    if not root.is_dir():
        return None
    pkg = root / "package.xml"
    if by_xml and pkg.is_file() and _xml_name(pkg) == name:
        return root
    if not by_xml and root.name == name:
        return root
    if depth <= 0 or (pkg.is_file() and by_xml):    # packages do not nest
        return None
    try:
        children = sorted(c for c in root.iterdir() if c.is_dir()
                          and not c.name.startswith("."))
    except OSError:
        return None
    for child in children:
        found = _search(child, name, depth - 1, by_xml)
        if found is not None:
            return found
    return None


def find_package(name: str, packages: Mapping[str, Path] | None = None,
                 env: Mapping[str, str] | None = None) -> Path | None:
    """The folder of package ``name`` (module docstring: the map, then the ament index
    of ``AMENT_PREFIX_PATH``, then ``ROS_PACKAGE_PATH`` of ``env``, default
    ``os.environ``); None when none has it."""
    if packages and name in packages:
        return Path(packages[name])
    env = os.environ if env is None else env
    for prefix in filter(None, env.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        if (Path(prefix) / _MARKER / name).is_file():
            return Path(prefix) / "share" / name
    roots = [Path(r) for r in env.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if r]
    for by_xml in (True, False):
        for root in roots:
            found = _search(root, name, SEARCH_DEPTH, by_xml)
            if found is not None:
                return found
    return None


def require_package(name: str, packages: Mapping[str, Path] | None = None,
                    env: Mapping[str, str] | None = None, where: str = "URDF") -> Path:
    """:func:`find_package`, or PackageError saying how to give it."""
    found = find_package(name, packages, env)
    if found is None:
        raise PackageError(f"{where}: package {name!r} not found: add it to the rover "
                           "file's packages: map, or set ROS_PACKAGE_PATH")
    return found


def resolve_uri(uri: str, packages: Mapping[str, Path] | None, base_dir: Path | None,
                where: str = "URDF", env: Mapping[str, str] | None = None) -> Path:
    """The file a mesh ``filename`` names (module docstring), checked to exist.

    ``base_dir`` is the URDF's folder (None: a URDF text without one, where a relative
    path is refused).  Raises PackageError naming ``where`` and ``uri``.
    """
    parsed = urlparse(uri)
    if parsed.scheme == "package":
        name, rest = parsed.netloc, unquote(parsed.path).lstrip("/")
        if not name:
            raise PackageError(f"{where} {uri!r} names no package (package://NAME/path)")
        path = require_package(name, packages, env, f"{where} {uri!r}") / rest
    elif parsed.scheme == "file":
        path = Path(unquote(parsed.path))
    elif parsed.scheme and len(parsed.scheme) > 1:        # not a Windows drive letter
        raise PackageError(f"{where} {uri!r}: {parsed.scheme}:// is not read; give a "
                           "package://, file:// URI or a path")
    elif Path(uri).is_absolute():
        path = Path(uri)
    elif base_dir is None:
        raise PackageError(f"{where} {uri!r} is relative to a URDF read from a text (no "
                           "folder): give a package:// or an absolute path")
    else:
        path = base_dir / uri
    path = path.resolve()
    if not path.is_file():
        raise PackageError(f"{where} {uri!r}: no file {path}: check the path"
                           + (" and the package's folder" if parsed.scheme == "package"
                              else ""))
    if not os.access(path, os.R_OK):
        raise PackageError(f"{where} {uri!r}: {path} cannot be read (permissions)")
    return path
