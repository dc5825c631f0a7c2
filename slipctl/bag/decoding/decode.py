"""CDR decoding of ROS 2 messages from their ``ros2msg`` schema text (no rclpy).

:func:`decoder_for` parses a complete definition (as stored in MCAP schemas) and
generates one Python function per message type: primitives are read with
precompiled ``struct`` unpackers, primitive arrays as numpy views, so decoding a
JointState or an Odometry costs a few microseconds.  Decoded messages are plain
``dict``s (field name -> value; nested messages are dicts, primitive arrays are
numpy arrays, string arrays and message arrays are lists).

:func:`flatten` turns a decoded message into ``{"a.b[2].c": float}`` numeric
columns, for CSV export and the metric computations.

Encoding: XCDR1 (CDR) little-endian, the encoding every ROS 2 RMW writes on
little-endian hosts; alignment is relative to the end of the 4-byte
encapsulation header, arrays are aligned only when non-empty (as Fast CDR).
"""

from __future__ import annotations

import re
import struct
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from slipctl.bag.decoding.msgdefs import SEPARATOR
from slipctl.core import stamps
from slipctl.core.errors import DomainError

Decoded = dict[str, Any]


class DecodeError(DomainError):
    """A message or a schema cannot be decoded."""


# primitive -> (struct code, size); char is uint8 in ROS 2, byte too
_PRIM: dict[str, tuple[str, int]] = {
    "bool": ("?", 1), "byte": ("B", 1), "char": ("B", 1), "int8": ("b", 1), "uint8": ("B", 1),
    "int16": ("h", 2), "uint16": ("H", 2), "int32": ("i", 4), "uint32": ("I", 4),
    "int64": ("q", 8), "uint64": ("Q", 8), "float32": ("f", 4), "float64": ("d", 8),
}
_TYPE_TOKEN = re.compile(r"^([A-Za-z][A-Za-z0-9_/]*)(?:<=(\d+))?(?:\[(<=)?(\d*)\])?$")


@dataclass(frozen=True)
class Field:
    """One field of a message: ``kind`` is ``prim``, ``string`` or ``msg``.

    ``array``: None (scalar), -1 (sequence, length-prefixed) or N (fixed length).
    """

    name: str
    kind: str
    base: str
    array: int | None


def _resolve(base: str, package: str) -> str:
    if base in _PRIM or base in ("string", "wstring"):
        return base
    parts = base.split("/")
    if len(parts) == 1:
        return f"{package}/msg/{parts[0]}"
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    return base


def parse_msg(text: str, package: str) -> list[Field]:
    """The fields of one ``.msg`` text (constants and comments skipped)."""
    fields: list[Field] = []
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split(None, 1)
        if len(parts) < 2:
            raise DecodeError(f"bad field line {raw!r}")
        type_tok, rest = parts
        if re.match(r"^[A-Za-z0-9_]+\s*=", rest):
            continue  # constant
        name = rest.split(None, 1)[0]
        m = _TYPE_TOKEN.match(type_tok)
        if not m:
            raise DecodeError(f"bad field type {type_tok!r} in {raw!r}")
        base = _resolve(m.group(1), package)
        if m.group(4) is None and "[" not in type_tok:
            array = None
        elif m.group(3) or m.group(4) == "":
            array = -1
        else:
            array = int(m.group(4))
        kind = "prim" if base in _PRIM else "string" if base in ("string", "wstring") else "msg"
        if base == "wstring":
            raise DecodeError(f"wstring field {name!r} is not supported")
        fields.append(Field(name, kind, base, array))
    return fields


def parse_definition(type_name: str, text: str) -> dict[str, list[Field]]:
    """All types of a complete ``ros2msg`` definition: type name -> fields."""
    root = _resolve(type_name, type_name.split("/", maxsplit=1)[0])
    types: dict[str, list[Field]] = {}
    sections = re.split(r"(?m)^" + SEPARATOR + r"\s*$", text)
    for i, sec in enumerate(sections):
        name = root
        body = sec
        if i > 0:
            body = sec.lstrip("\r\n")
            header, _, body = body.partition("\n")
            if not header.startswith("MSG: "):
                raise DecodeError(f"section {i} of {type_name} lacks a 'MSG: ' header")
            name = _resolve(header[5:].strip(), "")
        types[name] = parse_msg(body, name.split("/")[0])
    return types


