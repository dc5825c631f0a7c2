"""Message conversions: one per message kind, refusing malformed or absurd content."""

from __future__ import annotations

import math

import numpy as np
import pytest
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from std_msgs.msg import Float64MultiArray

from slipctl.core.control.modes import TargetSet
from slipctl.core.errors import DomainError
from slipctl.core.inputs.plausibility import ImplausibleInputError, InputLimits
from slipctl.ros.convert import (
    WATCHDOG,
    MessageError,
    command_bytes,
    command_tag,
    decode_command,
    decode_targets,
    decode_twist_stamped,
    encode_command,
    encode_targets,
    float_array,
    float_array_bytes,
    handed_targets,
    handed_twist_stamped,
    make_twist,
    make_twist_stamped,
    odom_sample,
    stamp_ns,
    stamp_seconds,
    targets_bytes,
    targets_message,
    time_from_ns,
    twist_bytes,
    twist_stamped_bytes,
    twist_values,
    vector,
)

LIMITS = InputLimits()


def odom(w: float = 1.0, vx: float = 0.1) -> Odometry:
    msg = Odometry()
    msg.pose.pose.orientation.w = w
    msg.twist.twist.linear.x = vx
    return msg


def test_stamps() -> None:
    t = time_from_ns(12_345_678_901)
    assert (t.sec, t.nanosec) == (12, 345_678_901)
    assert stamp_ns(t) == 12_345_678_901
    assert stamp_seconds(t) == pytest.approx(12.345678901, abs=1e-12)


def test_vector() -> None:
    np.testing.assert_array_equal(vector(Float64MultiArray(data=[1.0, 2.0]), 2, "x"), [1, 2])
    with pytest.raises(MessageError, match="expected 4 values, got 3"):
        vector(Float64MultiArray(data=[1.0, 2.0, 3.0]), 4, "cmd")
    with pytest.raises(MessageError, match="non-finite"):
        vector(Float64MultiArray(data=[1.0, math.inf]), 2, "cmd")


def test_odom_sample_unpacks_and_gives_the_rotation() -> None:
    msg = odom(w=0.9999)     # within the 1 % length tolerance: normalised
    msg.pose.pose.orientation.z = 0.0
    s = odom_sample(msg, LIMITS)
    assert s.quaternion[3] == pytest.approx(1.0)
    np.testing.assert_allclose(s.R, np.eye(3), atol=1e-12)
    assert s.v_body[0] == pytest.approx(0.1)


@pytest.mark.parametrize(("field", "value", "error", "match"), [
    ("vx", math.nan, MessageError, "not finite"),
    ("w", 0.0, MessageError, "cannot be normalised"),
    ("w", 2.0, MessageError, "length 2"),                 # not a unit quaternion
    ("w", 1e300, MessageError, "length 1e\\+300"),         # overflow territory: no crash
    ("vx", 50.0, ImplausibleInputError, "outside \\+-2 m/s"),
    ("vx", 1e300, ImplausibleInputError, "linear velocity"),
])
def test_odom_sample_refuses(field: str, value: float, error: type, match: str) -> None:
    msg = odom(**{field: value})
    with pytest.raises(error, match=match):
        odom_sample(msg, LIMITS)


def test_odom_sample_refuses_an_absurd_position() -> None:
    msg = odom()
    msg.pose.pose.position.x = 1e6
    with pytest.raises(ImplausibleInputError, match="position"):
        odom_sample(msg, LIMITS)


def test_twist_values() -> None:
    t = Twist()
    t.linear.x, t.angular.z = 0.2, -0.1
    assert twist_values(t, LIMITS) == (0.2, -0.1)
    t.angular.z = math.nan
    with pytest.raises(MessageError):
        twist_values(t, LIMITS)
    t.angular.z, t.linear.x = 0.0, 1e9
    with pytest.raises(ImplausibleInputError, match=r"/cmd_vel linear\.x"):
        twist_values(t, LIMITS)


def test_targets_round_trip() -> None:
    rows = np.arange(16, dtype=float) / 10.0
    t = TargetSet(v_nominal=rows[0:4], v_compensated=rows[4:8], delta_nominal=rows[8:12],
                  delta_compensated=rows[12:16], v_d=0.2)
    stamp = 1_700_000_000_123_456_789            # an epoch-scale stamp survives exactly
    tm = decode_targets(encode_targets(t, stamp))
    assert tm.ok and tm.stamp_ns == stamp and tm.targets is not None
    np.testing.assert_array_equal(tm.targets.delta_compensated, rows[12:16])
    assert tm.targets.v_d == 0.2
    none = decode_targets(encode_targets(None, 5))
    assert not none.ok and none.targets is None and none.stamp_ns == 5
    with pytest.raises(DomainError, match="expected 20 values"):
        decode_targets(Float64MultiArray(data=list(rows)))


