"""The sim_bridge node, in-process: the driver interface, command checking and hold,
lockstep determinism and time-outs, truth topics, parameters; and OdomNoise."""

from __future__ import annotations

import array
import itertools
import math
import os
import shutil
import struct
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64, Float64MultiArray

from sim_bridge.config import SimConfig
from sim_bridge.messages import OdomNoise, sim_stamp
from sim_bridge.node import STEER_TOPIC, WHEEL_TOPIC, SimBridgeNode
from sim_bridge.world import SimWorld
from slipctl.core.rover.rover_file import default_rover
from slipctl.ros.entry import make_executor
from slipctl.ros.paramspec import NodeParameterError
from test.rosutil import Collector, ros_context, spin_until

ROVER = default_rover()
R_S = ROVER.wheel.r_s
ROOT = Path(__file__).resolve().parent.parent

Script = Callable[[int, Odometry], "list[float] | None"]


@pytest.fixture
def ctx() -> Iterator[Context]:
    with ros_context() as c:
        yield c


def stamp_s(msg: Any) -> float:
    s = msg.header.stamp if hasattr(msg, "header") else msg.clock
    return s.sec + 1e-9 * s.nanosec


class Commander(Node):
    """Answers the k-th /odom with ``script(k, odom)`` as the wheel command (None: silent)
    and a zero steering command before it, as wheel_command_mux orders them."""

    def __init__(self, script: Script, **kwargs: Any) -> None:
        super().__init__("commander", **kwargs)
        self.script = script
        self.k = 0
        self._wheels = self.create_publisher(Float64MultiArray, WHEEL_TOPIC, 10)
        self._steer = self.create_publisher(Float64MultiArray, STEER_TOPIC, 10)
        self.create_subscription(Odometry, "/odom", self._on_odom, 10)

    def _on_odom(self, msg: Odometry) -> None:
        cmd = self.script(self.k, msg)
        self.k += 1
        if cmd is not None:
            self._steer.publish(Float64MultiArray(data=[0.0] * 4))
            self._wheels.publish(Float64MultiArray(data=[float(v) for v in cmd]))


def make_bridge(ctx: Context, **params: Any) -> SimBridgeNode:
    return SimBridgeNode(context=ctx, parameter_overrides=[
        Parameter(k, value=v) for k, v in params.items()])


def executor(ctx: Context, *nodes: Node) -> Executor:
    ex = make_executor("events", context=ctx)
    for n in nodes:
        ex.add_node(n)
    return ex


