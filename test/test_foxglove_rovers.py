"""The Foxglove view and ``bag enrich`` draw any rover from its rover file: a 6-wheel
rocker-bogie run in the simulator, seen live through the bridge and recorded, shows its
URDF, a transform for every joint and six wheels; the bag tools read the same run with
``--rover``; a bad ``--rover`` is refused in one line."""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as pb
import pytest
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray, String
from visualization_msgs.msg import MarkerArray

from sim_bridge.node import STEER_TOPIC, WHEEL_TOPIC, SimBridgeNode
from slipctl.bag.container.reader import BagReader
from slipctl.cli.main import main as cli
from slipctl.core.kinematics.general import ChainKinematics
from slipctl.core.kinematics.rotations import quaternion_from_rotation, rotation_from_rpy
from slipctl.foxglove import derived as dv
from slipctl.foxglove.bridge import FoxgloveBridge
from slipctl.foxglove.enrich import enrich, rover_for_bag
from slipctl.foxglove.frames import by_child, compose, odom_tf
from slipctl.foxglove.rover_tree import RoverSpecError, load_view_rover
from slipctl.nodes.recorder import Recorder
from slipctl.ros.entry import make_executor
from slipctl.ros.paramspec import NodeParameterError
from test.rosutil import ros_context
from test.support.tf import decode_tf
from test.wsclient import FoxgloveTestClient, wait_for

ROVER = "rocker_bogie6"
PERIODS = 200            # 2 s of simulated time
OMEGA = 2.0              # wheel speed command [rad/s]: 0.15 m/s on the 75 mm wheels
WATCH = ("/odom", "/joint_states", dv.TF_TOPIC, dv.DESCRIPTION_TOPIC, dv.MARKERS_TOPIC)
RECORD = ("/clock", "/odom", "/joint_states", "/sim/contact_normals", "/sim/slip",
          *dv.wrench_topics(6))


def _wheel_joints_in(urdf: str) -> list[str]:
    """Names of the continuous joints of a URDF text."""
    return re.findall(r'<joint name="([^"]+)" type="continuous"', urdf)


@pytest.mark.parametrize("name", ["eldorado2", ROVER, "skid4"])
def test_the_tree_agrees_with_the_core_chain_kinematics(name: str) -> None:
    tree = load_view_rover(name)
    ck = ChainKinematics(tree.model.joint_table())
    rng = np.random.default_rng(5)
    for _ in range(20):
        R = rotation_from_rpy(*rng.uniform(-0.4, 0.4, 3))
        pos = rng.uniform(-3.0, 3.0, 3)
        q = rng.uniform(-0.5, 0.5, ck.table.n_joints)
        # joint_states in another order, with an extra joint, as a real driver sends it
        names, values = ["mast", *reversed(ck.table.names)], [1.0, *reversed(q.tolist())]
        tfs = [odom_tf(pos, quaternion_from_rotation(R), 0, child=tree.base_link),
               *tree.joint_tf(names, values, 0)]
        centres = ck.forward(pos, R, q).wheel_centres
        for i, link in enumerate(tree.wheel_links):
            p, _ = compose(by_child(tfs, link))
            # the same chain (origins times joint motions) two ways, float64: exact
            assert np.allclose(p, centres[i], atol=1e-12)
    # every movable joint of the chains is drawn, wheels included
    assert set(ck.table.names) - set(tree.joints) == set()


def test_el_dorado_wheel_frames_are_the_four_wheel_codes() -> None:
    from slipctl.core.rover.driven import DrivenRover
    from slipctl.core.rover.rover_file import default_rover
    from test.support import eldorado_closed_form as kin

    tree = load_view_rover("eldorado2")
    rover = DrivenRover.from_model(default_rover())
    rng = np.random.default_rng(8)
    for _ in range(20):
        R = rotation_from_rpy(*rng.uniform(-0.3, 0.3, 3))
        pos = rng.uniform(-3.0, 3.0, 3)
        q, delta = rng.uniform(-0.3, 0.3, 2), rng.uniform(-1.0, 1.0, 4)
        values = dict(zip(tree.joints, [*q, *delta, *rng.uniform(-9, 9, 4)], strict=True))
        centres, forward, normals = tree.wheel_frames(pos, R, values)
        # the contact arrows' inputs in closed form: Eq. 15 centres, R Ry(q) Rz(delta) x
        # headings, and the controller's TRIANGLE normals (general kinematics)
        assert np.allclose(centres, kin.wheel_centres(pos, R, q), atol=1e-12)
        assert np.allclose(forward, kin.wheel_forward_axes(R, q, delta), atol=1e-12)
        qv, _ = rover.joint_vectors([values[j] for j in rover.chain_joints], None)
        assert np.allclose(normals, rover.kinematics.contact_normals(R, qv), atol=1e-12)


