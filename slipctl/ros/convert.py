"""Message <-> value conversions, one per message kind (no maths beyond unpacking).

Every reader checks shape, finiteness and plausibility (:mod:`slipctl.core.inputs.plausibility`)
and raises a :class:`~slipctl.core.errors.DomainError` (:class:`MessageError` or
:class:`~slipctl.core.inputs.plausibility.ImplausibleInputError`) naming the bad content, so no
malformed or absurd message reaches the core; nodes catch it, log it (throttled)
and drop the message.  The writers build the standard messages the nodes publish,
including the two encodings of our own: the inverse kinematics' wheel targets
(:func:`encode_targets` / :func:`decode_targets`) and the lockstep tag of a wheel
command (:func:`encode_command` / :func:`command_tag`), see docs/interfaces.md.
"""

from __future__ import annotations

import array
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from numpy.typing import NDArray
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from slipctl.core import stamps
from slipctl.core.control.modes import TargetSet
from slipctl.core.errors import DomainError
from slipctl.core.inputs.odometry import OdomSample, check_motion
from slipctl.core.inputs.plausibility import InputLimits, check_components
from slipctl.core.kinematics.rotations import (
    QUATERNION_NORM_TOLERANCE,
    quat_matrix_into,
    unit_quaternion,
)
from slipctl.core.validation import all_finite
from slipctl.ros import cdr
from slipctl.ros.cdr import MessageError
from slipctl.ros.inprocess import handed

FloatArray = NDArray[np.float64]


# ----------------------------------------------------------------------- stamps


def stamp_ns(stamp: Time) -> int:
    """A builtin_interfaces/Time (a header stamp) in integer nanoseconds."""
    return stamps.to_ns(stamp.sec, stamp.nanosec)


def stamp_seconds(stamp: Time) -> float:
    """A builtin_interfaces/Time (a header stamp) in seconds [s]: ``stamp_ns * 1e-9``,
    the one conversion, so stamps of different messages compare exactly."""
    return stamps.seconds(stamps.to_ns(stamp.sec, stamp.nanosec))


def time_from_ns(ns: int) -> Time:
    """builtin_interfaces/Time of ``ns`` nanoseconds (>= 0)."""
    sec, nanosec = stamps.from_ns(ns)
    return Time(sec=sec, nanosec=nanosec)


# ----------------------------------------------------------------------- odometry


def odometry_values(data: bytes | memoryview) -> tuple[int, tuple[float, ...]] | None:
    """``(stamp [ns], 13 floats: position, quaternion, linear, angular)`` straight from a
    serialized little-endian nav_msgs/Odometry (~2 us against ~40 us for rclpy's
    deserialization), or None for another encoding; MessageError when truncated."""
    return cdr.odometry(data)


def odometry(msg: Odometry | bytes) -> OdomSample:
    """Unpack an Odometry message (a message object, or its serialized bytes from a raw
    subscription); the plausibility checks are the intake's
    (:class:`slipctl.core.inputs.odometry.OdometryIntake`).

    Raises MessageError: non-finite content, an orientation that is not a unit
    quaternion, a truncated message.
    """
    if isinstance(msg, bytes):
        return _odometry_sample(msg)                    # one decode for all the nodes
    if isinstance(msg, memoryview):
        msg = bytes(msg)
    return _sample(*_odometry_unpacked(msg))


def _sample(ns: int, vals: tuple[float, ...], unit: tuple[float, float, float, float],
            R: FloatArray) -> OdomSample:
    return OdomSample(position=vals[0:3], quaternion=unit, R=R,  # type: ignore[arg-type]
                      v_body=vals[7:10], w_body=vals[10:13],  # type: ignore[arg-type]
                      stamp=ns * 1e-9, stamp_ns=ns)


