"""The rover in force does not change under a moving rover (issue 28 item 5): the rule
(slipctl.core.control.rover_change) and the three nodes that watch /robot_description
(inverse kinematics, slip estimator, wheel command mux) through its one glue,
slipctl.ros.rover_source.DescriptionWatch.

The issue's case, in-process: a rocker_bogie6 driving (its joint states at 50 Hz, the
wheels at 1.3 rad/s, 0.098 m/s on r = 0.075 m), and a second publisher on
/robot_description (a second robot's robot_state_publisher in the same domain) offering
the same rover with 1.5x wheel radii.  Not taken while moving; at standstill taken only
with follow_robot_description:=true; every change and every refusal a WARN of the
node's rover status on /diagnostics and one log line."""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import SetBool

from slipctl.core.control.rover_change import (
    RoverFacts,
    Verdict,
    at_rest,
    joints_at_rest,
    judge_description,
)
from slipctl.core.inputs.joints import JointHistory
from slipctl.core.rover.driven import DrivenRover
from slipctl.core.rover.rover_file import default_rover, rover_from_urdf_text
from slipctl.core.validation import ParameterError
from slipctl.nodes.inverse_kinematics import InverseKinematicsNode
from slipctl.nodes.slip_estimator import SlipEstimatorNode
from slipctl.nodes.wheel_command_mux import WheelCommandMuxNode
from slipctl.ros.rover_source import description_qos, load_rover_param
from test.rosutil import make_executor, ros_context, spin_for, spin_until
from test.test_controller_nodes import TARGETS, MuxRig
from test.test_node_health import Diagnostics

NODES = [InverseKinematicsNode, SlipEstimatorNode, WheelCommandMuxNode]
OMEGA = 1.3                      # [rad/s] 0.098 m/s on rocker_bogie6's r = 0.075 m


def _urdf(name: str) -> str:
    text = load_rover_param("test", name).urdf_text if name else default_rover().urdf_text
    assert text is not None
    return text


def _wheels_scaled(text: str, factor: float = 1.5) -> str:
    """``text`` with every wheel cylinder's radius times ``factor`` (the same joints)."""
    out, n = re.subn(r'<cylinder radius="([0-9.]+)"',
                     lambda m: f'<cylinder radius="{float(m.group(1)) * factor:g}"', text)
    assert n >= 4, "no wheel cylinders found"
    return out


BOGIE = _urdf("rocker_bogie6")
BOGIE_BIG = _wheels_scaled(BOGIE)
ELDORADO = _urdf("")


def _driven(text: str) -> DrivenRover:
    return DrivenRover.from_model(rover_from_urdf_text(text))


@pytest.fixture
def ctx() -> Iterator[Context]:
    with ros_context() as c:
        yield c


@pytest.fixture
def graph_of(ctx: Context) -> Iterator[Callable[..., Graph]]:
    """Graphs made for a test, closed after it: no latched /robot_description of this
    test reaches a later one's nodes."""
    made: list[Graph] = []

    def make(node_class: Any, **params: Any) -> Graph:
        made.append(Graph(ctx, node_class, **params))
        return made[-1]
    yield make
    for g in made:
        g.close()


class Graph:
    """One controller node (no rover parameter), the driver (its joint states and its
    /robot_description) and a second robot's /robot_description publisher."""

    def __init__(self, ctx: Context, node_class: Any, **params: Any) -> None:
        self.node = node_class(context=ctx, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()])
        self.probe = Node("driver", context=ctx)
        self.second = Node("second_robot", context=ctx)
        self.diag = Diagnostics(self.probe)
        self.joints = self.probe.create_publisher(JointState, "/joint_states", 10)
        self.desc = self.probe.create_publisher(String, "/robot_description",
                                                description_qos())
        self.desc2 = self.second.create_publisher(String, "/robot_description",
                                                  description_qos())
        self.ex = make_executor(ctx, self.node, self.probe, self.second)
        self.omega = 0.0
        self.driver_rover = _driven(BOGIE)

    def close(self) -> None:
        self.ex.shutdown()
        for n in (self.node, self.probe, self.second):
            n.destroy_node()

    def rover(self) -> DrivenRover:
        node = self.node
        for core in ("_solver", "_tracker"):
            if hasattr(node, core):
                return getattr(node, core).rover
        return node._rover

    def drive(self, seconds: float) -> None:
        """The driver's joint states every 20 ms for ``seconds``, wheels at ``omega``."""
        r = self.driver_rover
        names = [*r.required_joints, *r.other_joints]
        wheels = set(r.wheel_joints)
        for _ in range(max(1, round(seconds / 0.02))):
            j = JointState()
            j.header.stamp = self.probe.get_clock().now().to_msg()
            j.name = names
            j.position = [0.0] * len(names)
            j.velocity = [self.omega if n in wheels else 0.0 for n in names]
            j.effort = [0.0] * len(names)
            self.joints.publish(j)
            spin_for(self.ex, 0.02, step=0.005)

    def rover_status(self) -> DiagnosticStatus:
        return self.diag.latest(f"{self.node.get_name()}: rover") or DiagnosticStatus()

    def says(self, text: str) -> bool:
        """Spin until the node's rover status says ``text`` at WARN (5 s at most)."""
        return spin_until(self.ex, lambda: text in self.rover_status().message and
                          self.rover_status().level == DiagnosticStatus.WARN, timeout=5.0)

    def own_description_taken(self) -> DrivenRover:
        """The driver's rocker_bogie6, at rest: the first description, taken."""
        self.drive(0.3)
        self.desc.publish(String(data=BOGIE))
        assert spin_until(self.ex, lambda: self.rover().name == "rocker_bogie6", 10.0)
        assert self.says("rover changed from ElDoradoII to rocker_bogie6")
        return self.rover()


