"""Lockstep keeps its pace and its determinism under faults (issues: lockstep stalls;
a watchdog stop is never an answer; a CPU hog changes nothing)."""

from __future__ import annotations

import math
import subprocess
import sys
import time
from collections.abc import Callable, Iterator

import pytest
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool

from sim_bridge.node import SimBridgeNode
from slipctl.experiments.engine.runner import run_closed_loop
from slipctl.experiments.engine.spec import RunSpec
from slipctl.nodes.controller import CONTROLLER_NODES
from slipctl.nodes.path_follower import PathFollowerNode
from slipctl.ros import topics
from slipctl.ros.convert import WATCHDOG, encode_command, stamp_ns
from slipctl.ros.entry import make_executor
from test.rosutil import ros_context, spin_until

PERIODS = 150


@pytest.fixture
def ctx() -> Iterator[Context]:
    with ros_context() as c:
        yield c


class Answerer(Node):
    """Answers every /odom with ``reply(stamp_ns)`` on the wheel command topic."""

    def __init__(self, reply: Callable[[int], Float64MultiArray], **kw: object) -> None:
        super().__init__("answerer", **kw)  # type: ignore[arg-type]
        self._reply = reply
        self._pub = self.create_publisher(Float64MultiArray, topics.WHEEL_COMMANDS, 10)
        self.create_subscription(Odometry, topics.ODOM, self._on_odom, 10)

    def _on_odom(self, msg: Odometry) -> None:
        self._pub.publish(self._reply(stamp_ns(msg.header.stamp)))


def bridge(ctx: Context, **params: object) -> SimBridgeNode:
    return SimBridgeNode(context=ctx, parameter_overrides=[
        Parameter(k, value=v) for k, v in {"terrain": "flat", **params}.items()])


def rtf(b: SimBridgeNode, ex: Executor, periods: int = PERIODS) -> float:
    """Real-time factor of ``periods`` lockstep periods."""
    t0, s0 = time.monotonic(), b.sim_time
    for _ in range(periods):
        b.step_period(ex)
    return (b.sim_time - s0) / (time.monotonic() - t0)