def odom_sample(msg: Odometry | bytes, limits: InputLimits) -> OdomSample:
    """:func:`odometry`, checked against ``limits``
    (:func:`slipctl.core.inputs.odometry.check_motion`).

    Raises MessageError (non-finite content, an orientation that is not a unit
    quaternion, a truncated message) or ImplausibleInputError (position or twist
    beyond ``limits``).
    """
    sample = odometry(msg)
    check_motion(sample, limits)
    return sample


_Unpacked = tuple[int, tuple[float, ...], tuple[float, float, float, float], FloatArray]


@lru_cache(maxsize=8)
def _odometry_sample(data: bytes) -> OdomSample:
    """The :class:`OdomSample` of serialized bytes, remembered: every node of a process
    gets its own copy of each /odom message, equal bytes decode once and share one
    sample (frozen; its rotation matrix is read-only)."""
    return _sample(*_odometry_unpacked(data))


def _odometry_unpacked(msg: Odometry | bytes) -> _Unpacked:
    """``(stamp [ns], the 13 values of odometry_values, unit quaternion, R)``; raises
    MessageError for non-finite content, an orientation that is not a unit quaternion
    or a truncated message."""
    got = odometry_values(msg) if isinstance(msg, bytes) else None
    if got is None:
        if isinstance(msg, bytes):
            msg = deserialize_message(msg, Odometry)
        assert isinstance(msg, Odometry)
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        v, w = msg.twist.twist.linear, msg.twist.twist.angular
        got = (stamp_ns(msg.header.stamp),
               (p.x, p.y, p.z, q.x, q.y, q.z, q.w, v.x, v.y, v.z, w.x, w.y, w.z))
    ns, vals = got
    if not all(map(math.isfinite, vals)):
        raise MessageError(f"odometry is not finite: position {vals[0:3]}, orientation "
                           f"{vals[3:7]}, twist {vals[7:10]} {vals[10:13]}")
    try:
        unit = unit_quaternion(vals[3], vals[4], vals[5], vals[6],
                               tolerance=QUATERNION_NORM_TOLERANCE)
    except DomainError as exc:
        raise MessageError(f"odometry orientation: {exc}") from None
    R = np.empty((3, 3))
    quat_matrix_into(*unit, R)
    R.setflags(write=False)
    return ns, vals, unit, R


# ----------------------------------------------------------------------- body commands


def twist_values(msg: Twist | bytes, limits: InputLimits, what: str = "/cmd_vel"
                 ) -> tuple[float, float]:
    """``(linear.x [m/s], angular.z [rad/s])`` of a Twist (or its serialized bytes),
    checked against ``limits``.

    The other components are ignored (a rover command).  Raises MessageError if
    non-finite or truncated, ImplausibleInputError beyond ``max_body_speed`` /
    ``max_body_rate``.
    """
    if isinstance(msg, bytes | memoryview):
        raw = cdr.twist(msg)
        if raw is None:
            msg = deserialize_message(bytes(msg), Twist)
        else:
            return _twist_checked(raw[0], raw[5], limits, what)
    assert isinstance(msg, Twist)
    return _twist_checked(float(msg.linear.x), float(msg.angular.z), limits, what)


def _twist_checked(v: float, w: float, limits: InputLimits, what: str
                   ) -> tuple[float, float]:
    if not (math.isfinite(v) and math.isfinite(w)):
        raise MessageError(f"{what} is not finite: linear.x = {v!r}, angular.z = {w!r}")
    check_components(f"{what} linear.x", (v,), limits.max_body_speed, "m/s")
    check_components(f"{what} angular.z", (w,), limits.max_body_rate, "rad/s")
    return v, w


def make_twist(v: float, yaw_rate: float, out: Twist | None = None) -> Twist:
    """A Twist with linear.x = v [m/s] and angular.z = yaw_rate [rad/s] (``out``: a
    message to refill; ``publish`` serializes at once, so one per publisher is safe)."""
    msg = out or Twist()
    msg.linear.x = float(v)
    msg.angular.z = float(yaw_rate)
    return msg


