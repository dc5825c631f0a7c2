"""A rover file's URDF text: read, or expanded in place from a xacro (pure; no rclpy).

``urdf: my_rover.urdf.xacro`` (a name ending in ``.xacro``) is expanded with the
``xacro`` package of PyPI, with the rover file's ``xacro_args: {name: value}`` as its
``name:=value`` arguments, as ``xacro FILE name:=value`` and robot_state_publisher
launch files do.  ``$(find pkg)`` (and ``find('pkg')`` in ``${...}``) resolve through
:func:`slipctl.core.rover.packages.require_package` (the rover file's ``packages:``
map, then the ament index, then ROS_PACKAGE_PATH) rather than ``ament_index_python``,
which the PyPI environment lacks; ``package://`` URIs in the output are left for the
mesh resolution (:mod:`slipctl.core.rover.meshes`).  Any xacro error is one line
naming the file (:class:`XacroError`, a RoverFileError).
"""

from __future__ import annotations

import threading
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from slipctl.core.rover.file_options import RoverFileError
from slipctl.core.rover.packages import PackageError, require_package

#: The xacro package keeps its state in module globals: one expansion at a time.
_LOCK = threading.Lock()


class XacroError(RoverFileError):
    """A rover file's URDF or xacro cannot be read or expanded; the message names the
    file and the reason."""


def xacro_args_option(where: str, v: Any) -> dict[str, str]:
    """The rover file's ``xacro_args: {name: value}`` as xacro's string arguments
    (booleans as ``true``/``false``); XacroError naming the key otherwise."""
    if v is None:
        return {}
    if not isinstance(v, Mapping) or not all(
            isinstance(k, str) and k and isinstance(x, str | int | float | bool)
            for k, x in v.items()):
        raise XacroError(f"{where}: 'xacro_args' = {v!r} must map argument names to "
                         "strings or numbers")
    return {k: (str(x).lower() if isinstance(x, bool) else str(x)) for k, x in v.items()}


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def expand_xacro(path: Path, args: Mapping[str, str] | None = None,
                 packages: Mapping[str, Path] | None = None, where: str = "xacro",
                 env: Mapping[str, str] | None = None) -> str:
    """The URDF text of the xacro file ``path`` with arguments ``args``, ``$(find)``
    through ``packages`` (module docstring).  Raises XacroError or PackageError
    naming ``where`` and the file."""
    try:
        import xacro
        from xacro import substitution_args as sa
    except ImportError:
        raise XacroError(f"{where}: {path} is a xacro file and the xacro package is not "
                         "installed (pip install -r requirements.txt)") from None
    missing: list[PackageError] = []

    def find(pkg: str) -> str:
        try:
            return str(require_package(pkg, packages, env, f"{where}: xacro {path}: "
                                       f"$(find {pkg})"))
        except PackageError as exc:
            missing.append(exc)
            raise

    with _LOCK:
        saved = sa._eval_find, sa._eval_dict.get("find")
        sa._eval_find = find        # what $(find) calls; _eval_dict: find() in ${...}
        sa._eval_dict["find"] = find
        try:
            doc = xacro.process_file(str(path), mappings=dict(args or {}))
            return str(doc.toprettyxml(indent="  "))
        except Exception as exc:        # xacro runs the file's ${...} Python: any error
            if missing:
                raise missing[0] from None
            stack = [str(f) for f in (getattr(xacro, "filestack", None) or []) if f]
            inner = f" (in {stack[-1]})" if stack and stack[-1] != str(path) else ""
            raise XacroError(f"{where}: xacro {path}{inner}: {_one_line(exc)}") from None
        finally:
            sa._eval_find, sa._eval_dict["find"] = saved[0], saved[1]


def read_urdf(path: Path, xacro_args: Any = None,
              packages: Mapping[str, Path] | None = None, where: str = "rover file",
              env: Mapping[str, str] | None = None) -> str:
    """The URDF text of ``path``: the file itself, or its expansion when its name ends
    in ``.xacro`` (with ``xacro_args``, the rover file's value).  Raises XacroError
    (DomainError) naming ``where`` and the file."""
    args = xacro_args_option(where, xacro_args)
    if path.suffix != ".xacro":
        if xacro_args is not None:
            raise XacroError(f"{where}: 'xacro_args' given but urdf {path} is not a "
                             ".xacro file")
        try:
            return path.read_text()
        except OSError as exc:
            raise XacroError(f"{where}: urdf {path}: {exc.strerror or exc}") from None
    if not path.is_file():
        raise XacroError(f"{where}: urdf {path}: No such file or directory")
    return expand_xacro(path, args, packages, where, env)
