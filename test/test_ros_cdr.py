"""The raw readers equal rclpy's deserialization, and refuse damaged bytes."""

from __future__ import annotations

import hypothesis.strategies as st
import pytest
from geometry_msgs.msg import Twist, TwistStamped
from hypothesis import given, settings
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from slipctl.ros import cdr
from slipctl.ros.cdr import MessageError
from slipctl.ros.convert import array_message, decode_command, encode_command, joint_arrays

names = st.lists(st.text(min_size=0, max_size=12), max_size=6, unique=True)
floats = st.floats(allow_nan=False, width=64)
text = st.text(max_size=9)
stamps = st.tuples(st.integers(0, 2**31 - 1), st.integers(0, 999_999_999))


def _joint_state(frame: str, stamp: tuple[int, int], joints: list[str],
                 pos: list[float], vel: list[float], eff: list[float]) -> JointState:
    msg = JointState(name=joints, position=pos, velocity=vel, effort=eff)
    msg.header.frame_id = frame
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    return msg


@settings(max_examples=200, deadline=None)
@given(frame=text, stamp=stamps, joints=names, data=st.data())
def test_joint_state_equals_rclpy(frame: str, stamp: tuple[int, int], joints: list[str],
                                  data: st.DataObject) -> None:
    n = len(joints)
    # each array empty or one value per name, as drivers send them
    arrays = [data.draw(st.sampled_from([[], None])) or
              data.draw(st.lists(floats, min_size=n, max_size=n)) for _ in range(3)]
    msg = _joint_state(frame, stamp, joints, *arrays)
    raw = serialize_message(msg)
    back = deserialize_message(raw, JointState)         # what rclpy makes of the bytes
    want = (tuple(back.name), tuple(back.position), tuple(back.velocity),
            tuple(back.effort), stamp[0] * 1_000_000_000 + stamp[1])
    reader = cdr.JointStateReader()
    for _ in range(2):                   # the second read takes the names from the cache
        assert reader.read(raw) == want
    got = joint_arrays(raw, reader)
    assert (got[0], *(tuple(a) for a in got[1:4]), got[4]) == (*want[:4], want[4] * 1e-9)


def test_joint_state_names_cache_sees_a_change() -> None:
    reader = cdr.JointStateReader()
    a = serialize_message(_joint_state("", (1, 0), ["left", "right"], [1.0, 2.0], [], []))
    b = serialize_message(_joint_state("", (1, 0), ["right", "left"], [1.0, 2.0], [], []))
    c = serialize_message(_joint_state("base", (1, 0), ["left", "right"], [3.0, 4.0], [], []))
    assert reader.read(a)[0] == ("left", "right")          # type: ignore[index]
    assert reader.read(b)[0] == ("right", "left")          # type: ignore[index]
    # a longer frame_id moves the names: read anew at their new offset
    assert reader.read(c)[:2] == (("left", "right"), (3.0, 4.0))  # type: ignore[index]


@settings(max_examples=200, deadline=None)
@given(labels=st.lists(text, max_size=3), values=st.lists(floats, max_size=24))
def test_float_array_equals_rclpy(labels: list[str], values: list[float]) -> None:
    msg = Float64MultiArray(data=values)
    msg.layout.dim = [MultiArrayDimension(label=lab, size=i, stride=2 * i)
                      for i, lab in enumerate(labels)]
    msg.layout.data_offset = 3
    raw = serialize_message(msg)
    back = deserialize_message(raw, Float64MultiArray)
    assert cdr.float64_multi_array(raw) == (tuple(d.label for d in back.layout.dim),
                                            tuple(back.data))


def test_command_tag_read_off_the_bytes() -> None:
    # a command tagged as the answer to stamp 12.000000345 s, and a watchdog stop
    for tag in (12_000_000_345, -1, None):
        msg = encode_command([1.0, 2.0, 3.0, 4.0], tag)
        assert decode_command(serialize_message(msg)) == (tag, (1.0, 2.0, 3.0, 4.0))
        assert decode_command(msg)[0] == tag


@settings(max_examples=100, deadline=None)
@given(six=st.tuples(*[floats] * 6), frame=text, stamp=stamps)
def test_twists_equal_rclpy(six: tuple[float, ...], frame: str,
                            stamp: tuple[int, int]) -> None:
    t = Twist()
    (t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z) = six
    assert cdr.twist(serialize_message(t)) == six
    ts = TwistStamped(twist=t)
    ts.header.frame_id = frame
    ts.header.stamp.sec, ts.header.stamp.nanosec = stamp
    assert cdr.twist_stamped(serialize_message(ts)) == (
        stamp[0] * 1_000_000_000 + stamp[1], six)


@pytest.mark.parametrize("case", ["joints", "array", "twist", "stamped", "odom"])
def test_every_truncation_is_refused(case: str) -> None:
    from nav_msgs.msg import Odometry

    msg = {"joints": _joint_state("f", (1, 2), ["a", "b"], [1.0, 2.0], [3.0, 4.0], []),
           "array": encode_command([1.0, 2.0, 3.0, 4.0], 5),
           "twist": Twist(), "stamped": TwistStamped(), "odom": Odometry()}[case]
    read = {"joints": cdr.JointStateReader().read, "array": cdr.float64_multi_array,
            "twist": cdr.twist, "stamped": cdr.twist_stamped, "odom": cdr.odometry}[case]
    raw = serialize_message(msg)
    assert read(raw) is not None
    for cut in range(4, len(raw) - 1):
        # CDR pads the end to 4 or 8 bytes: a cut inside the padding is still whole
        try:
            read(raw[:cut])
        except MessageError:
            continue
        assert len(raw) - cut < 8, f"{case}: {cut} of {len(raw)} bytes read as whole"


