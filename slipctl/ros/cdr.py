"""The fields the nodes use, read straight off serialized messages (raw subscriptions),
and the messages published every control period written straight to their bytes.

rclpy turns every received message into Python objects field by field (~8-40 us a
message); a raw subscription hands over the CDR bytes for ~5 us, and these readers
take the few fields a node needs from them with precompiled ``struct`` unpackers.
Each returns None for bytes in another encoding than little-endian CDR (the
caller then lets rclpy deserialize them) and raises :class:`MessageError` for a
message that is truncated or whose lengths run past its end, so hostile bytes
never reach the core.

Encoding: XCDR1 little-endian, as every ROS 2 RMW writes on little-endian hosts;
offsets are relative to the end of the 4-byte encapsulation header; a sequence of
doubles is aligned to 8 only when it is not empty (as Fast CDR writes it).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from functools import lru_cache
from typing import Any

import numpy as np

from slipctl.core import stamps
from slipctl.core.errors import DomainError

_U32 = struct.Struct("<I").unpack_from
_STAMP = struct.Struct("<iI").unpack_from
_POSE = struct.Struct("<7d").unpack_from
_SIX = struct.Struct("<6d").unpack_from
_DIM_TAIL = struct.Struct("<II").unpack_from

Buffer = bytes | memoryview
#: Bytes of an Odometry after its two frame names: pose, its covariance, twist, its
#: covariance.
_ODOM_TAIL = 56 + 288 + 48 + 288


class MessageError(DomainError):
    """A message is malformed (truncated, wrong length, missing field) or holds
    non-finite values."""


def little_endian_cdr(data: Buffer) -> bool:
    """Whether ``data`` starts with the plain little-endian CDR encapsulation header."""
    return len(data) >= 4 and data[0] == 0 and data[1] == 1


def _string(data: Buffer, off: int) -> tuple[str, int]:
    """The string at body offset ``off`` and the offset after it."""
    off = (off + 3) & ~3
    (n,) = _U32(data, 4 + off)
    start = 4 + off + 4
    if n == 0 or start + n > len(data):
        raise MessageError(f"a string of {n} bytes runs past the end of a {len(data)}-byte "
                       "message")
    try:
        text = bytes(data[start:start + n - 1]).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise MessageError(f"a string is not UTF-8: {exc}") from None
    return text, off + 4 + n


def _string_end(data: Buffer, off: int) -> int:
    """The offset after the string at body offset ``off`` (its text unread)."""
    off = (off + 3) & ~3
    (n,) = _U32(data, 4 + off)
    if 4 + off + 4 + n > len(data):
        raise MessageError(f"a string of {n} bytes runs past the end of a {len(data)}-byte "
                       "message")
    return off + 4 + n


def _doubles(data: Buffer, off: int) -> tuple[tuple[float, ...], int]:
    """The float64 sequence at body offset ``off`` and the offset after it."""
    off = (off + 3) & ~3
    (n,) = _U32(data, 4 + off)
    off += 4
    if n == 0:
        return (), off
    off = (off + 7) & ~7
    if 4 + off + 8 * n > len(data):
        raise MessageError(f"a sequence of {n} doubles runs past the end of a "
                       f"{len(data)}-byte message")
    return struct.unpack_from(f"<{n}d", data, 4 + off), off + 8 * n


def _stamp(data: Buffer) -> int:
    sec, nsec = _STAMP(data, 4)
    return stamps.to_ns(sec, nsec)


def _guard(what: str, data: Buffer, exc: Exception) -> MessageError:
    return MessageError(f"{what}: truncated or malformed message ({len(data)} bytes): {exc}")


def odometry(data: Buffer) -> tuple[int, tuple[float, ...]] | None:
    """nav_msgs/Odometry: ``(stamp [ns], 13 floats: position [m], quaternion (x, y, z,
    w) [-], linear [m/s], angular [rad/s] velocity)``; the covariances are skipped."""
    if not little_endian_cdr(data):
        return None
    try:
        ns = _stamp(data)
        off = _string_end(data, _string_end(data, 8))    # frame_id, child_frame_id
        off = (off + 7) & ~7
        if 4 + off + _ODOM_TAIL > len(data):
            raise MessageError(f"odometry: truncated message ({len(data)} bytes)")
        pose = _POSE(data, 4 + off)
        twist = _SIX(data, 4 + off + 56 + 288)
    except struct.error as exc:
        raise _guard("odometry", data, exc) from None
    return ns, pose + twist


class JointStateReader:
    """sensor_msgs/JointState, the names decoded once while a driver keeps sending
    the same ones (the name bytes are compared, not re-read)."""

    def __init__(self) -> None:
        self._names: tuple[str, ...] = ()
        self._name_bytes = b""
        self._name_at = -1

    def read(self, data: Buffer) -> tuple[tuple[str, ...], tuple[float, ...],
                                          tuple[float, ...], tuple[float, ...], int] | None:
        """``(names, position, velocity, effort, stamp [ns])``; each array empty or as
        long as the message made it (:class:`slipctl.core.inputs.joints.JointHistory`
        checks the lengths)."""
        if not little_endian_cdr(data):
            return None
        try:
            ns = _stamp(data)
            start = (_string_end(data, 8) + 3) & ~3     # after frame_id
            end = start + len(self._name_bytes)
            if start == self._name_at and data[4 + start:4 + end] == self._name_bytes:
                names, off = self._names, end
            else:
                names, off = self._read_names(data, start)
            pos, off = _doubles(data, off)
            vel, off = _doubles(data, off)
            eff, off = _doubles(data, off)
        except struct.error as exc:
            raise _guard("joint state", data, exc) from None
        return names, pos, vel, eff, ns

    def _read_names(self, data: Buffer, start: int) -> tuple[tuple[str, ...], int]:
        (n,) = _U32(data, 4 + start)
        if 4 + start + 4 + 4 * n > len(data):
            raise MessageError(f"joint state: {n} names cannot fit in a {len(data)}-byte message")
        off = start + 4
        names = []
        for _ in range(n):
            name, off = _string(data, off)
            names.append(name)
        self._names = tuple(names)
        self._name_bytes = bytes(data[4 + start:4 + off])
        self._name_at = start
        return self._names, off


def float64_multi_array(data: Buffer) -> tuple[tuple[str, ...], tuple[float, ...]] | None:
    """std_msgs/Float64MultiArray: ``(labels of layout.dim, data)``."""
    if not little_endian_cdr(data):
        return None
    try:
        (n,) = _U32(data, 4)
        if 4 + 4 + 12 * n > len(data):
            raise MessageError(f"float array: {n} dimensions cannot fit in a {len(data)}-byte "
                           "message")
        off = 4
        labels = []
        for _ in range(n):
            label, off = _string(data, off)
            labels.append(label)
            _DIM_TAIL(data, 4 + ((off + 3) & ~3))            # size, stride: unused
            off = ((off + 3) & ~3) + 8
        off = ((off + 3) & ~3) + 4                           # data_offset
        values, _ = _doubles(data, off)
    except struct.error as exc:
        raise _guard("float array", data, exc) from None
    return tuple(labels), values


def twist(data: Buffer) -> tuple[float, ...] | None:
    """geometry_msgs/Twist: ``(linear x, y, z [m/s], angular x, y, z [rad/s])``."""
    if not little_endian_cdr(data):
        return None
    try:
        return _SIX(data, 4)
    except struct.error as exc:
        raise _guard("twist", data, exc) from None


def twist_stamped(data: Buffer) -> tuple[int, tuple[float, ...]] | None:
    """geometry_msgs/TwistStamped: ``(stamp [ns], the six Twist values)``."""
    if not little_endian_cdr(data):
        return None
    try:
        ns = _stamp(data)
        off = (_string_end(data, 8) + 7) & ~7
        return ns, _SIX(data, 4 + off)
    except struct.error as exc:
        raise _guard("twist", data, exc) from None


def pose_stamped(data: Buffer) -> tuple[int, tuple[float, ...]] | None:
    """geometry_msgs/PoseStamped: ``(stamp [ns], position x, y, z [m], orientation x, y,
    z, w [-])``."""
    if not little_endian_cdr(data):
        return None
    try:
        ns = _stamp(data)
        off = (_string_end(data, 8) + 7) & ~7
        return ns, _POSE(data, 4 + off)
    except struct.error as exc:
        raise _guard("pose", data, exc) from None


# ----------------------------------------------------------------------- writers
#
# The other direction, for the topics published every control period: a publisher
# handed the CDR bytes sends them as they are (``Publisher.publish(bytes)``), where
# a message object is first converted field by field (~10-25 us a message: an
# Odometry's two 36-value covariances, a JointState's names).  Each writer gives the
# bytes rclpy's own serialization gives for the same message (test_ros_cdr checks
# them equal), so a subscriber cannot tell the two apart.

ENCAPSULATION = b"\x00\x01\x00\x00"          #: plain little-endian CDR
_PACK_STAMP = struct.Struct("<iI").pack
_PACK_U32 = struct.Struct("<I").pack
_PACK_II = struct.Struct("<II").pack
_PACK_SIX = struct.Struct("<6d").pack
_PACK_POSE = struct.Struct("<7d").pack


class _Block:
    """Bytes of CDR fields from body offset ``off`` on, aligned as CDR aligns them."""

    def __init__(self, off: int) -> None:
        self.off = off
        self.parts: list[bytes] = []

    def align(self, n: int) -> None:
        pad = -self.off % n
        if pad:
            self.parts.append(b"\x00" * pad)
            self.off += pad

    def raw(self, data: bytes) -> None:
        self.parts.append(data)
        self.off += len(data)

    def u32(self, v: int) -> None:
        self.align(4)
        self.raw(_PACK_U32(v))

    def string(self, text: str) -> None:
        data = text.encode("utf-8") + b"\x00"
        self.u32(len(data))
        self.raw(data)

    def bytes(self) -> bytes:
        return b"".join(self.parts)


def f64_bytes(values: Any) -> bytes:
    """Little-endian float64 bytes of a sequence or array of numbers."""
    if isinstance(values, np.ndarray):
        return values.astype("<f8", copy=False).tobytes()
    return _pack_doubles(len(values))(*values)


@lru_cache(maxsize=64)
def _pack_doubles(n: int) -> Any:
    return struct.Struct(f"<{n}d").pack


@lru_cache(maxsize=256)
def _sequence_heads(off: int, counts: tuple[int, ...]) -> tuple[bytes, ...]:
    """For float64 sequences of ``counts`` values one after the other from body offset
    ``off``: the bytes before each one's values (padding, length, padding)."""
    heads = []
    for n in counts:
        b = _Block(off)
        b.u32(n)
        if n:
            b.align(8)
        heads.append(b.bytes())
        off = b.off + 8 * n
    return tuple(heads)


