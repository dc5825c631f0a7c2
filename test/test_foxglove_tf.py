"""tf2_msgs/TFMessage written by us: byte-identical to rosbags' tf2_msgs, decodable by
mcap_ros2, with the real package's type hash; the rover frames by the core kinematics."""

from __future__ import annotations

import json

import numpy as np
import pytest
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from rosbags.typesys import Stores, get_typestore

from slipctl.bag.decoding import msgdefs
from slipctl.core.kinematics.rotations import (
    quaternion_from_rotation,
    rot_y,
    rotation_from_quaternion,
    rotation_from_rpy,
)
from slipctl.foxglove import tfmsg
from slipctl.foxglove.frames import FrameError, by_child, compose, odom_tf
from slipctl.foxglove.rover_tree import load_view_rover
from test.support import eldorado_closed_form as kin
from test.support.tf import SAMPLE, decode_tf

TS = get_typestore(Stores.ROS2_JAZZY)


def _rosbags_message(ts: list[tfmsg.Transform]) -> object:
    t = TS.types
    return t["tf2_msgs/msg/TFMessage"]([t["geometry_msgs/msg/TransformStamped"](
        t["std_msgs/msg/Header"](t["builtin_interfaces/msg/Time"](
            x.stamp_ns // 10 ** 9, x.stamp_ns % 10 ** 9), x.parent), x.child,
        t["geometry_msgs/msg/Transform"](t["geometry_msgs/msg/Vector3"](*x.translation),
                                         t["geometry_msgs/msg/Quaternion"](*x.rotation)))
        for x in ts])


@pytest.mark.parametrize("n", [0, 1, 2, 3])
def test_cdr_is_byte_identical_to_rosbags_tf2_msgs(n: int) -> None:
    # string lengths 4, 9, 11, 1, 6 change the padding before the doubles: every
    # alignment case of the 8-byte fields relative to the payload start is hit
    ours = tfmsg.encode(SAMPLE[:n])
    assert ours == bytes(TS.serialize_cdr(_rosbags_message(SAMPLE[:n]),
                                          "tf2_msgs/msg/TFMessage"))
    assert decode_tf(ours) == SAMPLE[:n]


def test_definition_decodes_with_mcap_ros2() -> None:
    dec = DecoderFactory().decoder_for("cdr", Schema(
        id=1, name=tfmsg.TYPE_NAME, encoding="ros2msg", data=tfmsg.definition().encode()))
    assert dec is not None
    msg = dec(tfmsg.encode(SAMPLE))
    got = [(t.header.frame_id, t.child_frame_id, t.transform.translation.z)
           for t in msg.transforms]
    assert got == [(x.parent, x.child, x.translation[2]) for x in SAMPLE]


def test_definition_has_the_rosbag2_layout() -> None:
    text = tfmsg.definition()
    assert text.startswith(tfmsg.MSG_TEXT + "\n" + msgdefs.SEPARATOR
                           + "\nMSG: geometry_msgs/TransformStamped\n")
    # each dependency once, the transitive ones included
    for dep in ("std_msgs/Header", "geometry_msgs/Transform", "builtin_interfaces/Time",
                "geometry_msgs/Vector3", "geometry_msgs/Quaternion"):
        assert text.count(f"MSG: {dep}\n") == 1, dep


def test_type_hash_is_the_real_packages() -> None:
    # rosbags computes REP 2011 hashes from its own type store (it agrees with the
    # installed geometry_msgs hash, checked here), so its tf2_msgs hash is the reference
    assert TS.hash_rihs01("geometry_msgs/msg/TransformStamped") == msgdefs.type_hash(
        "geometry_msgs/msg/TransformStamped")
    assert tfmsg.type_hash() == TS.hash_rihs01(tfmsg.TYPE_NAME)
    # and our hash function reproduces an installed one from its .json
    path = next(p / "share/geometry_msgs/msg/TransformStamped.json"
                for p in msgdefs.share_prefixes()
                if (p / "share/geometry_msgs/msg/TransformStamped.json").is_file())
    doc = json.loads(path.read_text())["type_description_msg"]
    assert tfmsg.rihs01(doc) == msgdefs.type_hash("geometry_msgs/msg/TransformStamped")


@pytest.mark.parametrize("bad", [
    tfmsg.Transform("odom", "base_link", 0, (float("nan"), 0.0, 0.0), (0, 0, 0, 1)),
    tfmsg.Transform("odom", "base\x00link", 0, (0.0, 0.0, 0.0), (0, 0, 0, 1)),
    tfmsg.Transform("odom", "base_link", -1, (0.0, 0.0, 0.0), (0, 0, 0, 1)),
])
def test_encode_refuses_bad_transforms(bad: tfmsg.Transform) -> None:
    with pytest.raises(tfmsg.TFCodecError):
        tfmsg.encode([bad])


def test_quaternion_round_trip() -> None:
    rng = np.random.default_rng(3)
    for rpy in rng.uniform(-3.1, 3.1, (500, 3)):
        R = rotation_from_rpy(*rpy)
        q = quaternion_from_rotation(R)
        assert q[3] >= 0.0 and np.isclose(np.linalg.norm(q), 1.0)
        assert np.allclose(rotation_from_quaternion(*q), R, atol=1e-12)
    # the 180-degree turns, where the trace branch does not apply
    for R in (np.diag([1.0, -1, -1]), np.diag([-1.0, 1, -1]), np.diag([-1.0, -1, 1])):
        assert np.allclose(rotation_from_quaternion(*quaternion_from_rotation(R)), R)


def test_frames_compose_to_the_core_wheel_centres() -> None:
    fr = load_view_rover("eldorado2")
    # every movable joint of El-Dorado II's URDF is drawn: 2 rockers, 4 steering, 4 wheels
    assert sorted(fr.joints) == sorted((*kin.ROCKER_JOINTS, *kin.STEERING_JOINTS,
                                        *kin.WHEEL_JOINTS))
    rng = np.random.default_rng(11)
    for _ in range(50):
        R = rotation_from_rpy(*rng.uniform(-0.4, 0.4, 3))
        pos = rng.uniform(-3.0, 3.0, 3)
        q = rng.uniform(-0.5, 0.5, 2)
        delta = rng.uniform(-1.2, 1.2, 4)
        spin = rng.uniform(-50.0, 50.0, 4)
        # joint_states in another order with an extra joint, as a real driver sends it
        names = ["extra", *reversed(fr.joints)]
        values = [9.0, *reversed([*q, *delta, *spin])]
        tfs = [odom_tf(pos, quaternion_from_rotation(R), 0), *fr.joint_tf(names, values, 0)]
        centres = kin.wheel_centres(pos, R, q)
        axes = kin.wheel_forward_axes(R, q, delta)
        for i, link in enumerate(fr.wheel_links):
            p, Rw = compose(by_child(tfs, link))
            assert np.allclose(p, centres[i], atol=1e-12)
            # the wheel link's x axis, spin undone, is the wheel's rolling direction
            spin_back = rot_y(-spin[i])
            assert np.allclose((Rw @ spin_back)[:, 0], axes[i], atol=1e-12)


def test_frames_refuse_missing_or_bad_joints() -> None:
    fr = load_view_rover("eldorado2")
    names = list(fr.joints)
    with pytest.raises(FrameError, match="rocker_left_joint"):
        fr.joint_tf(names[1:], [0.0] * 9, 0)
    with pytest.raises(FrameError, match="not finite"):
        fr.joint_tf(names, [float("nan")] + [0.0] * 9, 0)
    # a missing wheel joint only leaves the wheel unspun
    assert len(fr.joint_tf(names[:6], [0.0] * 6, 0)) == 10
    with pytest.raises(FrameError):
        odom_tf((0, 0, 0), (0, 0, 0, 0.5), 0)       # not a unit quaternion