def test_refused_commands_do_not_stall_lockstep(ctx: Context) -> None:
    valid = [True]
    answerer = Answerer(lambda s: encode_command([1.0 if valid[0] else math.nan] * 4, s),
                        context=ctx)
    b = bridge(ctx)
    ex = make_executor("events", context=ctx)
    for n in (b, answerer):
        ex.add_node(n)
    assert spin_until(ex, lambda: answerer.count_subscribers(topics.WHEEL_COMMANDS) > 0)
    rtf(b, ex, 20)                                   # warm up
    fast, slow = [], []
    rejected = timeouts = 0
    for _ in range(3):                  # interleaved, best of 3: robust to a busy machine
        valid[0] = True
        fast.append(rtf(b, ex, PERIODS // 3))
        valid[0] = False
        before = b.counters
        slow.append(rtf(b, ex, PERIODS // 3))
        after = b.counters
        rejected += after["rejected"] - before["rejected"]
        timeouts += after["lockstep_timeouts"] - before["lockstep_timeouts"]
    # every period answered by a refused command, none waiting the 1 s lockstep
    # timeout (which made it ~0.01x real time before)
    assert rejected >= 3 * (PERIODS // 3) - 3
    assert timeouts <= 3
    # nor a part of it: a period of wall cost c at the valid runs' real-time factor
    # 0.01 s / c, with a wait w added, runs at c / (c + w) of it; a refused command
    # that waited even 3 periods' worth (w = 3 c) would give 0.25. (The bound is loose
    # for a machine busy with other work: 0.8 failed at a load average of 13 on 2 cores.)
    assert max(slow) >= 0.25 * max(fast), (slow, fast)
    ex.shutdown()
    for n in (b, answerer):
        n.destroy_node()


def test_watchdog_stops_and_late_answers_are_not_answers(ctx: Context) -> None:
    stamps: list[int] = []
    b = bridge(ctx, lockstep_timeout=0.005)
    late = Answerer(lambda s: encode_command([1.0] * 4, s + 10_000_000), context=ctx)
    ex = make_executor("events", context=ctx)
    for n in (b, late):
        ex.add_node(n)
    assert spin_until(ex, lambda: late.count_subscribers(topics.WHEEL_COMMANDS) > 0)
    for _ in range(20):
        stamps.append(b.step_period(ex).step)
    c = b.counters
    # an answer to another period is ignored: every period waits its timeout
    assert c["lockstep_timeouts"] == 20 and c["late"] >= 15 and c["wheel_commands"] == 0
    ex.remove_node(late)
    late.destroy_node()
    stop = Answerer(lambda s: encode_command([0.0] * 4, WATCHDOG), context=ctx)
    ex.add_node(stop)
    assert spin_until(ex, lambda: stop.count_subscribers(topics.WHEEL_COMMANDS) > 0)
    for _ in range(20):
        b.step_period(ex)
    c2 = b.counters
    # a watchdog stop is applied (a valid command) but never taken for the answer
    assert c2["lockstep_timeouts"] - c["lockstep_timeouts"] == 20
    assert c2["wheel_commands"] >= 15
    ex.shutdown()
    for n in (b, stop):
        n.destroy_node()


def _graph(ctx: Context) -> tuple[SimBridgeNode, Executor, list[Node]]:
    sim = [Parameter("use_sim_time", value=True)]
    nodes: list[Node] = [cls(context=ctx, parameter_overrides=sim) for cls in CONTROLLER_NODES]
    nodes.append(PathFollowerNode(context=ctx, parameter_overrides=[
        *sim, Parameter("speed", value=0.2)]))
    b = bridge(ctx)
    ex = make_executor("events", context=ctx)
    for n in (b, *nodes):
        ex.add_node(n)
    deadline = time.monotonic() + 2.0
    while time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.05)
    return b, ex, nodes


@pytest.mark.slow
def test_an_estopped_controller_answers_every_period(ctx: Context) -> None:
    b, ex, nodes = _graph(ctx)
    rtf(b, ex, 50)
    client = nodes[-1].create_client(SetBool, "/wheel_command_mux/estop")
    assert client.wait_for_service(timeout_sec=10.0)

    def estop(on: bool) -> None:
        fut = client.call_async(SetBool.Request(data=on))
        assert spin_until(ex, fut.done)

    running, stopped = [], []
    timeouts = 0
    for _ in range(3):                  # interleaved, best of 3: robust to a busy machine
        estop(False)
        running.append(rtf(b, ex, PERIODS // 3))
        estop(True)
        before = b.counters
        stopped.append(rtf(b, ex, PERIODS // 3))
        timeouts += b.counters["lockstep_timeouts"] - before["lockstep_timeouts"]
        assert max(abs(v) for v in b.wheel_targets) == 0.0
    # the mux answers each period with a stop: no lockstep timeouts, the same pace
    assert timeouts == 0
    assert max(stopped) >= 0.8 * max(running), (stopped, running)
    ex.shutdown()
    for n in (b, *nodes):
        n.destroy_node()


@pytest.mark.slow
def test_a_cpu_hog_does_not_change_a_lockstep_run(tmp_path: object) -> None:
    spec = RunSpec(terrain="bumped_unsymmetrical", method="M3", v_d=0.2, x_end=0.9,
                   x_from=0.3, x_to=0.8, t_limit=10.0)
    quiet = run_closed_loop(spec)
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        loaded = run_closed_loop(spec)
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    assert quiet.status == loaded.status == "ok"
    assert loaded.wall_time > 0.0 and quiet.periods == loaded.periods
    # the same metrics, bit for bit: the watchdog never fired inside the healthy run
    # and no command was taken for another period's answer
    assert quiet.sim_time == loaded.sim_time and quiet.final_x == loaded.final_x
    for key in ("effective_work", "time", "mean_speed"):
        assert getattr(quiet.metrics, key) == getattr(loaded.metrics, key), key
    # the slip means come from /slip_estimator/slip, a message without a header that
    # the bag tools place in simulated time by its receive time: jitter may move a
    # sample or two across the window's ends (~50 samples of slips that change by
    # < 3e-3 from one sample to the next: < 1e-4 on the mean)
    assert quiet.metrics.slip_mean_per_wheel is not None
    assert loaded.metrics.slip_mean_per_wheel == pytest.approx(
        quiet.metrics.slip_mean_per_wheel, abs=1e-4)
    assert quiet.lockstep_timeouts == loaded.lockstep_timeouts == 0