def _lines(text: str, node: str, out: str) -> int:
    return sum(1 for line in out.splitlines() if f"[{node}]" in line and text in line)


# ------------------------------------------------------------------ the rule, pure
def _facts(**kw: Any) -> RoverFacts:
    base: dict[str, Any] = {"taken": 1, "follow": False, "active": True,
                            "commanding": False, "joints_at_rest": True}
    return RoverFacts(**{**base, **kw})


def test_the_rule() -> None:
    bogie, big, eldorado = _driven(BOGIE), _driven(BOGIE_BIG), _driven(ELDORADO)
    assert big.r_s != pytest.approx(bogie.r_s)              # another geometry
    assert judge_description(_driven(BOGIE), bogie, _facts())[0] is Verdict.SAME
    # the first description: taken at rest, waits while moving, and waits while the
    # mux commands even with the joints at rest
    assert judge_description(big, bogie, _facts(taken=0))[0] is Verdict.TAKE
    assert judge_description(big, bogie, _facts(taken=0, joints_at_rest=False))[0] \
        is Verdict.WAIT
    assert judge_description(big, bogie, _facts(taken=0, commanding=True))[0] is Verdict.WAIT
    assert judge_description(big, bogie, _facts(taken=0, active=False,
                                                joints_at_rest=False))[0] is Verdict.TAKE
    # a second one: refused unless followed, saying what to set
    verdict, why = judge_description(big, bogie, _facts())
    assert verdict is Verdict.REFUSE and "follow_robot_description:=true" in why
    assert judge_description(big, bogie, _facts(follow=True))[0] is Verdict.TAKE
    # following, another rover's joints are refused, even at rest
    verdict, why = judge_description(eldorado, bogie, _facts(follow=True))
    assert verdict is Verdict.REFUSE and "not those of the rover in force" in why
    # the joint states contradict it (El-Dorado's joints sent, rocker_bogie6 offered)
    verdict, why = judge_description(bogie, eldorado, _facts(
        taken=0, joint_names=frozenset(eldorado.required_joints)))
    assert verdict is Verdict.REFUSE and "contradicts the driver's /joint_states" in why
    with pytest.raises(ParameterError, match="taken"):
        _facts(taken=-1)


def test_at_rest() -> None:
    assert at_rest([])                               # nothing known to move
    assert at_rest([0.005, -0.0099, float("nan")])   # below 0.01; NaN: no velocity sent
    assert not at_rest([0.0, 0.02])
    bogie = _driven(BOGIE)
    joints = JointHistory()
    assert joints_at_rest(joints, bogie)             # no sample: nothing known to move
    names = [*bogie.wheel_joints, *bogie.steering_joints, "bogie_l_joint"]
    n = len(names)
    joints.update(names, [0.0] * n, [0.005] * (n - 1) + [0.12], [0.0] * n, 1.0)
    assert joints_at_rest(joints, bogie)             # the bogie settling: not asked
    joints.update(names, [0.0] * n, [OMEGA] + [0.0] * (n - 1), [0.0] * n, 1.1)
    assert not joints_at_rest(joints, bogie)         # a wheel turns (the newest sample)


