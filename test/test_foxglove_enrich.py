"""``slipctl bag enrich``: a recorded sim run and a foreign (rosbags-written, real-rover
shaped) bag get /tf, /tf_static, /robot_description and the terrain; every enriched bag
still reads in rosbags and mcap_ros2, and its transforms agree with the core forward
kinematics within 1 mm."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from slipctl.bag.container.reader import BagReader
from slipctl.cli.main import main as cli
from slipctl.core.kinematics.rotations import rotation_from_quaternion
from slipctl.core.terrain.heightfield import load_terrain
from slipctl.experiments.engine.runner import run_closed_loop
from slipctl.experiments.engine.spec import RunSpec
from slipctl.foxglove import derived as dv
from slipctl.foxglove.enrich import EnrichError, enrich
from slipctl.foxglove.frames import by_child, compose
from slipctl.foxglove.rover_tree import load_view_rover
from test.support import eldorado_closed_form as kin

TS = get_typestore(Stores.ROS2_JAZZY)
ROVER = load_view_rover("eldorado2")       # El-Dorado II's tree, its rover file's URDF


@pytest.fixture(scope="module")
def sim_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("run") / "ratio.mcap"
    # the wheel wrenches too (experiment runs record only what their metrics read):
    # the enriched bag draws them as force arrows
    topics = ["/clock", "/joint_states", "/odom", "/wheel_velocity_controller/commands",
              "/steering_position_controller/commands", "/sim/slip",
              *(f"/sim/wheel_wrench/wheel_{i}" for i in range(1, 5))]
    run_closed_loop(RunSpec(terrain="bumped_unsymmetrical", method="RATIO", t_limit=2.0,
                            bag=str(path), domain_id=int(os.environ["ROS_DOMAIN_ID"]),
                            overrides=(("recorder.topics", tuple(topics)),)))
    return path


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _rosbags_messages(path: Path, topics: set[str]) -> dict[str, list[tuple[int, Any]]]:
    """Every message of ``topics`` deserialized by rosbags (its own tf2_msgs types)."""
    out: dict[str, list[tuple[int, Any]]] = {t: [] for t in topics}
    with AnyReader([path], default_typestore=TS) as reader:
        conns = [c for c in reader.connections if c.topic in topics]
        for conn, t, raw in reader.messages(connections=conns):
            out[conn.topic].append((t, reader.deserialize(raw, conn.msgtype)))
    return out


def _mcap_ros2_topics(path: Path) -> dict[str, int]:
    counts: dict[str, int] = {}
    with path.open("rb") as f:
        for _, channel, _, _ in make_reader(f, decoder_factories=[DecoderFactory()]
                                            ).iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts


def _fk_error(path: Path) -> tuple[float, int]:
    """Largest |wheel centre from the bag's /tf chain - core FK from the bag's /odom and
    /joint_states| [m] over the run, and how many /tf messages were checked."""
    msgs = _rosbags_messages(path, {"/odom", "/joint_states", "/tf"})
    joints = {(m.header.stamp.sec, m.header.stamp.nanosec): m for _, m in msgs["/joint_states"]}
    odoms = {(m.header.stamp.sec, m.header.stamp.nanosec): m for _, m in msgs["/odom"]}
    worst, checked = 0.0, 0
    for _, tf in msgs["/tf"]:
        from slipctl.foxglove.tfmsg import Transform

        table = {t.child_frame_id: Transform(
            t.header.frame_id, t.child_frame_id, 0,
            (t.transform.translation.x, t.transform.translation.y, t.transform.translation.z),
            (t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
             t.transform.rotation.w)) for t in tf.transforms}
        base = next(t for t in tf.transforms if t.child_frame_id == "base_link")
        wheel = next(t for t in tf.transforms if t.child_frame_id == "wheel_1")
        od = odoms[(base.header.stamp.sec, base.header.stamp.nanosec)]
        js = joints[(wheel.header.stamp.sec, wheel.header.stamp.nanosec)]
        pos = dict(zip(js.name, js.position, strict=True))
        q = [pos[j] for j in kin.ROCKER_JOINTS]
        o, p = od.pose.pose.orientation, od.pose.pose.position
        R = rotation_from_quaternion(o.x, o.y, o.z, o.w)
        centres = kin.wheel_centres([p.x, p.y, p.z], R, q)
        for i in range(4):
            c, _ = compose(by_child(table, f"wheel_{i + 1}"))
            worst = max(worst, float(np.abs(c - centres[i]).max()))
        checked += 1
    return worst, checked


def test_sim_bag_enriched(sim_bag: Path, tmp_path: Path) -> None:
    before = _digest(sim_bag)
    out = tmp_path / "enriched.mcap"
    rep = enrich(sim_bag, out, rover=ROVER, terrain=load_terrain("bumped_unsymmetrical"))
    assert _digest(sim_bag) == before                       # input untouched
    with BagReader(sim_bag) as a, BagReader(out) as b:
        n_odom = a.stats.per_channel[a.topics()["/odom"].id]
        assert b.problems == []
        assert set(a.topics()) < set(b.topics())
        # every original message copied, one /tf per /odom, the latched ones once
        assert rep.copied == a.stats.message_count
        assert b.stats.per_channel[b.topics()["/tf"].id] == n_odom
        for t in (dv.TF_STATIC_TOPIC, dv.DESCRIPTION_TOPIC, dv.TERRAIN_TOPIC):
            assert b.stats.per_channel[b.topics()[t].id] == 1
        meta = b.topics()[dv.DESCRIPTION_TOPIC].metadata["offered_qos_profiles"]
        assert "durability: transient_local" in meta
        assert b.type_of(b.topics()["/tf"]) == "tf2_msgs/msg/TFMessage"
    # independent readers decode everything
    counts = _mcap_ros2_topics(out)
    assert counts["/tf"] == n_odom and counts[dv.MARKERS_TOPIC] > 0
    worst, checked = _fk_error(out)
    assert checked == n_odom
    # same kinematics, float64 all the way: far below the 1 mm requirement
    assert worst < 1e-3, worst


def test_output_is_refused_when_it_exists_or_is_the_input(sim_bag: Path,
                                                          tmp_path: Path) -> None:
    out = tmp_path / "x.mcap"
    out.write_bytes(b"keep me")
    with pytest.raises(EnrichError, match="exists"):
        enrich(sim_bag, out, rover=ROVER)
    assert out.read_bytes() == b"keep me"
    with pytest.raises(EnrichError, match="overwrite"):
        enrich(sim_bag, sim_bag, rover=ROVER, overwrite=True)
    enrich(sim_bag, out, rover=ROVER, overwrite=True)
    with BagReader(out) as r:
        assert "/tf" in r.topics() and "/terrain/mesh" not in r.topics()


def _foreign_bag(path: Path, n: int = 50) -> Path:
    """A rosbags-written bag shaped like a real rover's: joint_states with the joints in
    another order plus extras, odometry from a VO node, one broken message each."""
    t = TS.types
    Time, Header = t["builtin_interfaces/msg/Time"], t["std_msgs/msg/Header"]
    names = ["imu_gimbal", *reversed([*kin.ROCKER_JOINTS, *kin.STEERING_JOINTS,
                                      *kin.WHEEL_JOINTS])]
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        js = w.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=TS)
        od = w.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=TS)
        for k in range(n):
            ns = 1_700_000_000_000_000_000 + k * 50_000_000
            stamp = Time(ns // 10 ** 9, ns % 10 ** 9)
            q = 0.1 * np.sin(0.2 * k)
            pos = np.array([0.0, *reversed([q, -q, 0.1, 0.1, -0.1, -0.1,
                                            0.5 * k, 0.5 * k, 0.5 * k, 0.5 * k])])
            if k == 7:
                pos[3] = np.nan                                  # a broken sample
            msg = t["sensor_msgs/msg/JointState"](Header(stamp, ""), names, pos,
                                                  np.zeros(11), np.zeros(11))
            w.write(js, ns, TS.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
            yaw = 0.01 * k
            quat = (0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)) if k != 9 else (0, 0, 0, 0)
            pose = t["geometry_msgs/msg/Pose"](t["geometry_msgs/msg/Point"](0.02 * k, 0, 0.3),
                                               t["geometry_msgs/msg/Quaternion"](*quat))
            twist = t["geometry_msgs/msg/Twist"](t["geometry_msgs/msg/Vector3"](0, 0, 0),
                                                 t["geometry_msgs/msg/Vector3"](0, 0, 0))
            o = t["nav_msgs/msg/Odometry"](
                Header(stamp, "odom"), "base_link",
                t["geometry_msgs/msg/PoseWithCovariance"](pose, np.zeros(36)),
                t["geometry_msgs/msg/TwistWithCovariance"](twist, np.zeros(36)))
            w.write(od, ns + 1, TS.serialize_cdr(o, "nav_msgs/msg/Odometry"))
    return path


def test_foreign_bag_enriched(tmp_path: Path) -> None:
    src = _foreign_bag(tmp_path / "rover_bag")
    out = tmp_path / "rover_enriched.mcap"
    rep = enrich(src, out, rover=ROVER, terrain=None)
    # the broken quaternion's /odom gives no /tf; the NaN joint sample is skipped when
    # the next /odom needs it (and /tf for that one is dropped)
    assert rep.skipped == {"/odom": 2}
    assert rep.added["/tf"] == 48 and dv.TERRAIN_TOPIC not in rep.added
    msgs = _rosbags_messages(out, {"/tf", "/robot_description", "/odom"})
    assert len(msgs["/odom"]) == 50 and len(msgs["/tf"]) == 48
    assert "<robot" in msgs["/robot_description"][0][1].data
    assert _mcap_ros2_topics(out)["/tf"] == 48
    worst, checked = _fk_error(out)
    assert checked == 48 and worst < 1e-3


def test_cli_enrich(sim_bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cli.mcap"
    assert cli(["bag", "enrich", str(sim_bag), "-o", str(out), "--terrain",
                "bumped_unsymmetrical"]) == 0
    assert "/tf" in capsys.readouterr().out
    # again: refused, one line, exit 2
    assert cli(["bag", "enrich", str(sim_bag), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "exists" in err[0]
    assert cli(["bag", "enrich", str(tmp_path / "missing.mcap")]) == 2