def _stamp_bytes(ns: int) -> bytes:
    return _PACK_STAMP(*stamps.from_ns(ns))


@lru_cache(maxsize=64)
def _frame_block(frame_ids: tuple[str, ...], align: int) -> bytes:
    """The strings after a header's stamp (body offset 8), padded to ``align``."""
    b = _Block(8)
    for f in frame_ids:
        b.string(f)
    b.align(align)
    return b.bytes()


def clock_bytes(ns: int) -> bytes:
    """rosgraph_msgs/Clock at ``ns`` [ns]."""
    return ENCAPSULATION + _stamp_bytes(ns)


def twist_bytes(linear: Sequence[float], angular: Sequence[float]) -> bytes:
    """geometry_msgs/Twist (linear [m/s], angular [rad/s], three values each)."""
    return ENCAPSULATION + _PACK_SIX(*linear, *angular)


def twist_stamped_bytes(ns: int, frame_id: str, linear: Sequence[float],
                        angular: Sequence[float]) -> bytes:
    """geometry_msgs/TwistStamped stamped ``ns`` [ns] in ``frame_id``."""
    return (ENCAPSULATION + _stamp_bytes(ns) + _frame_block((frame_id,), 8)
            + _PACK_SIX(*linear, *angular))


def odometry_bytes(ns: int, frame_id: str, child_frame_id: str, pose: Sequence[float],
                   pose_covariance: bytes, twist: Sequence[float],
                   twist_covariance: bytes) -> bytes:
    """nav_msgs/Odometry: ``pose`` the 7 values position [m], quaternion (x, y, z, w)
    [-]; ``twist`` the 6 values linear [m/s], angular [rad/s]; each covariance as the
    :func:`f64_bytes` of its 36 values."""
    return b"".join((ENCAPSULATION, _stamp_bytes(ns),
                     _frame_block((frame_id, child_frame_id), 8), _PACK_POSE(*pose),
                     pose_covariance, _PACK_SIX(*twist), twist_covariance))