def twist_bytes(v: float, yaw_rate: float) -> bytes:
    """:func:`make_twist` serialized (:mod:`slipctl.ros.cdr`): what the nodes publish."""
    return cdr.twist_bytes((float(v), 0.0, 0.0), (0.0, 0.0, float(yaw_rate)))


def twist_stamped_bytes(v: float, yaw_rate: float, stamp_ns_: int,
                        frame_id: str = "base_link") -> bytes:
    """:func:`make_twist_stamped` serialized: what the nodes publish."""
    return cdr.twist_stamped_bytes(stamp_ns_, frame_id, (float(v), 0.0, 0.0),
                                   (0.0, 0.0, float(yaw_rate)))


def handed_twist_stamped(publisher: Any, v: float, yaw_rate: float, stamp_ns_: int) -> Any:
    """What the compensator gives ``publisher.publish``: :func:`twist_stamped_bytes`, or
    on the controller's in-process bus the values ``(stamp [ns], v [m/s], yaw rate
    [rad/s])`` that :func:`decode_twist_stamped` reads (the bytes made after the IK
    took them: :func:`slipctl.ros.inprocess.handed`)."""
    return handed(publisher, (stamp_ns_, float(v), float(yaw_rate)),
                  lambda: twist_stamped_bytes(v, yaw_rate, stamp_ns_))


def make_twist_stamped(v: float, yaw_rate: float, stamp_ns_: int,
                       frame_id: str = "base_link",
                       out: TwistStamped | None = None) -> TwistStamped:
    """A TwistStamped (v [m/s], yaw rate [rad/s]) stamped ``stamp_ns_`` [ns] (``out``: a
    message to refill)."""
    msg = out or TwistStamped()
    st = msg.header.stamp
    st.sec, st.nanosec = stamps.from_ns(stamp_ns_)
    if msg.header.frame_id != frame_id:
        msg.header.frame_id = frame_id
    msg.twist.linear.x = float(v)
    msg.twist.angular.z = float(yaw_rate)
    return msg


def decode_twist_stamped(msg: TwistStamped | bytes | tuple[int, float, float],
                         limits: InputLimits, what: str) -> tuple[int, float, float]:
    """``(stamp [ns], linear.x [m/s], angular.z [rad/s])`` of a TwistStamped (or its
    serialized bytes, or the values :func:`handed_twist_stamped` handed over), checked
    as :func:`twist_values` does."""
    if isinstance(msg, tuple):
        return msg[0], *_twist_checked(msg[1], msg[2], limits, what)
    if isinstance(msg, bytes | memoryview):
        raw = cdr.twist_stamped(msg)
        if raw is None:
            msg = deserialize_message(bytes(msg), TwistStamped)
        else:
            ns, t = raw
            return ns, *_twist_checked(t[0], t[5], limits, what)
    assert isinstance(msg, TwistStamped)
    t = msg.twist
    return (stamp_ns(msg.header.stamp),
            *_twist_checked(float(t.linear.x), float(t.angular.z), limits, what))


# ----------------------------------------------------------------------- joint states


def joint_arrays(msg: JointState | bytes, reader: cdr.JointStateReader | None = None
                 ) -> tuple[tuple[str, ...], Sequence[float], Sequence[float],
                            Sequence[float], float]:
    """``(names, position, velocity, effort, stamp [s])`` of a JointState (or its
    serialized bytes, read by ``reader``), for
    :meth:`slipctl.core.inputs.joints.JointHistory.update` (which checks them)."""
    if isinstance(msg, bytes | memoryview):
        raw = (reader or cdr.JointStateReader()).read(msg)
        if raw is None:
            msg = deserialize_message(bytes(msg), JointState)
        else:
            names, pos, vel, eff, ns = raw
            return names, pos, vel, eff, ns * 1e-9
    assert isinstance(msg, JointState)
    return (tuple(msg.name), msg.position, msg.velocity, msg.effort,
            stamp_seconds(msg.header.stamp))


