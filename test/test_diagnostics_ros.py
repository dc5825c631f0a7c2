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
