"""Full ``ros2msg`` message definitions, read from the installed ``.msg`` files.

rosbag2 stores, per schema, the "complete message definition": the root type's
``.msg`` text, then every type it depends on (recursively, each once), each after
a line of 80 ``=`` and a ``MSG: pkg/Type`` line.  Dependencies are visited in
sorted order of their names as written in the ``.msg`` file (``std_msgs/Header``;
a bare ``Point`` means the referring package), depth first.  This module builds
the same text from the ``share/<pkg>/msg`` folders of ``AMENT_PREFIX_PATH`` and
``sys.prefix`` (the PyPI ROS wheels install there), so bags written here carry
byte-identical schemas to ``ros2 bag record``'s.

The type hash (``RIHS01_...``, REP 2011) is read from the ``.json`` type
description installed beside each ``.msg`` file when present.
"""

from __future__ import annotations

import json
import os
import re
import sys
from functools import lru_cache
from pathlib import Path

SEPARATOR = "=" * 80

PRIMITIVES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring"})

# first token of a line, optionally with an array suffix, then whitespace
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_TYPE_NAME = re.compile(r"^([A-Za-z][A-Za-z0-9_]*)/(?:([A-Za-z][A-Za-z0-9_]*)/)?"
                        r"([A-Za-z][A-Za-z0-9_]*)$")


class MessageDefinitionError(LookupError):
    """A message type's definition cannot be found or its name is not understood."""


def split_type(type_name: str) -> tuple[str, str, str]:
    """``pkg/msg/Type`` or ``pkg/Type`` -> ``(pkg, namespace, Type)`` (namespace default msg).

    Raises MessageDefinitionError for any other form.
    """
    m = _TYPE_NAME.match(type_name)
    if not m:
        raise MessageDefinitionError(f"message type name {type_name!r} is not pkg/msg/Type")
    return m.group(1), m.group(2) or "msg", m.group(3)


def normalize_type(type_name: str) -> str:
    """``pkg/Type`` or ``pkg/msg/Type`` -> ``pkg/msg/Type``."""
    pkg, ns, name = split_type(type_name)
    return f"{pkg}/{ns}/{name}"


def share_prefixes() -> list[Path]:
    """Install prefixes searched for ``share/<pkg>/msg`` (AMENT_PREFIX_PATH, then sys.prefix)."""
    out = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    out.append(Path(sys.prefix))
    return out


def _find(pkg: str, ns: str, name: str, ext: str) -> Path | None:
    for prefix in share_prefixes():
        p = prefix / "share" / pkg / ns / (name + ext)
        if p.is_file():
            return p
    return None


@lru_cache(maxsize=256)
def msg_text(type_name: str) -> str:
    """The raw ``.msg`` file text of a type (``pkg/Type`` or ``pkg/msg/Type``).

    Raises MessageDefinitionError if no prefix holds it.
    """
    pkg, ns, name = split_type(type_name)
    path = _find(pkg, ns, name, ".msg")
    if path is None:
        raise MessageDefinitionError(
            f"no .msg definition for {type_name!r} under "
            + ", ".join(str(p / "share" / pkg / ns) for p in share_prefixes()))
    return path.read_text()


def dependencies(text: str, package: str) -> list[str]:
    """Non-primitive field types of a ``.msg`` text, sorted, as written (bare -> package/)."""
    deps: set[str] = set()
    for m in _FIELD_TYPE.finditer(text):
        t = m.group(1)
        if t in PRIMITIVES:
            continue
        deps.add(t if "/" in t else f"{package}/{t}")
    return sorted(deps)


@lru_cache(maxsize=256)
def full_definition(type_name: str) -> str:
    """The complete ``ros2msg`` definition of ``type_name`` as rosbag2 writes it.

    Raises MessageDefinitionError when a type (the root or a dependency) is missing.
    """
    seen: set[str] = set()

    def walk(name: str, depth: int) -> str:
        if depth <= 0:
            raise MessageDefinitionError(f"definition of {type_name!r} nests too deeply")
        text = msg_text(name)
        out = text
        for dep in dependencies(text, split_type(name)[0]):
            if dep not in seen:
                seen.add(dep)
                out += f"\n{SEPARATOR}\nMSG: {dep}\n" + walk(dep, depth - 1)
        return out

    return walk(type_name, 50)


@lru_cache(maxsize=256)
def type_hash(type_name: str) -> str:
    """The REP 2011 type hash (``RIHS01_<hex>``) from the installed ``.json``, or ``""``."""
    try:
        pkg, ns, name = split_type(type_name)
    except MessageDefinitionError:
        return ""
    path = _find(pkg, ns, name, ".json")
    if path is None:
        return ""
    try:
        doc = json.loads(path.read_text())
        full = f"{pkg}/{ns}/{name}"
        for entry in doc.get("type_hashes", []):
            if entry.get("type_name") == full:
                return str(entry.get("hash_string", ""))
    except (OSError, ValueError, AttributeError):
        return ""
    return ""