class _OnBus:
    hands_values = True                      # a publisher on the controller's bus


def test_handed_targets_checked_as_their_bytes() -> None:
    """The IK's targets handed as values read as their bytes decode (the same values,
    the same stamp), and are refused for the same faults: another rover's length, a
    non-finite value; a node alone publishes the bytes."""
    rows = np.arange(16, dtype=float) / 10.0
    t = TargetSet(v_nominal=rows[0:4], v_compensated=rows[4:8], delta_nominal=rows[8:12],
                  delta_compensated=rows[12:16], v_d=0.2)
    stamp = 1_700_000_000_123_456_789
    out = handed_targets(_OnBus(), t, stamp)
    assert handed_targets(object(), t, stamp) == targets_bytes(t, stamp) == out.encode()
    got, want = targets_message(out.values), decode_targets(targets_bytes(t, stamp))
    assert got.ok and got.stamp_ns == want.stamp_ns == stamp and got.targets is not None
    assert want.targets is not None and got.targets.v_d == want.targets.v_d
    for row in ("v_nominal", "v_compensated", "delta_nominal", "delta_compensated"):
        np.testing.assert_array_equal(getattr(got.targets, row), getattr(want.targets, row))
    none = targets_message(handed_targets(_OnBus(), None, 5).values)
    assert not none.ok and none.targets is None and none.stamp_ns == 5
    # 2 * 6 + 2 * 4 + 4 = 24 values expected by a mux of a 6-wheel rover, 20 handed
    with pytest.raises(MessageError, match="expected 24 values, got 20"):
        targets_message(out.values, n_wheels=6, n_steering=4)
    bad = TargetSet(v_nominal=rows[0:4], v_compensated=rows[4:8], delta_nominal=rows[8:12],
                    delta_compensated=rows[12:16], v_d=math.nan)
    with pytest.raises(MessageError, match="non-finite"):
        targets_message(handed_targets(_OnBus(), bad, stamp).values)


def test_handed_compensated_command_checked_as_its_bytes() -> None:
    """The compensator's command handed as values reads as its bytes decode, and a
    speed beyond the IK's limit is refused either way (2 m/s: the default limit)."""
    limits, stamp = InputLimits(), 1_700_000_000_123_456_789
    out = handed_twist_stamped(_OnBus(), 0.1234, -0.05, stamp)
    assert handed_twist_stamped(object(), 0.1234, -0.05, stamp) == out.encode()
    assert (decode_twist_stamped(out.values, limits, "c")
            == decode_twist_stamped(out.encode(), limits, "c") == (stamp, 0.1234, -0.05))
    fast = handed_twist_stamped(_OnBus(), 50.0, 0.0, stamp)
    for msg in (fast.values, fast.encode()):
        with pytest.raises(ImplausibleInputError, match=r"linear\.x"):
            decode_twist_stamped(msg, limits, "c")


@pytest.mark.parametrize(("w", "s"), [(6, 4), (4, 0), (6, 6)])
def test_targets_round_trip_for_any_rover(w: int, s: int) -> None:
    # a 6-wheel rocker-bogie steering its 4 corners, a skid-steer, a rover steering all
    v = np.arange(2 * w, dtype=float) / 10.0
    d = -np.arange(1, 2 * s + 1, dtype=float) / 100.0
    t = TargetSet(v_nominal=v[:w], v_compensated=v[w:], delta_nominal=d[:s],
                  delta_compensated=d[s:], v_d=0.3)
    msg = encode_targets(t, 7, n_wheels=w, n_steering=s)
    assert len(msg.data) == 2 * w + 2 * s + 4
    assert [dim.size for dim in msg.layout.dim] == [4, w, s]
    tm = decode_targets(msg, n_wheels=w, n_steering=s)
    assert tm.targets is not None and tm.stamp_ns == 7
    np.testing.assert_array_equal(tm.targets.v_compensated, v[w:])
    np.testing.assert_array_equal(tm.targets.delta_nominal, d[:s])
    # a 4-wheel message is refused by a mux of another rover, naming both lengths
    with pytest.raises(MessageError, match=f"expected {2 * w + 2 * s + 4} values, got 20"):
        decode_targets(encode_targets(None, 0), n_wheels=w, n_steering=s)
    with pytest.raises(MessageError, match="rows of"):
        encode_targets(t, 7)                       # the rows do not fit 4 + 4