# ---------------------------------------------------------------------- topics
def test_publishes_all_topics_in_order_with_consistent_stamps(ctx: Context) -> None:
    bridge = make_bridge(ctx)
    commander = Commander(lambda k, m: [1.0] * 4, context=ctx)
    probe = Node("probe", context=ctx)
    order: list[tuple[str, float]] = []
    topics = {"/clock": Clock, "/joint_states": JointState, "/imu/data": Imu,
              "/odom": Odometry, "/sim/slip": Float64MultiArray,
              "/sim/slip_angle": Float64MultiArray, "/sim/sinkage": Float64MultiArray,
              "/sim/contact_normals": Float64MultiArray, "/sim/effective_work": Float64,
              **{f"/sim/wheel_wrench/wheel_{i}": WrenchStamped for i in range(1, 5)}}
    got: dict[str, list[Any]] = {t: [] for t in topics}

    def keep(topic: str) -> Callable[[Any], None]:
        def cb(msg: Any) -> None:
            got[topic].append(msg)
            order.append((topic, stamp_s(msg) if hasattr(msg, "header") or topic == "/clock"
                          else math.nan))
        return cb

    for topic, kind in topics.items():
        probe.create_subscription(kind, topic, keep(topic), 100)
    ex = executor(ctx, bridge, commander, probe)
    assert spin_until(ex, lambda: all(bridge.count_subscribers(t) >= 1 for t in topics))
    # a first period while the DDS endpoints finish matching (messages sent before a
    # match may arrive late, out of order), then the record
    bridge.step_period(ex)
    assert spin_until(ex, lambda: len(got["/odom"]) == 1 and len(got["/clock"]) == 1)
    for v in got.values():
        v.clear()
    order.clear()
    periods = 30
    for _ in range(periods):
        bridge.step_period(ex)
    assert spin_until(ex, lambda: len(got["/odom"]) >= periods, timeout=2.0)
    assert bridge.counters["lockstep_timeouts"] == 0       # the commander always answered
    assert {t: len(v) for t, v in got.items()} == dict.fromkeys(topics, periods)
    # stamps: sim time of each period, 10 ms apart, the same on every stamped topic
    expected = [sim_stamp(0.01 * k) for k in range(1, periods + 1)]
    for topic in topics:
        if topic == "/clock":
            assert [m.clock for m in got[topic]] == expected
        elif hasattr(got[topic][0], "header"):
            assert [m.header.stamp for m in got[topic]] == expected, topic
    # publishing order in each period: /clock first, /odom last (the events executor
    # runs callbacks in arrival order, and in-process delivery keeps publish order)
    per_period: dict[float, list[str]] = {}
    current = math.nan
    for topic, t in order:
        if topic == "/clock":
            current = t
        per_period.setdefault(current, []).append(topic)
    assert len(per_period) == periods
    for names in per_period.values():
        assert names[0] == "/clock" and names[-1] == "/odom"
        assert names.index("/joint_states") < names.index("/imu/data")
        assert sorted(names) == sorted(topics)
    # content
    js = got["/joint_states"][-1]
    assert list(js.name) == [*ROVER.roles.passive_joints, *ROVER.steering_joints,
                             *ROVER.wheel_joints]
    assert len(js.position) == len(js.velocity) == len(js.effort) == 10
    np.testing.assert_allclose(js.velocity[-4:], 1.0, atol=0.05)   # commanded 1 rad/s
    odom = got["/odom"][-1]
    assert (odom.header.frame_id, odom.child_frame_id) == ("odom", "base_link")
    assert odom.twist.twist.linear.x > 0.03
    assert got["/imu/data"][-1].header.frame_id == "base_link"
    # the IMU sits at base_link: same orientation and body rates as /odom of its period
    for i_msg, o_msg in zip(got["/imu/data"], got["/odom"], strict=True):
        assert i_msg.orientation == o_msg.pose.pose.orientation
        assert i_msg.angular_velocity == o_msg.twist.twist.angular
    # on flat ground the specific force is about +g up (the start transient aside)
    assert got["/imu/data"][-1].linear_acceleration.z == pytest.approx(9.81, abs=0.1)
    wrenches = [got[f"/sim/wheel_wrench/wheel_{i}"][-1] for i in range(1, 5)]
    assert [w.header.frame_id for w in wrenches] == ["wheel_1", "wheel_2", "wheel_3",
                                                      "wheel_4"]
    # each wheel carries about G/4 = 98.1 N along its normal (symmetric rover, flat)
    for w in wrenches:
        assert w.wrench.force.z == pytest.approx(ROVER.mass * 9.81 / 4, rel=0.05)
    normals = got["/sim/contact_normals"][-1]
    assert [(d.label, d.size) for d in normals.layout.dim] == [("wheel", 4), ("x,y,z", 3)]
    np.testing.assert_allclose(np.reshape(normals.data, (4, 3)), [[0, 0, 1]] * 4, atol=1e-6)
    assert got["/sim/sinkage"][-1].layout.dim[0].size == 4
    assert all(s > 0.0 for s in got["/sim/sinkage"][-1].data)       # wheels in the soil
    work = [m.data for m in got["/sim/effective_work"]]
    assert all(b >= a for a, b in itertools.pairwise(work)) and work[-1] > 0.0