# ------------------------------------------------------------- the three nodes, alike
@pytest.mark.parametrize("node_class", NODES, ids=lambda c: c.__name__)
def test_a_second_robot_s_description_is_refused_while_driving(
        graph_of: Any, node_class: Any, capfd: pytest.CaptureFixture[str]) -> None:
    # the case without follow_robot_description: refused, moving or not
    g = graph_of(node_class)
    before = g.own_description_taken()
    g.omega = OMEGA                                   # the wheels turn: moving
    g.drive(0.4)
    g.desc2.publish(String(data=BOGIE_BIG))
    g.drive(0.8)
    assert g.rover() is before                        # the model stays
    assert g.says("refused")
    assert "follow_robot_description:=true" in g.rover_status().message   # what to set
    g.omega = 0.0                                     # at standstill: still refused
    g.drive(0.8)
    assert g.rover() is before
    name = g.node.get_name()
    out = capfd.readouterr().err
    # one line for the change, one for the refusal
    assert _lines("rover from /robot_description: rocker_bogie6", name, out) == 1
    assert _lines("refused: a description was taken already", name, out) == 1


@pytest.mark.parametrize("node_class", NODES, ids=lambda c: c.__name__)
def test_following_takes_it_only_at_standstill(
        graph_of: Any, node_class: Any, capfd: pytest.CaptureFixture[str]) -> None:
    g = graph_of(node_class, follow_robot_description=True)
    before = g.own_description_taken()
    g.omega = OMEGA
    g.drive(0.4)
    g.desc2.publish(String(data=BOGIE_BIG))
    g.drive(1.5)                                      # 1.5 s of driving: it waits
    assert g.rover() is before
    assert g.says("waits until the rover is stopped")
    g.omega = 0.0                                     # stopped: taken at the next poll
    g.drive(0.6)
    assert g.rover() is not before
    assert g.rover().drives_like(_driven(BOGIE_BIG))
    # r_s grew with the wheels: 1.5 x 0.075 m plus the same lug height
    assert g.rover().r_s - before.r_s == pytest.approx(0.5 * 0.075, abs=1e-9)
    assert g.says("rover changed from rocker_bogie6 to rocker_bogie6")
    name = g.node.get_name()
    out = capfd.readouterr().err
    assert _lines("rover from /robot_description: rocker_bogie6", name, out) == 2
    assert _lines("waits", name, out) == 1            # one line for the wait, not one a poll


def test_a_refused_newcomer_leaves_the_waiting_description(graph_of: Any) -> None:
    g = graph_of(InverseKinematicsNode, follow_robot_description=True)
    before = g.own_description_taken()
    g.omega = OMEGA
    g.drive(0.4)
    g.desc2.publish(String(data=BOGIE_BIG))            # waits: moving
    g.drive(0.6)
    g.desc.publish(String(data=ELDORADO))              # refused: not the joints in force
    g.drive(0.6)
    assert g.rover() is before
    assert g.node.description is not None and g.node.description.pending is not None
    g.omega = 0.0
    g.drive(0.6)
    assert g.rover().drives_like(_driven(BOGIE_BIG))   # the waiting one, taken


@pytest.mark.parametrize("node_class", NODES, ids=lambda c: c.__name__)
def test_a_description_that_contradicts_the_joint_states_is_refused(
        graph_of: Any, node_class: Any) -> None:
    g = graph_of(node_class)
    g.driver_rover = _driven(ELDORADO)               # El-Dorado II's joints, at rest
    g.drive(0.4)
    before = g.rover()
    g.desc2.publish(String(data=BOGIE))
    g.drive(0.8)
    assert g.rover() is before
    assert g.says("contradicts the driver's /joint_states")


@pytest.mark.parametrize("node_class", NODES, ids=lambda c: c.__name__)
def test_following_refuses_other_joints_than_the_rover_in_force(
        graph_of: Any, node_class: Any) -> None:
    g = graph_of(node_class, follow_robot_description=True)
    taken = g.own_description_taken()
    g.desc2.publish(String(data=ELDORADO))            # no joint states since: the rule
    spin_for(g.ex, 0.6)
    assert g.rover() is taken
    assert g.says("not those of the rover in force")


def test_the_mux_takes_it_only_with_its_wheels_at_zero(ctx: Context) -> None:
    # the mux commands (no joint states: its commands say it moves); a 2 s timeout:
    # a loaded machine must not let the watchdog's stop in
    rig = MuxRig(ctx, "M2", alpha_max=10000.0, input_timeout=2.0,
                 follow_robot_description=True)
    try:
        _mux_waits_for_its_stop(rig)
    finally:                                  # no latched description for later tests
        rig.ex.shutdown()
        rig.mux.destroy_node()
        rig.probe.destroy_node()


