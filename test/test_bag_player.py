"""The player: original timing scaled by --rate (within 5 %), selection, remap, offset, /clock."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from slipctl.bag.playback import Timing, parse_remaps
from slipctl.ros.paramspec import NodeParameterError
from test.support.synthetic import topic_set, write_bag


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("pl") / "b.mcap"
    topics = [t for t in topic_set(clock_hz=100.0, control_hz=50.0)
              if t.topic in ("/clock", "/odom", "/cmd_vel")]
    write_bag(str(p), duration=2.0, topics=topics)  # 2 s: /odom at 50 Hz, /clock 100 Hz
    return p


def _play(bag: Path, **params: object) -> tuple[dict[str, list[float]], object]:
    """Play in-process; returns receive times [s] per (remapped) topic and the player."""
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock

    from slipctl.nodes.player import Player

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        over = [Parameter("bag", value=str(bag)), Parameter("start_delay", value=0.8)]
        over += [Parameter(k, value=v) for k, v in params.items()]
        player = Player(context=ctx, parameter_overrides=over)
        sub = rclpy.create_node("listener", context=ctx)
        got: dict[str, list[float]] = {"/odom": [], "/clock": [], "/moved": []}
        clocks: list[float] = []
        for topic in ("/odom", "/moved"):
            sub.create_subscription(
                Odometry, topic, lambda _m, t=topic: got[t].append(time.monotonic()), 100)

        def on_clock(m: Clock) -> None:
            got["/clock"].append(time.monotonic())
            clocks.append(m.clock.sec + 1e-9 * m.clock.nanosec)

        sub.create_subscription(Clock, "/clock", on_clock, 100)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(player)
        ex.add_node(sub)
        end = time.monotonic() + 20.0
        while not player.done.is_set() and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        for _ in range(20):
            ex.spin_once(timeout_sec=0.01)
        got["clock_values"] = clocks
        player.destroy_node()
        sub.destroy_node()
        ex.shutdown()
        return got, player
    finally:
        rclpy.shutdown(context=ctx)


@pytest.mark.parametrize("rate", [1.0, 4.0])
def test_timing_within_5_percent(bag: Path, rate: float) -> None:
    got, player = _play(bag, rate=rate, topics=["/odom", "/clock"])
    t = got["/odom"]
    assert len(t) == 100  # 2 s at 50 Hz, nothing lost
    # first to last /odom message: 99 periods of 20 ms in the bag = 1.98 s / rate
    span = t[-1] - t[0]
    assert span == pytest.approx(1.98 / rate, rel=0.05)
    # the bag's own /clock (sim time 0 .. 1.99 s) is replayed for use_sim_time nodes
    assert got["clock_values"][0] == pytest.approx(0.0)
    assert got["clock_values"][-1] == pytest.approx(1.99, abs=1e-6)
    # offered with the simulator's liveliness lease (docs/safety.md)
    from slipctl.ros.freshness import clock_qos

    clock_pub = player.pubs["/clock"]  # type: ignore[attr-defined]
    assert clock_pub.qos_profile.liveliness_lease_duration == \
        clock_qos().liveliness_lease_duration


def test_remap_offset_and_generated_clock(bag: Path) -> None:
    got, player = _play(bag, rate=4.0, topics=["/odom"], remap=["/odom:=/moved"],
                        start_offset=1.0)
    assert got["/odom"] == []
    assert len(got["/moved"]) == 50  # the second half of the bag only
    # no /clock selected from the bag: the player generates one from the bag's log time
    vals = got["clock_values"]
    assert len(vals) >= 50
    assert vals[0] == pytest.approx(1_700_000_000.0 + 1.0, abs=1e-3)
    assert player.published == {"/odom": 50}  # type: ignore[attr-defined]
    # offered as a simulator offers it: with the liveliness lease (docs/safety.md)
    from slipctl.ros.freshness import clock_qos

    lease = player.clock_pub.qos_profile.liveliness_lease_duration  # type: ignore[attr-defined]
    assert lease == clock_qos().liveliness_lease_duration


def test_bad_bag_and_remap_are_parameter_errors(tmp_path: Path, bag: Path) -> None:
    from slipctl.nodes.player import Player

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        (tmp_path / "junk.mcap").write_bytes(b"junk")
        with pytest.raises(NodeParameterError, match="not an MCAP file"):
            Player(context=ctx, parameter_overrides=[
                Parameter("bag", value=str(tmp_path / "junk.mcap"))])
        with pytest.raises(NodeParameterError, match="not /old:=/new"):
            Player(context=ctx, parameter_overrides=[
                Parameter("bag", value=str(bag)), Parameter("remap", value=["odom=x"])])
    finally:
        rclpy.shutdown(context=ctx)


def test_timing_arithmetic() -> None:
    tm = Timing(bag_start_ns=10_000_000_000, wall_start=100.0, rate=4.0, offset_s=1.0)
    # a message 3 s into the bag: 2 s after the offset, at 4x -> 0.5 s after the start
    assert tm.due(13_000_000_000) == pytest.approx(100.5)
    assert parse_remaps(["/a:=/b"]) == {"/a": "/b"}
    with pytest.raises(ValueError, match="rate"):
        Timing(0, 0.0, rate=0.0)