# ---------------------------------------------------------------------- command checks
@pytest.mark.parametrize(("bad", "logged"), [
    ([math.nan, 1.0, 1.0, 1.0], "non-finite values [nan, 1.0, 1.0, 1.0]"),
    ([2.0, 2.0, 2.0, math.inf], "non-finite values [2.0, 2.0, 2.0, inf]"),
    ([2.0, 2.0, 2.0], "expected 4 values, got 3: [2.0, 2.0, 2.0]"),
    ([2.0] * 5, "expected 4 values, got 5"),
])
def test_bad_wheel_command_never_moves_the_rover(ctx: Context, capfd: pytest.CaptureFixture[str],
                                                 bad: list[float], logged: str) -> None:
    bridge = make_bridge(ctx, lockstep_timeout=0.002)
    commander = Commander(lambda k, m: bad, context=ctx)
    ex = executor(ctx, bridge, commander)
    start = bridge.world.state()
    for _ in range(40):
        bridge.step_period(ex)
    end = bridge.world.state()
    c = bridge.counters
    assert c["rejected"] >= 35 and c["wheel_commands"] == 0
    # a refused command is an answer (issue: lockstep stalls): every period that got
    # one stepped on at once; only the periods before discovery completed timed out
    assert c["lockstep_timeouts"] == 40 - c["rejected"]
    np.testing.assert_array_equal(bridge.wheel_targets, 0.0)
    assert float(np.abs(end.joint_velocity[-4:]).max()) < 1e-3
    assert float(np.linalg.norm(end.position - start.position)) < 1e-4
    err = capfd.readouterr().err
    assert "wheel command refused: wheel velocity command: " + logged in err


def test_bad_steering_command_is_dropped(ctx: Context) -> None:
    bridge = make_bridge(ctx, lockstep_timeout=0.002)
    probe = Node("probe", context=ctx)
    steer = probe.create_publisher(Float64MultiArray, STEER_TOPIC, 10)
    ex = executor(ctx, bridge, probe)
    assert spin_until(ex, lambda: steer.get_subscription_count() >= 1)
    steer.publish(Float64MultiArray(data=[0.3, 0.3, 0.3, 0.3]))
    bridge.step_period(ex)
    steer.publish(Float64MultiArray(data=[math.nan, 0.0, 0.0, 0.0]))
    for _ in range(40):
        bridge.step_period(ex)
    assert bridge.counters["rejected"] == 1
    # the valid 0.3 rad command holds: the steering joints went there
    steer_pos = [bridge.world.state().joint(n)[0] for n in ROVER.steering_joints]
    np.testing.assert_allclose(steer_pos, 0.3, atol=0.02)


def test_command_holds_through_bad_ones_until_the_timeout_then_wheels_stop(
        ctx: Context) -> None:
    # valid 2 rad/s for the first 20 periods (last one received at sim time 0.19 s),
    # then NaN commands only
    bridge = make_bridge(ctx, lockstep_timeout=0.002, command_timeout=0.305)
    commander = Commander(lambda k, m: [2.0] * 4 if k < 20 else [math.nan] * 4,
                          context=ctx)
    ex = executor(ctx, bridge, commander)
    applied, omegas = [], []
    for _ in range(90):
        state = bridge.step_period(ex)
        applied.append(float(bridge.wheel_targets[0]))
        omegas.append(float(np.mean(state.joint_velocity[-4:])))
    # the command applied in the period starting at t = 0.01*k holds while
    # t - 0.19 <= 0.305, i.e. through k = 49; from k = 50 the targets are 0
    assert applied[:50] == [2.0] * 50
    assert applied[50:] == [0.0] * 40
    assert omegas[45] == pytest.approx(2.0, abs=0.02)   # wheels really turned
    assert abs(omegas[-1]) < 0.02                       # and stopped
    assert bridge.counters["wheel_commands"] == 20


# ---------------------------------------------------------------------- lockstep
def fields(msg: Any) -> tuple[Any, ...]:
    """Every field of a message, recursively, numbers as their exact bytes (serialized
    CDR is not comparable: its padding bytes are uninitialised)."""
    out: list[Any] = []
    for name in msg.get_fields_and_field_types():
        v = getattr(msg, name)
        if hasattr(v, "get_fields_and_field_types"):
            out.append(fields(v))
        elif isinstance(v, np.ndarray | array.array):
            out.append(v.tobytes())
        elif isinstance(v, float):
            out.append(struct.pack("<d", v))
        elif isinstance(v, list):
            out.append(tuple(fields(x) if hasattr(x, "get_fields_and_field_types") else x
                             for x in v))
        else:
            out.append(v)
    return tuple(out)