class _Gen:
    """Generates the source of the decoding functions of one schema."""

    def __init__(self, types: dict[str, list[Field]]) -> None:
        self.types = types
        self.names: dict[str, str] = {}
        self.lines: list[str] = []
        self.env: dict[str, Any] = {"np": np, "_str": _read_string, "DecodeError": DecodeError}

    def decoder_name(self, type_name: str) -> str:
        if type_name in self.names:
            return self.names[type_name]
        if type_name not in self.types:
            raise DecodeError(f"definition of {type_name!r} missing from the schema")
        fname = "d_" + re.sub(r"\W", "_", type_name)
        self.names[type_name] = fname
        body: list[str] = []
        fields = self.types[type_name]
        if not fields:  # empty message: one placeholder uint8
            body.append("    p += 1")
        for f in fields:
            body.extend(self.field(f))
        out = ", ".join(f"{f.name!r}: v_{f.name}" for f in fields)
        self.lines.append(f"def {fname}(b, p):")
        self.lines.extend(body)
        self.lines.append(f"    return {{{out}}}, p")
        return fname

    def field(self, f: Field) -> list[str]:
        v = f"v_{f.name}"
        if f.kind == "prim":
            code, size = _PRIM[f.base]
            st = f"S_{f.base}"
            self.env[st] = struct.Struct("<" + code).unpack_from
            align = [f"    p = (p + {size - 1}) & {-size}"] if size > 1 else []
            if f.array is None:
                return [*align, f"    {v}, = {st}(b, p)", f"    p += {size}"]
            dt = f"T_{f.base}"
            self.env[dt] = np.dtype("<" + code)
            lines = []
            if f.array < 0:
                lines += ["    p = (p + 3) & -4", "    n, = S_I(b, p)", "    p += 4"]
                self.env["S_I"] = struct.Struct("<I").unpack_from
            else:
                lines += [f"    n = {f.array}"]
            lines += ["    if n:"] + ["    " + a for a in align]
            lines += [f"        {v} = np.frombuffer(b, {dt}, n, p)",
                      f"        p += n * {size}",
                      "    else:",
                      f"        {v} = np.empty(0, {dt})"]
            return lines
        if f.kind == "string":
            if f.array is None:
                return [f"    {v}, p = _str(b, p)"]
            return self.loop(f, v, "_str")
        sub = self.decoder_name(f.base)
        if f.array is None:
            return [f"    {v}, p = {sub}(b, p)"]
        return self.loop(f, v, sub)

    def loop(self, f: Field, v: str, reader: str) -> list[str]:
        self.env["S_I"] = struct.Struct("<I").unpack_from
        head = (["    p = (p + 3) & -4", "    n, = S_I(b, p)", "    p += 4"]
                if f.array is not None and f.array < 0 else [f"    n = {f.array}"])
        return [*head, f"    {v} = []",
                "    for _ in range(n):",
                f"        x, p = {reader}(b, p)",
                f"        {v}.append(x)"]


_U32 = struct.Struct("<I").unpack_from


def _read_string(b: memoryview, p: int) -> tuple[str, int]:
    p = (p + 3) & -4
    (n,) = _U32(b, p)
    p += 4
    if n > len(b) - p:
        raise DecodeError(f"string length {n} runs past the message end")
    s = bytes(b[p:p + n - 1]).decode("utf-8", "replace") if n > 1 else ""
    return s, p + n


def decoder_for(type_name: str, definition: str) -> Callable[[bytes], Decoded]:
    """A function decoding CDR bytes of ``type_name`` given its complete definition.

    Raises DecodeError if the schema cannot be parsed; the returned function raises
    DecodeError for malformed data.
    """
    types = parse_definition(type_name, definition)
    gen = _Gen(types)
    root = gen.decoder_name(_resolve(type_name, type_name.split("/", maxsplit=1)[0]))
    src = "\n".join(gen.lines)
    env = gen.env
    exec(compile(src, f"<cdr {type_name}>", "exec"), env)  # generated from the schema above
    fn = env[root]

    def decode(data: bytes) -> Decoded:
        if len(data) < 4:
            raise DecodeError(f"{type_name}: {len(data)} bytes is too short for CDR")
        if data[1] not in (1, 3):  # CDR_LE, PL_CDR_LE
            raise DecodeError(f"{type_name}: encapsulation {bytes(data[:2]).hex()} "
                              "is not little-endian CDR")
        try:
            msg, _ = fn(memoryview(data)[4:], 0)
        except (struct.error, ValueError, IndexError) as exc:
            raise DecodeError(f"{type_name}: malformed message ({exc})") from None
        return msg

    return decode


def flatten(msg: Any, prefix: str = "") -> dict[str, float]:
    """Numeric leaves of a decoded message: ``{"pose.pose.position.x": 1.0, "effort[2]": ..}``.

    Strings are skipped; booleans and integers become floats.
    """
    out: dict[str, float] = {}
    for key, value in _leaves(msg, prefix):
        out[key] = value
    return out


def _leaves(obj: Any, prefix: str) -> Iterator[tuple[str, float]]:
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _leaves(v, f"{prefix}.{k}" if prefix else k)
    elif isinstance(obj, np.ndarray):
        for i, x in enumerate(obj.tolist()):
            yield f"{prefix}[{i}]", float(x)
    elif isinstance(obj, list):
        for i, x in enumerate(obj):
            yield from _leaves(x, f"{prefix}[{i}]")
    elif isinstance(obj, bool | int | float):
        yield prefix, float(obj)


def stamp_ns(msg: Decoded) -> int | None:
    """``header.stamp`` of a decoded message [ns], or None if it has none."""
    h = msg.get("header")
    if isinstance(h, dict) and isinstance(h.get("stamp"), dict):
        return stamps.to_ns(h["stamp"]["sec"], h["stamp"]["nanosec"])
    return None


def stamp_seconds(msg: Decoded) -> float | None:
    """``header.stamp`` of a decoded message [s], or None if it has none."""
    ns = stamp_ns(msg)
    return None if ns is None else stamps.seconds(ns)