# ----------------------------------------------------------------------- arrays


def float_array(values: Sequence[float] | np.ndarray, label: str = "wheel",
                out: Float64MultiArray | None = None) -> Float64MultiArray:
    """A 1-D Float64MultiArray labelled ``label`` (``out``: a message to refill)."""
    msg = out or Float64MultiArray()
    data = array.array("d", np.asarray(values, dtype=float).ravel().tobytes())
    dims = msg.layout.dim
    if len(dims) == 1 and dims[0].size == len(data):
        if dims[0].label != label:
            dims[0].label = label
    else:
        msg.layout.dim = [MultiArrayDimension(label=label, size=len(data), stride=len(data))]
    msg.data = data
    return msg


def float_array_bytes(values: Sequence[float] | np.ndarray, label: str = "wheel",
                      once: bool = False) -> bytes:
    """:func:`float_array` serialized (:mod:`slipctl.ros.cdr`): what the nodes publish
    (``once``: a label that will not repeat)."""
    data = np.asarray(values, dtype=float).ravel()
    return cdr.float64_multi_array_bytes(((label, data.size, data.size),), data, once=once)


def array_message(msg: Float64MultiArray | bytes) -> tuple[tuple[str, ...], Sequence[float]]:
    """``(labels of layout.dim, data)`` of a Float64MultiArray or its serialized bytes
    (MessageError when truncated)."""
    if isinstance(msg, bytes | memoryview):
        raw = cdr.float64_multi_array(msg)
        if raw is not None:
            return raw
        msg = deserialize_message(bytes(msg), Float64MultiArray)
    assert isinstance(msg, Float64MultiArray)
    return tuple(d.label for d in msg.layout.dim), msg.data


def vector(msg: Float64MultiArray | bytes, n: int, what: str) -> FloatArray:
    """The data of a Float64MultiArray (or its serialized bytes) as exactly ``n``
    finite floats (MessageError else)."""
    data = msg.data if isinstance(msg, Float64MultiArray) else array_message(msg)[1]
    if len(data) != n:
        raise MessageError(f"{what}: expected {n} values, got {len(data)}: "
                           f"{[float(v) for v in list(data)[:8]]!r}")
    arr = np.asarray(data, dtype=float)
    if not all_finite(arr):
        raise MessageError(f"{what}: non-finite values {arr.tolist()!r}")
    return arr


# ----------------------------------------------------------------------- wheel targets

#: Row labels of /inverse_kinematics/wheel_targets, then the four trailing values.
TARGET_ROWS = ("v_nominal", "v_compensated", "delta_nominal", "delta_compensated")
TARGET_TAIL = ("v_d", "ok", "stamp_sec", "stamp_nanosec")


def targets_length(n_wheels: int = 4, n_steering: int = 4) -> int:
    """Values of a wheel-targets message: two rows of ``n_wheels`` speeds, two of
    ``n_steering`` angles, then :data:`TARGET_TAIL` (20 for El-Dorado II)."""
    return 2 * n_wheels + 2 * n_steering + len(TARGET_TAIL)


@dataclass(frozen=True)
class TargetsMessage:
    """A decoded wheel-targets message.

    Attributes
    ----------
    targets : the Eq. 18 rows and v_d (None when ``ok`` is False)
    ok : False when the inverse kinematics could not compute targets for this period
        (inputs missing or stale): the mux answers with a stop
    stamp_ns : stamp of the odometry sample the targets answer [ns]
    """

    targets: TargetSet | None
    ok: bool
    stamp_ns: int


