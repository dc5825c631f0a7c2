"""The fields the nodes use, read straight off serialized messages (raw subscriptions).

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