def _mux_waits_for_its_stop(rig: MuxRig) -> None:
    desc = rig.probe.create_publisher(String, "/robot_description", description_qos())
    rig.step(TARGETS, n=5)
    assert max(rig.wheels.msgs[-1].data) > 0.0          # commanding
    before = rig.mux._rover
    desc.publish(String(data=_wheels_scaled(ELDORADO)))
    watch = rig.mux.description
    assert watch is not None
    for _ in range(400):                                # heard (discovery: up to 10 s)
        rig.step(TARGETS)
        if watch.pending is not None:
            break
    assert watch.pending is not None                    # it waits: the wheels are driven
    rig.step(TARGETS, n=30)                             # 30 periods more of commanding
    assert rig.mux._rover is before and watch.pending is not None
    client = rig.probe.create_client(SetBool, "/wheel_command_mux/estop")
    assert client.wait_for_service(timeout_sec=10.0)
    fut = client.call_async(SetBool.Request(data=True))  # a stop: taken at the next poll
    assert spin_until(rig.ex, fut.done, timeout=10.0)
    assert spin_until(rig.ex, lambda: rig.mux._rover is not before, timeout=5.0)
    assert rig.mux._rover.n_wheels == 4


# ------------------------------------------------------- the case, closed loop
def _controllers(g: Any) -> list[Any]:
    return [n for n in g.ex.get_nodes() if n.get_name() in (
        "inverse_kinematics", "slip_estimator", "wheel_command_mux")]


def _rover_of(node: Any) -> DrivenRover:
    for core in ("_solver", "_tracker"):
        if hasattr(node, core):
            return getattr(node, core).rover
    return node._rover


@pytest.mark.slow
@pytest.mark.parametrize("follow", [False, True])
def test_the_driving_rocker_bogie6_keeps_its_model(follow: bool) -> None:
    # the measurement: rocker_bogie6 simulated, the controller on its
    # /robot_description, M3 at v_d = 0.1 m/s; a second robot_state_publisher offers
    # it with 1.5x wheel radii mid-drive.  Before: all three nodes switched and the
    # rover drove on at 0.093 m/s on the wrong model.  Now: the model stays and M3
    # holds 0.1 m/s within 5 % (0.0976 m/s here); with follow, it is taken once the
    # e-stop stopped it.
    from test.test_controller_rovers import graph, run  # the simulator: here only

    params = (Parameter("follow_robot_description", value=follow),)
    with graph("rocker_bogie6", by_description=True, v=0.1, yaw_rate=0.0,
               rover_nodes=params) as g:
        nodes = _controllers(g)
        assert spin_until(g.ex, lambda: all(_rover_of(n).name == "rocker_bogie6"
                                            for n in nodes), timeout=20.0)
        run(g, 2.0)
        second = Node("second_robot", context=g.bridge.context)
        pub = second.create_publisher(String, "/robot_description", description_qos())
        g.ex.add_node(second)
        try:
            _second_robot_mid_drive(g, nodes, pub, follow)
        finally:
            g.ex.remove_node(second)
            second.destroy_node()


def _second_robot_mid_drive(g: Any, nodes: list[Any], pub: Any, follow: bool) -> None:
    """The second robot's description while driving, then the e-stop."""
    from test.test_controller_rovers import run

    before = {n.get_name(): _rover_of(n) for n in nodes}
    pub.publish(String(data=BOGIE_BIG))
    g.speeds.clear()
    run(g, 4.0)
    for n in nodes:
        assert _rover_of(n) is before[n.get_name()], n.get_name()
    ik = next(n for n in nodes if n.get_name() == "inverse_kinematics")
    watch = ik.description
    assert watch is not None
    if follow:
        assert watch.pending is not None        # heard, waiting: the rover moves
    else:
        assert ik.health._rover_refused is not None   # heard, refused
    # M3 on the rover's own model: the last 2 s within 5 % of v_d (20 ms periods)
    speed = float(np.mean(g.speeds[-100:]))
    assert speed == pytest.approx(0.1, rel=0.05)
    mux = next(n for n in nodes if n.get_name() == "wheel_command_mux")
    mux._on_estop(SetBool.Request(data=True), SetBool.Response())
    run(g, 3.0)                                   # stopped: joints at rest
    for n in nodes:
        changed = _rover_of(n) is not before[n.get_name()]
        assert changed is follow, n.get_name()
        if follow:
            assert _rover_of(n).drives_like(_driven(BOGIE_BIG))