def test_absurd_lengths_are_refused_without_allocating() -> None:
    # a name count of 2**31 in a 60-byte message: refused by size, nothing allocated
    raw = bytearray(serialize_message(_joint_state("", (0, 0), ["a"], [], [], [])))
    raw[20:24] = (2**31).to_bytes(4, "little")    # header 4, stamp 8, frame_id 8
    with pytest.raises(MessageError, match="cannot fit"):
        cdr.JointStateReader().read(bytes(raw))
    arr = bytearray(serialize_message(Float64MultiArray(data=[1.0])))
    arr[12:16] = (2**30).to_bytes(4, "little")           # data length
    with pytest.raises(MessageError, match="runs past"):
        array_message(bytes(arr))


def test_big_endian_bytes_fall_back_to_rclpy() -> None:
    raw = b"\x00\x00" + serialize_message(Twist())[2:]    # CDR_BE header
    assert cdr.twist(raw) is None


# ----------------------------------------------------------------------- writers
# What each writer gives must deserialize, through rclpy, to the message it stands for,
# so no subscriber can tell the two apart.  The bytes are not compared with rclpy's
# own: Fast CDR leaves its alignment padding uninitialised and its buffer ends with
# slack after the last field, so two serializations of one message differ there.
# (No NUL inside a string: a ROS string cannot hold one.)
plain = st.text(alphabet=st.characters(blacklist_categories=("Cs",),
                                       blacklist_characters="\x00"), max_size=9)


def _same(got: bytes, msg: object) -> None:
    assert got[:4] == cdr.ENCAPSULATION
    assert deserialize_message(got, type(msg)) == msg

def _ns(stamp: tuple[int, int]) -> int:
    return stamp[0] * 1_000_000_000 + stamp[1]


@settings(max_examples=200, deadline=None)
@given(frame=plain, stamp=stamps, joints=st.lists(plain, max_size=6, unique=True), data=st.data())
def test_joint_state_writer_equals_rclpy(frame: str, stamp: tuple[int, int],
                                         joints: list[str], data: st.DataObject) -> None:
    n = len(joints)
    arrays = [data.draw(st.sampled_from([[], None])) or
              data.draw(st.lists(floats, min_size=n, max_size=n)) for _ in range(3)]
    msg = _joint_state(frame, stamp, joints, *arrays)
    _same(cdr.joint_state_bytes(_ns(stamp), frame, tuple(joints), *arrays), msg)


@settings(max_examples=200, deadline=None)
@given(frames=st.tuples(plain, plain), stamp=stamps,
       values=st.lists(floats, min_size=85, max_size=85))
def test_odometry_writer_equals_rclpy(frames: tuple[str, str], stamp: tuple[int, int],
                                      values: list[float]) -> None:
    from nav_msgs.msg import Odometry

    msg = Odometry()
    msg.header.frame_id, msg.child_frame_id = frames
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    pose, twist = msg.pose.pose, msg.twist.twist
    (pose.position.x, pose.position.y, pose.position.z, pose.orientation.x,
     pose.orientation.y, pose.orientation.z, pose.orientation.w) = values[0:7]
    msg.pose.covariance = values[7:43]
    (twist.linear.x, twist.linear.y, twist.linear.z,
     twist.angular.x, twist.angular.y, twist.angular.z) = values[43:49]
    msg.twist.covariance = values[49:85]
    got = cdr.odometry_bytes(_ns(stamp), *frames, values[0:7], cdr.f64_bytes(values[7:43]),
                             values[43:49], cdr.f64_bytes(values[49:85]))
    _same(got, msg)
    # and the reader takes back what was written
    assert cdr.odometry(got) == (_ns(stamp), tuple(values[0:7] + values[43:49]))


@settings(max_examples=200, deadline=None)
@given(labels=st.lists(plain, max_size=3), data=st.lists(floats, max_size=24),
       sizes=st.lists(st.integers(0, 2**32 - 1), min_size=6, max_size=6))
def test_float_array_writer_equals_rclpy(labels: list[str], data: list[float],
                                         sizes: list[int]) -> None:
    dims = tuple((label, sizes[2 * i], sizes[2 * i + 1]) for i, label in enumerate(labels))
    msg = Float64MultiArray(data=data)
    msg.layout.dim = [MultiArrayDimension(label=lb, size=sz, stride=sd) for lb, sz, sd in dims]
    _same(cdr.float64_multi_array_bytes(dims, data), msg)


@settings(max_examples=100, deadline=None)
@given(frame=plain, stamp=stamps, values=st.lists(floats, min_size=6, max_size=6))
def test_twist_writers_equal_rclpy(frame: str, stamp: tuple[int, int],
                                   values: list[float]) -> None:
    from rosgraph_msgs.msg import Clock

    twist = Twist()
    (twist.linear.x, twist.linear.y, twist.linear.z,
     twist.angular.x, twist.angular.y, twist.angular.z) = values
    _same(cdr.twist_bytes(values[:3], values[3:]), twist)
    stamped = TwistStamped(twist=twist)
    stamped.header.frame_id = frame
    stamped.header.stamp.sec, stamped.header.stamp.nanosec = stamp
    _same(cdr.twist_stamped_bytes(_ns(stamp), frame, values[:3], values[3:]), stamped)
    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = stamp
    _same(cdr.clock_bytes(_ns(stamp)), clock)