def test_a_bad_rover_is_refused_naming_it(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(RoverSpecError, match=r"'no_such_rover'.*shipped: eldorado2"):
        load_view_rover("no_such_rover")
    old = tmp_path / "old_preset.yaml"           # the rover preset form, gone with issue 27
    old.write_text("rover:\n  name: X\n  geometry: {l: 0.25, d: 0.22, h: 0.2}\n")
    with pytest.raises(RoverSpecError, match=r"old_preset\.yaml has 'rover:' without "
                       r"'urdf:'.*rover file"):
        load_view_rover(str(old))
    broken = tmp_path / "broken.yaml"
    broken.write_text("rover:\n  urdf: missing.urdf\n  wheel: ElDoradoII\n  soil: x\n")
    for argv in (["view", "--rover", "no_such_rover"],
                 ["bag", "enrich", str(tmp_path / "x.mcap"), "--rover", str(broken)]):
        assert cli(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and argv[-1] in err[0] and "Traceback" not in err[0]
    with ros_context() as ctx, pytest.raises(NodeParameterError, match="no_such_rover"):
        FoxgloveBridge(context=ctx, parameter_overrides=[
            Parameter("port", value=0), Parameter("rover", value="no_such_rover")])


def test_rover_auto_draws_the_graphs_robot_description() -> None:
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from test.rosutil import spin_until

    # a real rover's driver: no simulator, a latched /robot_description (the skid-steer's)
    text = (Path(load_view_rover("skid4").model.urdf_path or "")).read_text()
    with ros_context() as ctx:
        driver = Node("driver", context=ctx)
        pub = driver.create_publisher(String, "/robot_description", QoSProfile(
            depth=1, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL))
        pub.publish(String(data=text))
        fox = FoxgloveBridge(context=ctx, parameter_overrides=[
            Parameter("port", value=0), Parameter("terrain", value="none"),
            Parameter("param_nodes", value=[""]), Parameter("discovery_period", value=0.1)])
        ex = make_executor("events", context=ctx)
        for n in (driver, fox):
            ex.add_node(n)
        assert fox.derived.frames.name == "ElDoradoII"          # until the driver tells
        assert spin_until(ex, lambda: fox.derived.frames.urdf == text, 10.0)
        assert fox.derived.n_wheels == 4 and fox.derived.frames.joints == tuple(
            f"wheel_{c}_joint" for c in ("fl", "rl", "rr", "fr"))
        ex.shutdown()
        fox.destroy_node()
        driver.destroy_node()


class _Commander(Node):
    """One wheel command (all wheels at OMEGA) and zero steering per /odom."""

    def __init__(self, n_wheels: int, n_steering: int, **kwargs: Any) -> None:
        super().__init__("commander", **kwargs)
        self._w = Float64MultiArray(data=[OMEGA] * n_wheels)
        self._s = Float64MultiArray(data=[0.0] * n_steering)
        self._pw = self.create_publisher(Float64MultiArray, WHEEL_TOPIC, 10)
        self._ps = self.create_publisher(Float64MultiArray, STEER_TOPIC, 10)
        self.create_subscription(Odometry, "/odom", self._on_odom, 10)

    def _on_odom(self, _msg: Odometry) -> None:
        self._ps.publish(self._s)
        self._pw.publish(self._w)


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    bag = tmp_path_factory.mktemp("six") / "six.mcap"
    with ros_context() as ctx:
        sim = SimBridgeNode(context=ctx, parameter_overrides=[
            Parameter("rover", value=ROVER), Parameter("mode", value="lockstep")])
        rv = sim.world.rover
        fox = FoxgloveBridge(context=ctx, parameter_overrides=[
            Parameter("port", value=0), Parameter("derived_rate", value=0.0),
            Parameter("discovery_period", value=0.2), Parameter("rover", value=ROVER),
            Parameter("terrain", value="none"), Parameter("param_nodes", value=[""])])
        # the default, rover auto: asks sim_bridge which rover it plays
        auto = FoxgloveBridge(context=ctx, parameter_overrides=[
            Parameter("port", value=0), Parameter("param_nodes", value=[""])])
        rec = Recorder(context=ctx, parameter_overrides=[
            Parameter("output", value=str(bag)), Parameter("topics", value=list(RECORD)),
            Parameter("discovery_period", value=0.1)])
        nodes = [sim, _Commander(len(rv.wheel_joints), len(rv.steering_joints), context=ctx),
                 fox, auto, rec]
        ex = make_executor("events", context=ctx)
        for n in nodes:
            ex.add_node(n)
        client = FoxgloveTestClient(fox.port)
        client.subscribe(*WATCH)

        def spin() -> None:
            ex.spin_once(timeout_sec=0.02)

        ready = wait_for(lambda: client.subscribed() >= set(WATCH)
                         and set(WATCH) <= fox.server.subscribed()
                         and set(rec.recording()) >= set(RECORD) - {"/sim/slip"}, 20.0, spin)
        wait_for(lambda: False, 0.5, spin)      # ROS subscriptions matched
        truth: dict[int, np.ndarray] = {}
        cid, body = sim.world.client_id, sim.world.body_id
        wheels = [sim.world.joint_index(j) for j in fox.derived.frames.wheel_joints]
        for _ in range(PERIODS):
            st = sim.world.state()
            links = pb.getLinkStates(body, wheels, physicsClientId=cid)
            truth[round(st.time * 1e9)] = np.array([lk[4] for lk in links])
            sim.step_period(ex)
        wait_for(lambda: False, 0.5, spin)      # the last messages reach the client
        client.close()
        auto_name = auto.derived.frames.name
        rec.destroy_node()
        nodes.remove(rec)
        yield {"ready": ready, "client": client, "truth": truth, "bridge": fox, "bag": bag,
               "auto": auto_name, "wheel_joints": rv.wheel_joints}
        ex.shutdown()
        for n in reversed(nodes):
            n.destroy_node()


def test_the_view_serves_the_six_wheel_urdf(session: dict[str, Any]) -> None:
    assert session["ready"]
    rx = session["client"].rx.messages
    urdf = deserialize_message(rx[dv.DESCRIPTION_TOPIC][0][1], String).data
    assert urdf == (Path(load_view_rover(ROVER).model.urdf_path or "")).read_text()
    assert sorted(_wheel_joints_in(urdf)) == sorted(session["wheel_joints"])
    assert len(session["wheel_joints"]) == 6
    # rover auto: the bridge asked the simulator and draws the same rover
    assert session["auto"] == ROVER


def test_the_view_publishes_a_transform_for_every_joint(session: dict[str, Any]) -> None:
    msgs = session["client"].rx.messages[dv.TF_TOPIC]
    tree = session["bridge"].derived.frames
    assert len(msgs) > 0.5 * PERIODS and len(tree.wheel_links) == 6
    worst, checked = 0.0, 0
    full = {"base_link", *(tree.model.urdf.joint(j).child for j in tree.joints)}
    decoded = [decode_tf(data) for _, data in msgs]
    # odom -> base_link from the first odometry; the joints once the first joint states
    # reached the view (on a loaded machine a period or two later), then in every message
    first = next(i for i, tfs in enumerate(decoded) if {t.child for t in tfs} == full)
    assert first <= 5, first
    for tfs in decoded[first:]:
        # odom -> base_link and the 14 joints: 2 rockers, 2 bogies, 4 steering, 6 wheels
        assert {t.child for t in tfs} == full
        assert len(tfs) == 15
        base = next(t for t in tfs if t.child == "base_link")
        wheels = session["truth"].get(base.stamp_ns)
        if wheels is None:
            continue
        checked += 1
        for i, link in enumerate(tree.wheel_links):
            p, _ = compose(by_child(tfs, link))
            worst = max(worst, float(np.abs(p - wheels[i]).max()))
    # the transform chain against pybullet's own wheel link frames: the simulated joints
    # are stiff constraints, so they agree to well below 1 mm
    print(f"6-wheel /tf vs pybullet wheel links: worst {worst:.2e} m over {checked}")
    assert checked > 0.5 * PERIODS and worst < 1e-3, worst


def test_the_view_draws_six_contact_force_arrows(session: dict[str, Any]) -> None:
    msgs = session["client"].rx.messages[dv.MARKERS_TOPIC]
    assert msgs
    arrays = [deserialize_message(data, MarkerArray) for _, data in msgs]
    assert {len([m for m in a.markers if m.ns == "wheel_force"]) for a in arrays} == {6}


def test_the_six_wheel_bag_is_enriched(session: dict[str, Any], tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "six_enriched.mcap"
    rep = enrich(session["bag"], out, rover=load_view_rover(ROVER))
    with BagReader(out) as r:
        n_odom = r.stats.per_channel[r.topics()["/odom"].id]
        assert rep.added[dv.TF_TOPIC] == n_odom > 0.9 * PERIODS
        assert rep.added[dv.MARKERS_TOPIC] > 0 and rep.skipped == {}
        wheels: set[int] = set()
        for m in r.messages(topics=[dv.TF_TOPIC]):
            tfs = decode_tf(m.data)
            links = {t.child for t in tfs} & set(load_view_rover(ROVER).wheel_links)
            wheels.add(len(links))
        assert wheels == {6}
    # without --rover, a bag with a /robot_description (the enriched one) is drawn from
    # it (its wheels in the URDF's order); 'bag' requires one
    assert sorted(rover_for_bag(out, None).wheel_joints) == sorted(session["wheel_joints"])
    assert rover_for_bag(session["bag"], None).name == "ElDoradoII"
    with pytest.raises(RoverSpecError, match="no /robot_description"):
        rover_for_bag(session["bag"], "bag")
    # the command line, with a shipped rover's name
    out2 = tmp_path / "cli.mcap"
    assert cli(["bag", "enrich", str(session["bag"]), "-o", str(out2), "--rover", ROVER,
                "--terrain", "none"]) == 0
    assert "/tf" in capsys.readouterr().out


def test_bag_slip_reads_the_six_wheel_run_with_rover(session: dict[str, Any],
                                                     capsys: pytest.CaptureFixture[str]
                                                     ) -> None:
    assert cli(["bag", "slip", str(session["bag"]), "--rover", ROVER, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert list(d["wheels"]) == list(session["wheel_joints"])
    # the offline estimate (Eq. 3 from /odom and the six wheel speeds) against the
    # simulator's own slips of the run, recorded in the bag: the same within 0.01
    with BagReader(session["bag"]) as r:
        dec = r.decoder(r.topics()["/sim/slip"])
        truth = np.array([dec(m.data)["data"] for m in r.messages(topics=["/sim/slip"])])
    assert truth.shape[1] == 6
    medians = np.median(truth[len(truth) // 5:], axis=0)      # after the first 0.4 s
    for j, m in zip(session["wheel_joints"], medians, strict=True):
        assert d["wheels"][j]["median"] == pytest.approx(m, abs=0.01), j
    # --rover is --description: the same figures
    assert cli(["bag", "slip", str(session["bag"]), "--description", ROVER, "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == d


def test_the_layout_has_a_line_per_wheel(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    from slipctl.foxglove.layout import layout_text

    # the shipped layout is the generated one for El-Dorado II
    el = load_view_rover("eldorado2")
    doc = Path(__file__).resolve().parent.parent / "docs" / "foxglove-layout.json"
    assert doc.read_text() == layout_text(el.name, el.wheel_joints, el.base_link)
    out = tmp_path / "six.json"
    assert cli(["view", "--rover", ROVER, "--layout", str(out)]) == 0
    assert "6 wheels" in capsys.readouterr().out
    cfg = json.loads(out.read_text())["configById"]
    tree = load_view_rover(ROVER)
    for panel, topic in (("Plot!slips", "/slip_estimator/slip"),
                         ("Plot!wheels", "/wheel_velocity_controller/commands")):
        paths = [p["value"] for p in cfg[panel]["paths"]]
        assert paths == [f"{topic}.data[{i}]" for i in range(6)]
        assert all(j in cfg[panel]["title"] for j in tree.wheel_joints)
    assert cfg["3D!rover"]["layers"]["urdf"]["label"] == ROVER