def _recorded_run(seed: int, periods: int = 80) -> tuple[list[Any], list[Any]]:
    """A lockstep run on random terrain with odometry noise and a feedback commander."""
    def feedback(k: int, m: Odometry) -> list[float]:
        v = m.twist.twist.linear.x
        return [2.0 + 5.0 * (0.15 - v) + 0.3 * math.sin(0.2 * k + i) for i in range(4)]

    with ros_context() as c:
        bridge = make_bridge(c, terrain="random_rough", seed=seed, odom_noise_linear=0.01,
                             odom_noise_angular=0.005, start_x=1.0)
        commander = Commander(feedback, context=c)
        probe = Node("probe", context=c)
        odom = Collector(probe, Odometry, "/odom", depth=1000)
        joints = Collector(probe, JointState, "/joint_states", depth=1000)
        ex = executor(c, bridge, commander, probe)
        for _ in range(periods):
            bridge.step_period(ex)
        assert spin_until(ex, lambda: len(odom.msgs) == len(joints.msgs) == periods)
        assert bridge.counters["lockstep_timeouts"] == 0
        ex.shutdown()
        bridge.destroy_node()
        return [fields(m) for m in odom.msgs], [fields(m) for m in joints.msgs]


def test_lockstep_runs_are_bit_for_bit_repeatable() -> None:
    a = _recorded_run(seed=3)
    b = _recorded_run(seed=3)
    assert a[0] == b[0]            # every /odom field, bit for bit
    assert a[1] == b[1]            # every /joint_states field
    # and the seed matters (terrain and odometry noise), so the comparison can fail
    other = _recorded_run(seed=4, periods=20)
    assert other[0] != a[0][:20]


def test_lockstep_without_commander_times_out_and_continues(ctx: Context) -> None:
    bridge = make_bridge(ctx, lockstep_timeout=0.02)
    ex = executor(ctx, bridge)
    t0 = time.monotonic()
    steps = bridge.run(ex, duration=0.1)
    wall = time.monotonic() - t0
    assert steps == 10
    assert bridge.sim_time == pytest.approx(0.1)
    assert bridge.counters["lockstep_timeouts"] == 10
    assert wall >= 10 * 0.02          # it did wait for a command each period
    assert wall < 20.0                # and did not hang


def test_realtime_mode_paces_on_the_wall_clock(ctx: Context) -> None:
    bridge = make_bridge(ctx, mode="realtime", rate_factor=5.0)
    commander = Commander(lambda k, m: [1.0] * 4, context=ctx)
    ex = executor(ctx, bridge, commander)
    bridge.step_period(ex)
    t0 = time.monotonic()
    for _ in range(20):
        bridge.step_period(ex)
    wall = time.monotonic() - t0
    # 20 periods of 10 ms at 5x: 40 ms of wall time at least
    assert wall >= 20 * 0.01 / 5.0 - 1e-3
    assert bridge.counters["wheel_commands"] >= 15
    assert bridge.counters["lockstep_timeouts"] == 0


# ---------------------------------------------------------------------- physics via topics
def test_flat_ground_speed_and_slip_through_the_topics(ctx: Context) -> None:
    omega = 2.0
    bridge = make_bridge(ctx)
    commander = Commander(lambda k, m: [omega] * 4, context=ctx)
    probe = Node("probe", context=ctx)
    odom = Collector(probe, Odometry, "/odom", depth=10)
    joints = Collector(probe, JointState, "/joint_states", depth=10)
    slip = Collector(probe, Float64MultiArray, "/sim/slip", depth=10)
    ex = executor(ctx, bridge, commander, probe)
    assert spin_until(ex, lambda: bridge.count_subscribers("/sim/slip") >= 1)
    bridge.run(ex, duration=2.5)
    last = sim_stamp(2.49)     # the run publishes the periods at 0, 0.01, ... 2.49 s
    assert spin_until(ex, lambda: bool(odom.msgs) and odom.msgs[-1].header.stamp == last)
    # the last messages of the three topics are of the same (last) period
    o, j, s = odom.msgs[-1], joints.msgs[-1], np.array(slip.msgs[-1].data)
    assert j.header.stamp == last
    w = np.array(j.velocity[-4:])
    np.testing.assert_allclose(w, omega, atol=1e-3)
    v = o.twist.twist.linear.x
    u = R_S * w
    # Eq. 3: s = (u - v)/max(u, v) (driving s > 0, skidding s < 0)
    np.testing.assert_allclose(s, (u - v) / np.maximum(u, v), atol=1e-3)
    # body speed = r_s*omega*(1 - s) to first order in s
    assert v == pytest.approx(float(np.mean(R_S * w * (1.0 - s))), rel=1e-3)
    assert abs(float(np.mean(s))) < 0.3       # a steady roll, not a spin-out


