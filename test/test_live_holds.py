"""Live against offline on the constructed hold recording (issue 29 item 2): the player
into ``slip_estimator`` in-process (the description YAML as ``rover``, motion capture
on /optitrack/pose, motor rad/min through 5:1 on /wheel_states, the clock offset
given as -p clock_offset; found live: test_live_offset), its ``~/slip_trusted``
against the true slips, against ``bag slip`` on the same bag, and two plays against
each other.  At the issue's rate 4 (and at rate 1) on this machine (load ~8 on two
cores) the one executor thread fell behind (rate 1: a third of the estimates lost,
medians off by up to 0.010, two plays apart by up to 0.010; rate 4: four poses in
five lost); the core fed the same samples
(test_slip_rules) meets the bounds, so the loss is the machine's, not the rules'."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray

from slipctl.nodes.slip_estimator import SlipEstimatorNode
from test.rosutil import Collector, make_executor, ros_context, spin_for
from test.support import mecanum, mocap_holds

#: The player's rate: half speed, as test_live_real_inputs (the estimator, the player
#: and the probe share one executor thread on a loaded 2-core machine: at rate 1 and 4
#: it fell behind the 169 Hz poses and lost a third of them, see the module docstring).
RATE = 0.5
DURATION = 30.0                               # [s] of the recording


@pytest.fixture(scope="module")
def hold_bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    d = tmp_path_factory.mktemp("holds")
    bag, desc = d / "holds.mcap", d / "mecanum4.yaml"
    mocap_holds.write_bag(bag, 4, 0.05, DURATION)  # holds 5 % of the time
    desc.write_text(yaml.safe_dump(mecanum.description_yaml()))
    return bag, desc


def play(bag: Path, desc: Path, rate: float = RATE) -> tuple[np.ndarray, dict[str, object]]:
    """Play ``bag`` into the estimator; every ``~/slip_trusted`` (n, 4) and the trust
    record at the end."""
    from slipctl.nodes.player import Player

    with ros_context() as ctx:
        est = SlipEstimatorNode(context=ctx, cli_args=[
            "--ros-args", "-r", f"/odom:={mocap_holds.POSE_TOPIC}",
            "-r", f"/joint_states:={mocap_holds.JOINT_TOPIC}"], parameter_overrides=[
            Parameter("rover", value=str(desc)), Parameter("motion_type", value="pose"),
            Parameter("gear_ratio", value=mecanum.GEAR),
            Parameter("clock_offset", value=mecanum.OFFSET),
            Parameter("clock_offset_window", value=0.0)])
        probe = Node("probe", context=ctx)
        got = Collector(probe, Float64MultiArray, "/slip_estimator/slip_trusted",
                        depth=20000)
        player = Player(context=ctx, parameter_overrides=[
            Parameter("bag", value=str(bag)), Parameter("rate", value=rate),
            Parameter("start_delay", value=1.0), Parameter("clock", value=False)])
        ex = make_executor(ctx, est, probe, player)
        end = time.monotonic() + DURATION / rate + 30.0
        while not player.done.is_set() and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        spin_for(ex, 1.0)
        status = est._tracker.status
        done = player.done.is_set()
        for n in (player, probe, est):
            n.destroy_node()
        ex.shutdown()
    assert done, "playback did not finish in time"
    return np.array([m.data for m in got.msgs]), {"status": status}


@pytest.mark.slow
def test_live_plays_agree_with_the_truth_bag_slip_and_each_other(
        hold_bag: tuple[Path, Path], capsys: pytest.CaptureFixture[str]) -> None:
    from slipctl.cli.main import main

    bag, desc = hold_bag
    assert main(["bag", "slip", str(bag), "--description", str(desc), "--gear-ratio",
                 str(mecanum.GEAR), "--json"]) == 0
    offline = np.array([w["median"] for w in
                        json.loads(capsys.readouterr().out)["wheels"].values()])
    a, info_a = play(bag, desc)
    b, _ = play(bag, desc)
    med_a, med_b = np.nanmedian(a, axis=0), np.nanmedian(b, axis=0)
    status = info_a["status"]
    print("offline", offline, "live", med_a, med_b, "messages", len(a), len(b),
          "status", status.to_dict())  # type: ignore[attr-defined]
    assert status.clock.source == "given"  # type: ignore[attr-defined]
    # ~4600 estimates, ~80 % trusted (standstill 14 %): over 3500 a wheel, the median
    # good to ~3e-4 (test_slip_rules); the bounds: 0.01 of the truth and of
    # offline, 0.005 between two plays; 0.003 and 0.002 here
    assert np.all(np.isfinite(a).sum(axis=0) > 3000)
    np.testing.assert_allclose(med_a, mecanum.SLIPS, atol=0.003)
    np.testing.assert_allclose(med_a, offline, atol=0.003)
    np.testing.assert_allclose(med_a, med_b, atol=0.002)


def test_the_node_publishes_the_trusted_slip_and_its_trust() -> None:
    """Standstill then driving on /odom: ``~/slip`` finite throughout (the mux's input),
    ``~/slip_trusted`` NaN at standstill, Eq. 3 when driving; "slip trust" among the
    node's /diagnostics statuses; the clock offset parameters described."""
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from slipctl.core.rover.rover_file import default_rover

    rover = default_rover()
    with ros_context() as ctx:
        est = SlipEstimatorNode(context=ctx, parameter_overrides=[
            Parameter("clock_offset_window", value=0.0)])
        sent: dict[str, list[bytes]] = {"slip": [], "trusted": []}
        est._pub_slip.publish = sent["slip"].append  # type: ignore[method-assign]
        est._pub_trusted.publish = sent["trusted"].append  # type: ignore[method-assign]
        omega = 0.1 / rover.wheel.r_s                 # r_s omega = 0.1 m/s
        t0 = est.get_clock().now().nanoseconds * 1e-9 - 5.0
        for k in range(40):
            t = t0 + 0.02 * k
            moving = k >= 20
            stamp = est.get_clock().now().to_msg()
            stamp.sec, stamp.nanosec = int(t), round((t % 1.0) * 1e9) % 1_000_000_000
            j = JointState()
            j.header.stamp = stamp
            j.name = [*rover.wheel_joints, *rover.steering_joints, *rover.roles.passive_joints]
            j.position = [0.0] * 10
            j.velocity = [omega if moving else 0.0] * 4 + [0.0] * 6
            est._on_joints(serialize_message(j))
            o = Odometry()
            o.header.stamp = stamp
            o.pose.pose.orientation.w = 1.0
            o.twist.twist.linear.x = 0.08 if moving else 0.0
            est._on_motion(serialize_message(o))
        reports = {r[0]: r for r in est.health_statuses()}
        names = list(reports)
        # the wait's drops on "slip trust", by reason: none here (every sample paired)
        trust_values = reports["slip trust"][3]
        assert {trust_values[f"odometry dropped {r}"]
                for r in ("overflow", "no joints", "mismatch")} == {"0"}
        status = est._tracker.status
        described = est.describe_parameter("clock_offset").description
        est.destroy_node()
    from slipctl.ros.convert import array_message  # the published bytes, decoded

    slip = [np.asarray(array_message(b)[1]) for b in sent["slip"]]
    trusted = [np.asarray(array_message(b)[1]) for b in sent["trusted"]]
    assert len(slip) == len(trusted) >= 35
    assert all(np.isfinite(s).all() for s in slip)
    # standstill: 0 on /slip, NaN trusted; driving: s = (0.1 - 0.08) / 0.1 = 0.2
    assert np.all(slip[5] == 0.0) and np.isnan(trusted[5]).all()
    np.testing.assert_allclose(trusted[-1], [0.2] * 4, atol=1e-3)
    assert "slip trust" in names and status.clock.source == "given"
    assert dict(status.excluded)["standstill"] == pytest.approx(0.5, abs=0.06)
    assert "motion's clock minus the encoders'" in described


def test_the_clock_offset_parameters() -> None:
    """Given by default (0 s, one clock); ``clock_offset_window`` > 0 estimates it from
    ``clock_offset`` on, nothing trusted until found; a window out of range refused."""
    from slipctl.ros.paramspec import NodeParameterError

    with ros_context() as ctx:
        est = SlipEstimatorNode(context=ctx)
        assert est._tracker.clock_offset.source == "given"
        assert est._tracker.clock_offset.offset == 0.0
        est.destroy_node()
        est = SlipEstimatorNode(context=ctx, parameter_overrides=[
            Parameter("clock_offset", value=-0.05),
            Parameter("clock_offset_window", value=20.0)])
        c = est._tracker.clock_offset
        assert (c.offset, c.source, c.known) == (-0.05, "estimating", False)
        assert est._tracker.settings.offset_window == 20.0
        est.destroy_node()
        with pytest.raises(NodeParameterError, match="clock_offset_window"):
            SlipEstimatorNode(context=ctx, parameter_overrides=[
                Parameter("clock_offset_window", value=-1.0)])
