"""``tf2_msgs/msg/TFMessage`` without the tf2_msgs package: definition, type hash, CDR.

No tf2_msgs wheel exists on PyPI, so rclpy cannot serialize the message.  This
module writes what the real package produces, byte for byte:

* the ``.msg`` text (``geometry_msgs/TransformStamped[] transforms``) and the complete
  ``ros2msg`` definition rosbag2 stores (the root text, then the dependencies, built
  by :mod:`slipctl.bag.decoding.msgdefs` from the installed geometry_msgs / std_msgs files);
* the REP 2011 type hash (``RIHS01_...``), computed from the installed type
  description of ``geometry_msgs/msg/TransformStamped`` by the algorithm of
  rosidl_generator_type_description (JSON with ``", "`` / ``": "`` separators, default
  values removed, SHA-256);
* the CDR (XCDR1, little endian, as Fast DDS writes it): 4-byte encapsulation header
  ``00 01 00 00``, then ``uint32`` count and per transform ``int32 sec``, ``uint32
  nanosec``, two strings (``uint32`` length including the NUL, bytes, NUL), seven
  ``float64`` aligned to 8 bytes from the start of the payload.

The tests check all three against rosbags' own tf2_msgs types and mcap_ros2.  There is
no decoder here: a TFMessage is read back, from a bag or a socket, by the bag tools' one
schema-driven decoder (:func:`slipctl.bag.decoding.decode.decoder_for` with
:func:`definition`).
"""

from __future__ import annotations

import hashlib
import json
import math
import struct
from collections.abc import Sequence
from copy import deepcopy
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from slipctl.bag.decoding import msgdefs
from slipctl.core import stamps
from slipctl.core.errors import DomainError

TYPE_NAME = "tf2_msgs/msg/TFMessage"
#: The ``.msg`` file of tf2_msgs (ROS 2 geometry2), verbatim.
MSG_TEXT = "geometry_msgs/TransformStamped[] transforms\n"
_ELEMENT = "geometry_msgs/msg/TransformStamped"
#: rosidl FIELD_TYPE_NESTED_TYPE_UNBOUNDED_SEQUENCE
_NESTED_UNBOUNDED_SEQUENCE = 145
_HEADER = b"\x00\x01\x00\x00"
_DOUBLES = struct.Struct("<7d")


class TFCodecError(DomainError):
    """A TFMessage cannot be encoded: a non-finite value, a bad frame name or stamp."""


@dataclass(frozen=True)
class Transform:
    """One geometry_msgs/TransformStamped.

    Attributes
    ----------
    parent : header.frame_id.
    child : child_frame_id.
    stamp_ns : header.stamp [ns] (>= 0).
    translation : child origin in the parent frame [m].
    rotation : child orientation in the parent frame, quaternion (x, y, z, w) [-].
    """

    parent: str
    child: str
    stamp_ns: int
    translation: tuple[float, float, float]
    rotation: tuple[float, float, float, float]


def definition() -> str:
    """The complete ``ros2msg`` definition of tf2_msgs/msg/TFMessage, as rosbag2 writes it.

    Raises :class:`slipctl.bag.decoding.msgdefs.MessageDefinitionError` when geometry_msgs is
    not installed.
    """
    return (MSG_TEXT + f"\n{msgdefs.SEPARATOR}\nMSG: geometry_msgs/TransformStamped\n"
            + msgdefs.full_definition(_ELEMENT))


def rihs01(type_description: dict[str, Any]) -> str:
    """REP 2011 hash ``RIHS01_<sha256>`` of a serialized type description.

    ``type_description``: ``{"type_description": {...}, "referenced_type_descriptions":
    [...]}`` as in the ``type_description_msg`` of the installed ``.json`` files.
    """
    d = deepcopy(type_description)
    for td in [d["type_description"], *d["referenced_type_descriptions"]]:
        for f in td["fields"]:
            f.pop("default_value", None)
    text = json.dumps(d, skipkeys=False, ensure_ascii=True, check_circular=True,
                      allow_nan=False, indent=None, separators=(", ", ": "), sort_keys=False)
    return "RIHS01_" + hashlib.sha256(text.encode("utf-8")).hexdigest()


def _installed_description(type_name: str) -> dict[str, Any]:
    pkg, ns, name = msgdefs.split_type(type_name)
    for prefix in msgdefs.share_prefixes():
        p = prefix / "share" / pkg / ns / f"{name}.json"
        if p.is_file():
            doc: dict[str, Any] = json.loads(p.read_text())["type_description_msg"]
            return doc
    raise msgdefs.MessageDefinitionError(f"no type description .json for {type_name}")


@lru_cache(maxsize=1)
def type_hash() -> str:
    """The RIHS01 type hash of tf2_msgs/msg/TFMessage (from the installed geometry_msgs)."""
    element = _installed_description(_ELEMENT)
    refs = {td["type_name"]: td for td in element["referenced_type_descriptions"]}
    refs[_ELEMENT] = element["type_description"]
    desc = {
        "type_description": {"type_name": TYPE_NAME, "fields": [{
            "name": "transforms",
            "type": {"type_id": _NESTED_UNBOUNDED_SEQUENCE, "capacity": 0,
                     "string_capacity": 0, "nested_type_name": _ELEMENT},
            "default_value": ""}]},
        "referenced_type_descriptions": [refs[k] for k in sorted(refs)]}
    return rihs01(desc)


def _pad(buf: bytearray, n: int) -> None:
    buf.extend(b"\x00" * ((-(len(buf) - 4)) % n))


def _string(buf: bytearray, text: str) -> None:
    raw = text.encode("utf-8")
    if b"\x00" in raw:
        raise TFCodecError(f"frame name {text!r} contains a NUL byte")
    _pad(buf, 4)
    buf += struct.pack("<I", len(raw) + 1) + raw + b"\x00"


def encode(transforms: Sequence[Transform]) -> bytes:
    """CDR bytes of a TFMessage holding ``transforms`` (with encapsulation header).

    Raises TFCodecError for a non-finite value or a negative / too large stamp.
    """
    buf = bytearray(_HEADER)
    buf += struct.pack("<I", len(transforms))
    for t in transforms:
        values = (*t.translation, *t.rotation)
        if len(values) != 7 or not all(math.isfinite(v) for v in values):
            raise TFCodecError(f"transform {t.parent} -> {t.child}: values {values} are "
                               "not 7 finite numbers")
        sec, nsec = stamps.from_ns(t.stamp_ns)
        if not 0 <= sec < 2 ** 31:
            raise TFCodecError(f"transform {t.parent} -> {t.child}: stamp {t.stamp_ns} ns "
                               "is outside [0, 2^31) s")
        _pad(buf, 4)
        buf += struct.pack("<iI", sec, nsec)
        _string(buf, t.parent)
        _string(buf, t.child)
        _pad(buf, 8)
        buf += _DOUBLES.pack(*values)
    return bytes(buf)