# ---------------------------------------------------------------------- parameters
def test_t_max_and_start_pose_reach_the_world(ctx: Context) -> None:
    bridge = make_bridge(ctx, t_max=7.5, start_x=1.0, start_yaw=0.5, physics_rate=500.0,
                         control_rate=50.0)
    w = bridge.world
    assert w.rover.t_max == 7.5
    assert w.dt == pytest.approx(2e-3) and bridge.control_period == pytest.approx(0.02)
    s = w.state()
    assert float(s.position[0]) == pytest.approx(1.0, abs=1e-6)
    assert 2 * math.atan2(s.orientation[2], s.orientation[3]) == pytest.approx(0.5, abs=1e-6)
    bridge.destroy_node()


@pytest.mark.parametrize(("params", "message"), [
    ({"terrain": "moon"}, "'terrain' = 'moon' is not allowed: must be one of "
                          "bumped_unsymmetrical, flat, random_rough, random_rough_long, slope_12, "
                          "slope_9"),
    ({"mode": "fast"}, "'mode' = 'fast' is not allowed: must be one of lockstep, realtime"),
    ({"control_rate": 300.0}, "physics_rate = 1000.0 Hz is not a whole multiple of "
                              "control_rate = 300.0 Hz"),
    ({"physics_rate": 20.0}, "'physics_rate' refused: Invalid parameter value (20.0)"),
    ({"t_max": -1.0}, "'t_max'"),
    ({"wheel_joints": ["a", "b", "c", "d"]}, "'wheel_joints' = ['a', 'b', 'c', 'd'] is not "
                                             "allowed: must be the simulated rover's joints"),
    ({"steering_joints": list(reversed(ROVER.steering_joints))}, "'steering_joints'"),
    ({"use_sim_time": True}, "'use_sim_time' = True is not allowed"),
])
def test_bad_parameters_are_refused_with_a_clear_message(ctx: Context, params: dict[str, Any],
                                                         message: str) -> None:
    with pytest.raises(NodeParameterError) as info:
        make_bridge(ctx, **params)
    assert message in str(info.value)


def test_runtime_parameter_changes(ctx: Context) -> None:
    bridge = make_bridge(ctx)
    res = bridge.set_parameters([Parameter("use_sim_time", value=True)])
    assert not res[0].successful and "use_sim_time" in res[0].reason
    assert bridge.get_parameter("use_sim_time").value is False
    res = bridge.set_parameters([Parameter("terrain", value="slope_9")])
    assert not res[0].successful                                   # read-only
    res = bridge.set_parameters([Parameter("lockstep_timeout", value=-1.0)])
    assert not res[0].successful
    assert "lockstep_timeout out of range Min: 0.001, Max: 60.0, value: -1.0" in res[0].reason
    res = bridge.set_parameters([Parameter("mode", value="realtime"),
                                 Parameter("odom_noise_linear", value=0.02)])
    assert all(r.successful for r in res)
    assert bridge._wait.mode == "realtime" and bridge._noise.sigma_v == 0.02


# ---------------------------------------------------------------------- odometry noise
@pytest.fixture(scope="module")
def driving_state() -> Any:
    with SimWorld(SimConfig(start_yaw=0.7)) as w:
        w.set_wheel_velocity_targets([2.0] * 4)
        w.step(300)
        return w.state()


def test_odom_noise_off_is_the_truth(driving_state: Any) -> None:
    r = OdomNoise().reading(driving_state, 0.01)
    np.testing.assert_array_equal(r.position, driving_state.position)
    np.testing.assert_array_equal(r.v_body, driving_state.linear_velocity_body)
    np.testing.assert_array_equal(r.w_body, driving_state.angular_velocity_body)
    assert not r.pose_covariance.any() and not r.twist_covariance.any()