def encode_targets(targets: TargetSet | None, stamp_ns_: int,
                   out: Float64MultiArray | None = None, n_wheels: int = 4,
                   n_steering: int = 4) -> Float64MultiArray:
    """The wheel-targets message of a rover with ``n_wheels`` wheels, ``n_steering`` of
    them steered: v_nominal, v_compensated [m/s] (one per wheel), delta_nominal,
    delta_compensated [rad] (one per steered wheel), then v_d, ok, stamp sec, nanosec.

    ``targets`` None encodes "no targets this period" (ok = 0, rows zero); ``out``: a
    message to refill.  The layout names the rows and gives both counts.  Raises
    MessageError when the rows of ``targets`` are not of those lengths.
    """
    msg = out or Float64MultiArray()
    dims, data = _target_fields(targets, stamp_ns_, n_wheels, n_steering)
    if [(d.label, d.size, d.stride) for d in msg.layout.dim] != list(dims):
        msg.layout.dim = [MultiArrayDimension(label=lb, size=sz, stride=sd)
                          for lb, sz, sd in dims]
    msg.data = data
    return msg


def targets_bytes(targets: TargetSet | None, stamp_ns_: int, n_wheels: int = 4,
                  n_steering: int = 4) -> bytes:
    """:func:`encode_targets` serialized (:mod:`slipctl.ros.cdr`): what the IK sends."""
    return cdr.float64_multi_array_bytes(*_target_fields(targets, stamp_ns_, n_wheels,
                                                         n_steering))


def _target_fields(targets: TargetSet | None, stamp_ns_: int, n_wheels: int,
                   n_steering: int) -> tuple[tuple[tuple[str, int, int], ...], list[float]]:
    """The layout (label, size, stride per dimension) and data of a wheel-targets
    message (:func:`encode_targets`)."""
    w, s = int(n_wheels), int(n_steering)
    if targets is None:
        rows = [0.0] * (2 * w + 2 * s)
        tail = [0.0, 0.0]
    else:
        parts = (targets.v_nominal, targets.v_compensated, targets.delta_nominal,
                 targets.delta_compensated)
        sizes = (w, w, s, s)
        if any(len(r) != k for r, k in zip(parts, sizes, strict=True)):
            raise MessageError(f"wheel targets: rows of {[len(r) for r in parts]} values "
                               f"for {w} wheels and {s} steered")
        rows = np.concatenate(parts, dtype=float).tolist()
        tail = [float(targets.v_d), 1.0]
    sec, nanosec = stamps.from_ns(stamp_ns_)
    layout = ((",".join(TARGET_ROWS), 4, 2 * w + 2 * s), ("wheel", w, w), ("steering", s, s))
    return layout, rows + tail + [float(sec), float(nanosec)]


def handed_targets(publisher: Any, targets: TargetSet | None, stamp_ns_: int,
                   n_wheels: int = 4, n_steering: int = 4) -> Any:
    """What the IK gives ``publisher.publish``: :func:`targets_bytes`, or on the
    controller's in-process bus the values (``(TargetsMessage, message length)``, the
    bytes made after the mux took them: :func:`slipctl.ros.inprocess.handed`)."""
    return handed(publisher, (TargetsMessage(targets, targets is not None, stamp_ns_),
                              targets_length(n_wheels, n_steering)),
                  lambda: targets_bytes(targets, stamp_ns_, n_wheels, n_steering))


def targets_message(msg: Float64MultiArray | bytes | tuple[TargetsMessage, int],
                    n_wheels: int = 4, n_steering: int = 4) -> TargetsMessage:
    """:func:`decode_targets`, or the values :func:`handed_targets` handed over, checked
    as that checks the bytes: the length for ``n_wheels`` and ``n_steering``, each row's
    and finite content (MessageError else)."""
    if not isinstance(msg, tuple):
        return decode_targets(msg, n_wheels, n_steering)
    tm, length = msg
    w, s = int(n_wheels), int(n_steering)
    if length != targets_length(w, s):
        raise MessageError(f"wheel targets: expected {targets_length(w, s)} values, got "
                           f"{length}")
    t = tm.targets
    if t is not None:
        rows = (t.v_nominal, t.v_compensated, t.delta_nominal, t.delta_compensated)
        if tuple(len(r) for r in rows) != (w, w, s, s):
            raise MessageError(f"wheel targets: rows of {[len(r) for r in rows]} values "
                               f"for {w} wheels and {s} steered")
        if not (all(map(all_finite, rows)) and math.isfinite(t.v_d)):
            raise MessageError(f"wheel targets: non-finite values {rows!r}, v_d {t.v_d!r}")
    return tm


