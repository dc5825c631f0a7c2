"""Closed loop through the whole ROS graph: the sim bridge in lockstep, the controller
nodes, the path follower and the recorder, on the bumped unsymmetrical terrain; every
metric is read back from the recorded bags."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray

from slipctl.bag.container.reader import BagReader
from slipctl.experiments.engine.cluster import EngineOptions, run_specs
from slipctl.experiments.engine.result import RunResult
from slipctl.experiments.engine.spec import RunSpec
from slipctl.nodes.player import Player
from slipctl.nodes.slip_estimator import SlipEstimatorNode
from slipctl.ros.entry import make_executor
from test.rosutil import Collector, ros_context, spin_until

# closed loop: three full runs through the ROS graph
pytestmark = pytest.mark.slow

V_D = 0.2


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, RunResult]:
    bags = tmp_path_factory.mktemp("bags")
    specs = [RunSpec(terrain="bumped_unsymmetrical", method=m, v_d=V_D,
                     bag=str(bags / f"{m}.mcap")) for m in ("M1", "M2", "M3")]
    out = {r.spec.method: r for r in run_specs(specs, options=EngineOptions(jobs=2))}
    for m, r in out.items():
        assert r.ok, (m, r)
    return out


def test_m3_holds_the_commanded_speed(runs: dict[str, RunResult]) -> None:
    # the PID of Fig. 8 compensates the slip: mean speed over x = 1.5-4 m within 5 % of v_d
    m1, m3 = runs["M1"].metrics, runs["M3"].metrics
    assert m3.mean_speed == pytest.approx(V_D, rel=0.05)
    # M1 commands omega = v_d / r_s and loses the slip: slower than M3
    assert m1.mean_speed is not None and m3.mean_speed is not None
    assert m1.mean_speed < m3.mean_speed
    # ... by its slip: mean speed = v_d (1 - s) with s M1's mean true wheel slip
    assert m1.true_slip_mean is not None
    assert m1.mean_speed == pytest.approx(V_D * (1.0 - m1.true_slip_mean), rel=0.03)


def test_equal_slip_methods_coordinate_the_wheels(runs: dict[str, RunResult]) -> None:
    spread = {m: r.metrics.slip_spread or float("nan") for m, r in runs.items()}
    for m in ("M2", "M3"):
        assert spread[m] < spread["M1"]


def test_equal_slip_saves_energy(runs: dict[str, RunResult]) -> None:
    w2, w1 = runs["M2"].metrics.effective_work, runs["M1"].metrics.effective_work
    assert w2 is not None and w1 is not None and w2 <= w1


def test_estimated_slips_track_the_truth(runs: dict[str, RunResult]) -> None:
    for m, r in runs.items():
        assert r.metrics.slip_mae is not None
        assert r.metrics.slip_mae < 0.03, m


def test_bag_work_agrees_with_the_simulators_truth(runs: dict[str, RunResult]) -> None:
    # integral of sum(effort * velocity) of the wheel joints from /joint_states alone,
    # against the simulator's own cumulative /sim/effective_work over the same window
    for r in runs.values():
        assert r.metrics.effective_work == pytest.approx(r.metrics.sim_effective_work,
                                                         rel=0.01)


def test_recorder_dropped_nothing(runs: dict[str, RunResult]) -> None:
    for r in runs.values():
        assert r.bag is not None
        with BagReader(r.bag) as reader:
            counts = {t: reader.stats.per_channel.get(c.id, 0)
                      for t, c in reader.topics().items()}
        # one /odom, /joint_states and /clock per control period, all recorded
        for topic in ("/odom", "/joint_states", "/clock"):
            assert counts[topic] == r.periods, (topic, counts[topic], r.periods)


def _slips(bag: str) -> np.ndarray:
    with BagReader(bag) as reader:
        return np.array([m["data"] for _, m in reader.decoded(["/slip_estimator/slip"])])


@pytest.fixture
def replayed(runs: dict[str, RunResult]) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    bag = runs["M1"].bag
    assert bag is not None
    with ros_context() as ctx:
        player = Player(context=ctx, parameter_overrides=[
            Parameter("bag", value=bag), Parameter("rate", value=1.0),
            Parameter("topics", value=["/clock", "/odom", "/joint_states"]),
            Parameter("start_delay", value=1.0)])
        est = SlipEstimatorNode(context=ctx, parameter_overrides=[
            Parameter("use_sim_time", value=True)])
        probe = est  # the estimator's own node can hold the collector
        out = Collector(probe, Float64MultiArray, "/slip_estimator/slip", depth=10000)
        ex = make_executor("events", context=ctx)
        for n in (player, est):
            ex.add_node(n)
        assert spin_until(ex, player.done.is_set, timeout=60.0)
        spin_until(ex, lambda: False, timeout=0.5)
        ex.shutdown()
        player.destroy_node()
        est.destroy_node()
    yield _slips(bag), np.array([m.data for m in out.msgs])


def test_replay_reproduces_the_live_slip_estimates(
        replayed: tuple[np.ndarray, np.ndarray]) -> None:
    live, again = replayed
    assert len(again) > 0.9 * len(live)
    # The replay may miss the first few messages (subscription matching): the replayed
    # estimate i is the live estimate i + j for a small j.  Find j over the whole run
    # (the slips vary along it, so only the true shift fits everywhere); then the same
    # inputs, paired by stamp, must give the same estimates.
    def misfit(j: int) -> float:
        n = min(len(live) - j, len(again))
        return float(np.abs(live[j:j + n] - again[:n]).max())

    j = min(range(0, 100), key=misfit)
    n = min(len(live) - j, len(again))
    diff = np.abs(live[j:j + n] - again[:n]).max(axis=1)
    assert np.mean(diff < 1e-9) > 0.99, (j, misfit(j))