def test_odom_noise_statistics_and_drift(driving_state: Any) -> None:
    n, dt, sv, sw = 4000, 0.01, 0.02, 0.01
    noise = OdomNoise(sv, sw, seed=5)
    readings = [noise.reading(driving_state, dt) for _ in range(n)]
    ev = np.array([r.v_body for r in readings]) - driving_state.linear_velocity_body
    ew = np.array([r.w_body for r in readings]) - driving_state.angular_velocity_body
    # sample std of n normal draws: relative standard error 1/sqrt(2n) = 1.1 %
    np.testing.assert_allclose(ev.std(axis=0), sv, rtol=0.05)
    np.testing.assert_allclose(ew.std(axis=0), sw, rtol=0.05)
    np.testing.assert_allclose(ev.mean(axis=0), 0.0, atol=4 * sv / math.sqrt(n))
    # the drift is the integral of the odom-frame velocity noise (the rover is yawed
    # 0.7 rad, so body and odom axes differ)
    R = Rotation.from_quat(driving_state.orientation).as_matrix()
    np.testing.assert_allclose(readings[-1].position - driving_state.position,
                               R @ ev.sum(axis=0) * dt, atol=1e-12)
    assert float(np.abs(readings[-1].position - driving_state.position).max()) > 1e-3
    # covariances: twist sigma^2; position n*sigma_v^2*dt^2
    last = readings[-1]
    assert last.twist_covariance[0] == pytest.approx(sv ** 2)
    assert last.twist_covariance[35] == pytest.approx(sw ** 2)
    assert last.pose_covariance[0] == pytest.approx(n * sv ** 2 * dt ** 2)
    # same seed, same errors
    again = OdomNoise(sv, sw, seed=5).reading(driving_state, dt)
    np.testing.assert_array_equal(again.v_body, readings[0].v_body)
    with pytest.raises(ValueError, match="sigma_v = -1"):
        OdomNoise(-1.0)


# ---------------------------------------------------------------------- as a process
def _ros2() -> list[str]:
    exe = shutil.which("ros2", path=str(Path(sys.executable).parent))
    return [exe] if exe else [sys.executable, "-m", "slipctl.cli.ros2"]


@pytest.mark.slow
def test_ros2_run_sim_bridge_runs_for_duration_then_exits_0() -> None:
    proc = subprocess.run(
        [*_ros2(), "run", "slipctl", "sim_bridge", "--ros-args", "-p", "duration:=0.2",
         "-p", "lockstep_timeout:=0.005"],
        capture_output=True, text=True, timeout=60, env=os.environ.copy(), check=False)
    assert proc.returncode == 0, proc.stderr
    # duration 0.2 s at the default control_rate 100 Hz: 20 periods; nothing commands the
    # rover on this test's own ROS domain, so every one of them waits its 5 ms, times out
    # and steps on with the held command, and no command is there to be rejected
    assert "0.20 s simulated" in proc.stderr
    assert "20 lockstep timeouts, 0 rejected commands" in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.slow
def test_bad_parameter_exits_2_with_one_line() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "sim_bridge.node", "--ros-args", "-p", "use_sim_time:=true"],
        capture_output=True, text=True, timeout=60, env=os.environ.copy(), check=False)
    assert proc.returncode == 2
    assert "'use_sim_time' = True is not allowed" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_params_file_holds_every_parameter_at_its_default() -> None:
    import rclpy
    import yaml

    from sim_bridge.params import param_specs

    path = ROOT / "config" / "sim_bridge.yaml"
    listed = yaml.safe_load(path.read_text())["sim_bridge"]["ros__parameters"]
    # the joint lists come from the rover (its file, or the preset): not in the file
    specs = {s.name: s.default for s in param_specs()
             if s.name not in ("wheel_joints", "steering_joints")}
    assert set(listed) == {*specs, "use_sim_time"}
    assert {k: listed[k] for k in specs} == specs
    c = Context()
    rclpy.init(args=["--ros-args", "--params-file", str(path)], context=c)
    try:
        bridge = SimBridgeNode(context=c)          # the file is accepted as it is
        assert bridge.get_parameter("terrain").value == "flat"
        bridge.destroy_node()
    finally:
        rclpy.shutdown(context=c)