def decode_targets(msg: Float64MultiArray | bytes, n_wheels: int = 4,
                   n_steering: int = 4) -> TargetsMessage:
    """Decode :func:`encode_targets` of a rover with ``n_wheels`` wheels, ``n_steering``
    steered; raises MessageError for another length or non-finite content."""
    w, s = int(n_wheels), int(n_steering)
    d = vector(msg, targets_length(w, s), "wheel targets")
    k = 2 * w + 2 * s
    sec, nsec = float(d[k + 2]), float(d[k + 3])
    if not (0.0 <= sec < 2.0 ** 31 and 0.0 <= nsec < 1e9 and sec.is_integer()
            and nsec.is_integer()):
        raise MessageError(f"wheel targets: stamp ({sec!r} s, {nsec!r} ns) is not a time")
    stamp = stamps.to_ns(int(sec), int(nsec))
    if d[k + 1] != 1.0:
        return TargetsMessage(None, False, stamp)
    t = TargetSet(v_nominal=d[0:w], v_compensated=d[w:2 * w],
                  delta_nominal=d[2 * w:2 * w + s], delta_compensated=d[2 * w + s:k],
                  v_d=float(d[k]))
    return TargetsMessage(t, True, stamp)


# ----------------------------------------------------------------------- wheel commands

#: Tag of a wheel command sent by the watchdog (never the answer to a period).
WATCHDOG = -1
_ANSWER = "wheel;answers="
_WATCHDOG = "wheel;watchdog"


def encode_command(values: Sequence[float] | np.ndarray, tag: int | None = None,
                   out: Float64MultiArray | None = None) -> Float64MultiArray:
    """A wheel or steering command (Float64MultiArray, one value per joint).

    ``tag``: the stamp [ns] of the sensor sample this command answers (a lockstep
    driver steps on when it gets the answer to its period), :data:`WATCHDOG` for a
    stop sent by a watchdog, None for no tag.  The tag rides in the layout's label,
    which ros2_control's forward controllers ignore.  ``out``: a message to refill.
    """
    return float_array(values, _command_label(tag), out)


def command_bytes(values: Sequence[float] | np.ndarray, tag: int | None = None) -> bytes:
    """:func:`encode_command` serialized (:mod:`slipctl.ros.cdr`): what the mux sends."""
    return float_array_bytes(values, _command_label(tag), once=tag is not None)


def _command_label(tag: int | None) -> str:
    if tag is None or tag == WATCHDOG:
        return "wheel" if tag is None else _WATCHDOG
    sec, nanosec = stamps.from_ns(tag)
    return f"{_ANSWER}{sec}.{nanosec:09d}"


def command_tag(msg: Float64MultiArray) -> int | None:
    """The tag of :func:`encode_command`: a stamp [ns], :data:`WATCHDOG` or None."""
    dims = msg.layout.dim
    return label_tag(dims[0].label) if dims else None


def decode_command(msg: Float64MultiArray | bytes) -> tuple[int | None, Sequence[float]]:
    """``(tag, values)`` of a wheel or steering command (or its serialized bytes): the
    tag as :func:`command_tag` reads it, the values unchecked."""
    labels, data = array_message(msg)
    return (label_tag(labels[0]) if labels else None), data


def label_tag(label: str) -> int | None:
    """The tag :func:`encode_command` wrote into a dimension label."""
    if label == _WATCHDOG:
        return WATCHDOG
    if label.startswith(_ANSWER):
        sec, _, nsec = label[len(_ANSWER):].partition(".")
        if sec.isdigit() and nsec.isdigit():
            return stamps.to_ns(int(sec), int(nsec))
    return None
