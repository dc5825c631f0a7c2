"""Bag format: definitions, QoS text, round trips of every message type, two other readers."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from rclpy.serialization import deserialize_message, serialize_message

from slipctl.bag.container.reader import BagReader
from slipctl.bag.container.writer import BagWriter, QosProfile, qos_yaml
from slipctl.bag.decoding import msgdefs
from slipctl.bag.decoding.decode import DecodeError, decoder_for, flatten
from slipctl.ros.msgtypes import message_class
from test.support.messages import plain
from test.support.synthetic import SynthRun, topic_set, write_bag

SEP = "=" * 80


def test_full_definition_layout_matches_rosbag2() -> None:
    text = msgdefs.full_definition("sensor_msgs/msg/JointState")
    root = msgdefs.msg_text("sensor_msgs/msg/JointState")
    assert text.startswith(root)
    # JointState -> std_msgs/Header -> builtin_interfaces/Time, each after a separator
    assert text.count(SEP) == 2
    assert f"\n{SEP}\nMSG: std_msgs/Header\n" in text
    assert f"\n{SEP}\nMSG: builtin_interfaces/Time\n" in text
    assert text.index("MSG: std_msgs/Header") < text.index("MSG: builtin_interfaces/Time")


def test_full_definition_dedups_and_sorts_dependencies() -> None:
    text = msgdefs.full_definition("nav_msgs/msg/Odometry")
    headers = [ln[5:] for ln in text.splitlines() if ln.startswith("MSG: ")]
    assert len(headers) == len(set(headers))
    # Odometry's own deps in sorted order: PoseWithCovariance < TwistWithCovariance < Header
    assert headers.index("geometry_msgs/PoseWithCovariance") < headers.index(
        "geometry_msgs/TwistWithCovariance") < headers.index("std_msgs/Header")
    # bare "Point" inside geometry_msgs/Pose resolves to geometry_msgs/Point
    assert "geometry_msgs/Point" in headers and "geometry_msgs/Vector3" in headers


def test_missing_definition_is_a_clear_error() -> None:
    with pytest.raises(msgdefs.MessageDefinitionError, match="no_such_pkg"):
        msgdefs.full_definition("no_such_pkg/msg/Thing")
    with pytest.raises(msgdefs.MessageDefinitionError, match="not pkg/msg/Type"):
        msgdefs.split_type("JointState")


def test_type_hash_from_installed_json() -> None:
    h = msgdefs.type_hash("std_msgs/msg/Float64")
    assert h.startswith("RIHS01_") and len(h) == 7 + 64


def test_qos_yaml_is_rosbag2_text() -> None:
    text = qos_yaml([QosProfile(depth=7, reliability="best_effort")])
    assert text.splitlines()[:4] == ["- history: keep_last", "  depth: 7",
                                     "  reliability: best_effort", "  durability: volatile"]
    assert "  deadline:\n    sec: 9223372036\n    nsec: 854775807" in text
    assert text.endswith("avoid_ros_namespace_conventions: false")
    assert qos_yaml([]) == "[]"
    with pytest.raises(ValueError, match="reliability"):
        QosProfile(reliability="sometimes")


ALL_TYPES = sorted({tp.type_name for tp in topic_set(estimator=True)})


@pytest.mark.parametrize("topic", [tp.topic for tp in topic_set(estimator=True)])
def test_round_trip_every_topic_type(tmp_path: Path, topic: str) -> None:
    """write -> read -> decode gives back exactly the message rclpy serialized."""
    tp = {t.topic: t for t in topic_set(estimator=True)}[topic]
    msg = SynthRun().message(topic, 1.2345)
    data = serialize_message(msg)
    with BagWriter(tmp_path / "b.mcap") as w:
        w.add_topic(topic, tp.type_name)
        w.write(topic, data, 10, 5)
    with BagReader(tmp_path / "b.mcap") as r:
        assert r.problems == []
        [(raw, dec)] = list(r.decoded())
    assert (raw.log_time, raw.publish_time, raw.data) == (10, 5, data)
    assert plain(dec) == plain(msg)
    assert plain(deserialize_message(raw.data, message_class(tp.type_name))) == plain(msg)


def test_decoder_rejects_bad_data() -> None:
    dec = decoder_for("sensor_msgs/msg/JointState",
                      msgdefs.full_definition("sensor_msgs/msg/JointState"))
    with pytest.raises(DecodeError, match="too short"):
        dec(b"\x00")
    good = serialize_message(SynthRun().message("/joint_states", 0.5))
    with pytest.raises(DecodeError):
        dec(good[: len(good) // 2])


@pytest.fixture(scope="module")
def synth_bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, int]]:
    d = tmp_path_factory.mktemp("synth") / "run"
    counts = write_bag(str(d / "run_0.mcap"), duration=0.5, metadata_yaml=True,
                       topics=topic_set(estimator=True))
    return d, counts


def _ours(path: Path) -> dict[str, list]:
    out: dict[str, list] = {}
    with BagReader(path) as r:
        for raw, msg in r.decoded():
            out.setdefault(raw.channel.topic, []).append(plain(msg))
    return out


def _rosbags(path: Path) -> tuple[dict[str, list], dict[str, str]]:
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.EMPTY)
    out: dict[str, list] = {}
    types: dict[str, str] = {}
    with Reader(path) as reader:
        for c in reader.connections:
            store.register(get_types_from_msg(c.msgdef.data, c.msgtype))
            types[c.topic] = c.msgtype
        for c, _t, raw in reader.messages():
            out.setdefault(c.topic, []).append(plain(store.deserialize_cdr(raw, c.msgtype)))
    return out, types


def _mcap_ros2(path: Path) -> dict[str, list]:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out: dict[str, list] = {}
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _s, ch, _m, dec in reader.iter_decoded_messages(log_time_order=False):
            out.setdefault(ch.topic, []).append(plain(dec))
    return out


def assert_three_readers_agree(bag_dir: Path, mcap: Path, expected: dict[str, int]) -> None:
    """Our reader, rosbags (file and directory form) and mcap_ros2 decode the same."""
    ours = _ours(mcap)
    rb_file, types = _rosbags(mcap)
    m2 = _mcap_ros2(mcap)
    counts = {t: len(v) for t, v in ours.items() if t in expected}
    assert counts == expected
    for topic in expected:
        assert rb_file[topic] == ours[topic], topic
        assert m2[topic] == ours[topic], topic
    if (bag_dir / "metadata.yaml").exists():
        rb_dir, types_dir = _rosbags(bag_dir)
        assert {t: len(v) for t, v in rb_dir.items() if t in expected} == expected
        assert types_dir == types


def test_rosbags_and_mcap_ros2_read_our_bag(synth_bag: tuple[Path, dict[str, int]]) -> None:
    d, counts = synth_bag
    # 0.5 s: 500 /clock at 1 kHz, 50 of each 100 Hz topic
    assert counts["/clock"] == 500 and counts["/odom"] == 50
    assert_three_readers_agree(d, d / "run_0.mcap", counts)


def test_rosbag2_metadata_record_and_yaml(synth_bag: tuple[Path, dict[str, int]]) -> None:
    import yaml

    d, counts = synth_bag
    with BagReader(d / "run_0.mcap") as r:
        meta = r.rosbag2_metadata()
        assert r.has_summary and r.profile == "ros2"
        assert {r.schemas[c.schema_id].encoding for c in r.channels.values()} == {"ros2msg"}
        assert all("offered_qos_profiles" in c.metadata for c in r.channels.values())
    assert meta is not None and meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["message_count"] == sum(counts.values())
    per = {t["topic_metadata"]["name"]: t["message_count"]
           for t in meta["topics_with_message_count"]}
    assert per == counts
    side = yaml.safe_load((d / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert side == meta


def _parameter_event() -> Any:
    """rcl_interfaces/ParameterEvent: bools, byte/bool/int/double/string arrays, nesting."""
    from rcl_interfaces.msg import Parameter, ParameterEvent, ParameterValue

    v = ParameterValue(type=2, bool_value=True, bool_array_value=[True, False, True],
                       byte_array_value=[b"\x01", b"\x02"], integer_array_value=[3, -4],
                       double_array_value=[0.5], string_array_value=["a", "bc"])
    msg = ParameterEvent(node="/n", new_parameters=[Parameter(name="p", value=v)])
    msg.stamp.sec, msg.stamp.nanosec = 7, 9
    return msg


def _decode_parameter_event(data: bytes) -> Any:
    return decoder_for("rcl_interfaces/msg/ParameterEvent",
                       msgdefs.full_definition("rcl_interfaces/msg/ParameterEvent"))(data)


def test_decoder_handles_bool_arrays_and_nested_sequences() -> None:
    msg = _parameter_event()
    assert plain(_decode_parameter_event(serialize_message(msg))) == plain(msg)


def test_flatten_gives_every_numeric_leaf_by_its_path() -> None:
    # the CSV columns of `bag export`: nested fields joined by ".", array elements by
    # "[i]", bools and integers as floats, strings (node, name, string arrays) left out
    v = "new_parameters[0].value."
    assert flatten(_decode_parameter_event(serialize_message(_parameter_event()))) == {
        "stamp.sec": 7.0, "stamp.nanosec": 9.0, v + "type": 2.0, v + "bool_value": 1.0,
        v + "integer_value": 0.0, v + "double_value": 0.0,
        v + "byte_array_value[0]": 1.0, v + "byte_array_value[1]": 2.0,
        v + "bool_array_value[0]": 1.0, v + "bool_array_value[1]": 0.0,
        v + "bool_array_value[2]": 1.0, v + "integer_array_value[0]": 3.0,
        v + "integer_array_value[1]": -4.0, v + "double_array_value[0]": 0.5}
    assert flatten({"x": 1.5}, prefix="odom") == {"odom.x": 1.5}
