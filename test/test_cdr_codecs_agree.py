"""The project's CDR code agrees with itself on every message two parts of it share.

Two decoders and one encoder (docs/architecture.md, "CDR"): the live nodes' raw
readers (slipctl.ros.cdr: a few fields of five message types), the bag tools' decoder
generated from any ``ros2msg`` schema (slipctl.bag.decoding.decode) and the TFMessage
encoder (slipctl.foxglove.tfmsg: no tf2_msgs package on PyPI).  The bytes here are
rclpy's own (serialize_message), so an agreement is with the RMW's layout too.
"""

from __future__ import annotations

import math

import hypothesis.strategies as st
import pytest
from geometry_msgs.msg import Twist, TwistStamped
from hypothesis import given, settings
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from slipctl.bag.decoding import msgdefs
from slipctl.bag.decoding.decode import DecodeError, decoder_for, stamp_ns
from slipctl.foxglove import tfmsg
from slipctl.ros import cdr
from test.support.tf import SAMPLE, decode_tf

floats = st.floats(allow_nan=False, width=64)
names = st.text(max_size=9)
stamps_ = st.tuples(st.integers(0, 2**31 - 1), st.integers(0, 999_999_999))


def _bag_decoder(type_name: str):  # type: ignore[no-untyped-def]
    return decoder_for(type_name, msgdefs.full_definition(type_name))


def _stamp(msg: object, stamp: tuple[int, int]) -> None:
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp  # type: ignore[attr-defined]


@settings(max_examples=60, deadline=None)
@given(stamp=stamps_, frame=names, child=names, values=st.lists(floats, min_size=13,
                                                                 max_size=13))
def test_odometry(stamp: tuple[int, int], frame: str, child: str, values: list[float]) -> None:
    msg = Odometry(child_frame_id=child)
    msg.header.frame_id = frame
    _stamp(msg, stamp)
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    p.x, p.y, p.z, q.x, q.y, q.z, q.w = values[:7]
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    lin.x, lin.y, lin.z, ang.x, ang.y, ang.z = values[7:]
    raw = serialize_message(msg)
    live = cdr.odometry(raw)
    bag = _bag_decoder("nav_msgs/msg/Odometry")(raw)
    pose, tw = bag["pose"]["pose"], bag["twist"]["twist"]
    from_bag = (*(pose["position"][k] for k in "xyz"),
                *(pose["orientation"][k] for k in "xyzw"),
                *(tw["linear"][k] for k in "xyz"), *(tw["angular"][k] for k in "xyz"))
    assert live == (stamp_ns(bag), from_bag)
    assert live[1] == tuple(values)                     # type: ignore[index]


@settings(max_examples=60, deadline=None)
@given(stamp=stamps_, joints=st.lists(names, max_size=5, unique=True), data=st.data())
def test_joint_state(stamp: tuple[int, int], joints: list[str], data: st.DataObject) -> None:
    n = len(joints)
    arrays = [data.draw(st.sampled_from([0, n])) for _ in range(3)]   # empty or one a name
    pos, vel, eff = (data.draw(st.lists(floats, min_size=k, max_size=k)) for k in arrays)
    msg = JointState(name=joints, position=pos, velocity=vel, effort=eff)
    _stamp(msg, stamp)
    raw = serialize_message(msg)
    live = cdr.JointStateReader().read(raw)
    bag = _bag_decoder("sensor_msgs/msg/JointState")(raw)
    assert live == (tuple(bag["name"]), tuple(bag["position"]), tuple(bag["velocity"]),
                    tuple(bag["effort"]), stamp_ns(bag))


@settings(max_examples=60, deadline=None)
@given(labels=st.lists(names, max_size=3), values=st.lists(floats, max_size=8))
def test_float64_multi_array(labels: list[str], values: list[float]) -> None:
    msg = Float64MultiArray(data=values)
    msg.layout.dim = [MultiArrayDimension(label=x, size=1, stride=1) for x in labels]
    raw = serialize_message(msg)
    bag = _bag_decoder("std_msgs/msg/Float64MultiArray")(raw)
    assert cdr.float64_multi_array(raw) == (
        tuple(d["label"] for d in bag["layout"]["dim"]), tuple(bag["data"]))


@settings(max_examples=60, deadline=None)
@given(six=st.tuples(*[floats] * 6), stamp=stamps_, frame=names)
def test_twists(six: tuple[float, ...], stamp: tuple[int, int], frame: str) -> None:
    plain = Twist()
    (plain.linear.x, plain.linear.y, plain.linear.z,
     plain.angular.x, plain.angular.y, plain.angular.z) = six
    stamped = TwistStamped(twist=plain)
    stamped.header.frame_id = frame
    _stamp(stamped, stamp)

    def values(d: dict) -> tuple[float, ...]:  # type: ignore[type-arg]
        return (*(d["linear"][k] for k in "xyz"), *(d["angular"][k] for k in "xyz"))

    raw = serialize_message(plain)
    assert cdr.twist(raw) == values(_bag_decoder("geometry_msgs/msg/Twist")(raw)) == six
    raw = serialize_message(stamped)
    bag = _bag_decoder("geometry_msgs/msg/TwistStamped")(raw)
    assert cdr.twist_stamped(raw) == (stamp_ns(bag), values(bag["twist"]))




@pytest.mark.parametrize("n", [0, 1, 2, 3])
def test_the_tf_encoder_and_the_bag_decoder(n: int) -> None:
    # string lengths 4, 9, 11, 1, 6: every padding case before the 8-byte doubles
    assert decode_tf(tfmsg.encode(SAMPLE[:n])) == SAMPLE[:n]


@pytest.mark.parametrize("cut", [3, 7, 20, 60])
def test_truncated_tf_bytes_are_refused(cut: int) -> None:
    with pytest.raises(DecodeError):
        decode_tf(tfmsg.encode(SAMPLE)[:cut])


def test_stamps_agree_at_the_second_boundary() -> None:
    # the last nanosecond of a second: both read (sec, 999_999_999) as one integer ns
    msg = TwistStamped()
    _stamp(msg, (41, 999_999_999))
    raw = serialize_message(msg)
    got = cdr.twist_stamped(raw)
    assert got is not None and got[0] == 42 * 10**9 - 1
    assert stamp_ns(_bag_decoder("geometry_msgs/msg/TwistStamped")(raw)) == got[0]
    assert math.isclose(got[0] * 1e-9, 42.0, abs_tol=2e-9)