def test_command_tags() -> None:
    assert command_tag(encode_command([0.0] * 4)) is None
    assert command_tag(encode_command([0.0] * 4, WATCHDOG)) == WATCHDOG
    assert command_tag(encode_command([1.0] * 4, 3_000_000_042)) == 3_000_000_042
    assert command_tag(Float64MultiArray(data=[1.0])) is None     # no layout: untagged
    m = float_array([1, 2, 3, 4])
    assert m.layout.dim[0].size == 4 and list(m.data) == [1, 2, 3, 4]


def test_published_bytes_are_the_messages() -> None:
    # what the nodes publish (bytes) deserializes to what the message builders make,
    # and decodes as the builders' messages do
    from geometry_msgs.msg import TwistStamped
    from rclpy.serialization import deserialize_message

    rows = np.arange(16, dtype=float) / 10.0
    t = TargetSet(v_nominal=rows[0:4], v_compensated=rows[4:8], delta_nominal=rows[8:12],
                  delta_compensated=rows[12:16], v_d=0.2)
    for targets in (t, None):
        raw = targets_bytes(targets, 1_700_000_000_123_456_789)
        assert (deserialize_message(raw, Float64MultiArray)
                == encode_targets(targets, 1_700_000_000_123_456_789))
        got = decode_targets(raw)
        assert got.ok is (targets is not None) and got.stamp_ns == 1_700_000_000_123_456_789
        if targets is not None:
            assert got.targets is not None and got.targets.v_d == 0.2
            np.testing.assert_array_equal(got.targets.delta_compensated, rows[12:16])
    six = TargetSet(v_nominal=rows[0:6], v_compensated=rows[6:12], delta_nominal=rows[12:14],
                    delta_compensated=rows[14:16], v_d=0.3)
    assert (deserialize_message(targets_bytes(six, 7, 6, 2), Float64MultiArray)
            == encode_targets(six, 7, n_wheels=6, n_steering=2))
    for tag in (None, WATCHDOG, 3_000_000_042):
        raw = command_bytes([1.0, -2.5, 3.0, 0.0], tag)
        assert deserialize_message(raw, Float64MultiArray) == encode_command(
            [1.0, -2.5, 3.0, 0.0], tag)
        assert decode_command(raw)[0] == tag
    assert deserialize_message(float_array_bytes(rows[:5], "x"),
                               Float64MultiArray) == float_array(rows[:5], "x")
    assert deserialize_message(twist_bytes(0.2, -0.1), Twist) == make_twist(0.2, -0.1)
    assert (deserialize_message(twist_stamped_bytes(0.2, -0.1, 3_000_000_042), TwistStamped)
            == make_twist_stamped(0.2, -0.1, 3_000_000_042))


def test_targets_with_an_absurd_stamp_are_refused() -> None:
    msg = encode_targets(None, 0)
    msg.data = [*list(msg.data)[:18], 1e300, 0.0]
    with pytest.raises(MessageError, match="is not a time"):
        decode_targets(msg)


@pytest.mark.parametrize(("frame", "child"), [("odom", "base_link"), ("", ""),
                                              ("a" * 7, "b" * 13), ("map", "x")])
def test_odometry_read_off_the_bytes_equals_rclpy(frame: str, child: str) -> None:
    from rclpy.serialization import serialize_message

    from slipctl.ros.convert import odometry_values

    rng = np.random.default_rng(len(frame) * 31 + len(child))
    msg = odom()
    msg.header.stamp = time_from_ns(1_700_000_000_123_456_789)
    msg.header.frame_id, msg.child_frame_id = frame, child
    p, v, w = msg.pose.pose.position, msg.twist.twist.linear, msg.twist.twist.angular
    p.x, p.y, p.z, v.x, v.y, v.z, w.x, w.y, w.z = rng.uniform(-1, 1, 9)
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    o = msg.pose.pose.orientation
    o.x, o.y, o.z, o.w = q
    msg.pose.covariance = rng.uniform(size=36)
    raw = serialize_message(msg)
    got = odometry_values(raw)
    assert got is not None
    assert got[0] == 1_700_000_000_123_456_789
    assert got[1] == (p.x, p.y, p.z, o.x, o.y, o.z, o.w, v.x, v.y, v.z, w.x, w.y, w.z)
    a, b = odom_sample(raw, LIMITS), odom_sample(msg, LIMITS)
    assert (a.position, a.quaternion, a.v_body, a.w_body, a.stamp_ns) == \
        (b.position, b.quaternion, b.v_body, b.w_body, b.stamp_ns)
    np.testing.assert_array_equal(a.R, b.R)
    with pytest.raises(MessageError, match="truncated"):
        odom_sample(raw[:100], LIMITS)
