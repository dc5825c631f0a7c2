"""slipctl.ros.diagnostics: a HealthBoard on /diagnostics as DiagnosticArray."""

from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node

from slipctl.core.health import Level
from slipctl.ros.diagnostics import DIAGNOSTICS, DiagnosticsPublisher
from test.rosutil import make_executor, ros_context, spin_until


def test_statuses_arrive_as_the_standard_message() -> None:
    with ros_context() as ctx:
        node, probe = Node("health_node", context=ctx), Node("probe", context=ctx)
        got: list[DiagnosticArray] = []
        probe.create_subscription(DiagnosticArray, DIAGNOSTICS, got.append, 10)
        diag = DiagnosticsPublisher(node, hardware_id="ElDoradoII")
        diag.board.set("odometry", Level.ERROR, "odometry is 0.8 s old", age=0.8,
                       rate=math.nan)
        ex = make_executor(ctx, node, probe)
        try:
            assert spin_until(ex, lambda: bool(got), timeout=10.0)
            status = got[0].status[0]
            assert status.name == "health_node: odometry"
            assert status.level == DiagnosticStatus.ERROR
            assert status.hardware_id == "ElDoradoII"
            assert {kv.key: kv.value for kv in status.values} == {"age": "0.8",
                                                                 "rate": "not finite"}
            # the next status (when: test_health's board tests)
            diag.board.set("odometry", Level.OK, "fresh")
            assert spin_until(ex, lambda: got[-1].status[0].level == DiagnosticStatus.OK,
                              timeout=10.0)
        finally:
            ex.shutdown()
            node.destroy_node()
            probe.destroy_node()


def test_on_the_bus_a_tick_waits_for_the_command() -> None:
    """On the controller's bus a tick runs right after the next wheel command (none in
    between), and at the timer's next turn when no command came (the ticks go on)."""
    from slipctl.ros.inprocess import InProcessBus

    class _Command:                          # a publisher of the wheel command, shared
        topic_name, msg_type = "/cmd", bytes

        def publish(self, msg: bytes) -> None:
            pass

    with ros_context() as ctx:
        node = Node("health_node", context=ctx)
        bus = InProcessBus(collect_after=("/cmd",))
        node.bus = bus                            # type: ignore[attr-defined]
        command = bus.share(_Command())
        diag = DiagnosticsPublisher(node, tick=0.05)
        ticks: list[str] = []
        diag.board.tick = lambda dt: ticks.append("tick")   # type: ignore[method-assign]
        ex = make_executor(ctx, node)
        try:
            assert spin_until(ex, lambda: diag._due, timeout=10.0)
            assert ticks == []                    # waiting for a command
            command.publish(b"wheels")
            assert ticks == ["tick"]              # right after it
            # no command since: ticks at the timer's turn (every other turn: 0.1 s)
            assert spin_until(ex, lambda: len(ticks) >= 3, timeout=10.0)
        finally:
            ex.shutdown()
            node.destroy_node()