@lru_cache(maxsize=16)
def _names_block(frame_id: str, names: tuple[str, ...]) -> tuple[bytes, int]:
    """A JointState's frame id and names (from body offset 8) and the offset after."""
    b = _Block(8)
    b.string(frame_id)
    b.u32(len(names))
    for name in names:
        b.string(name)
    return b.bytes(), b.off


def joint_state_bytes(ns: int, frame_id: str, names: tuple[str, ...], position: Any,
                      velocity: Any, effort: Any) -> bytes:
    """sensor_msgs/JointState stamped ``ns`` [ns]; the three arrays as numbers
    (position [rad or m], velocity, effort), each empty or one per name."""
    head, off = _names_block(frame_id, names)
    data = [f64_bytes(v) for v in (position, velocity, effort)]
    h = _sequence_heads(off, tuple(len(d) // 8 for d in data))
    return b"".join((ENCAPSULATION, _stamp_bytes(ns), head, h[0], data[0], h[1], data[1],
                     h[2], data[2]))


@lru_cache(maxsize=64)
def _layout_block(dims: tuple[tuple[str, int, int], ...]) -> tuple[bytes, int]:
    """A MultiArrayLayout (``dims`` of (label, size, stride), data_offset 0) from body
    offset 0, and the offset after it (remembered: most layouts repeat)."""
    return _layout(dims)


def _layout(dims: tuple[tuple[str, int, int], ...]) -> tuple[bytes, int]:
    parts, off = [_PACK_U32(len(dims))], 4
    for label, size, stride in dims:
        text = label.encode("utf-8") + b"\x00"
        pad = -(off + 4 + len(text)) % 4
        parts += (_PACK_U32(len(text)), text, b"\x00" * pad, _PACK_II(size, stride))
        off += 4 + len(text) + pad + 8
    parts.append(_PACK_U32(0))                       # data_offset
    return b"".join(parts), off + 4


def float64_multi_array_bytes(dims: tuple[tuple[str, int, int], ...], data: Any,
                              once: bool = False) -> bytes:
    """std_msgs/Float64MultiArray with layout ``dims`` ((label, size, stride) each,
    data_offset 0) and ``data``; ``once``: a layout that will not repeat (a lockstep
    command's tag), not remembered."""
    head, off = _layout(dims) if once else _layout_block(dims)
    values = f64_bytes(data)
    return b"".join((ENCAPSULATION, head, _sequence_heads(off, (len(values) // 8,))[0],
                     values))
