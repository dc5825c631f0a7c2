"""slipctl.ros.managed: every lifecycle transition of a toy ManagedNode through the
standard services, called from a client node (a Context per test, bounded spins)."""

from __future__ import annotations

from typing import Any

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64

from slipctl.core.errors import DomainError
from slipctl.ros.diagnostics import DIAGNOSTICS
from slipctl.ros.managed import ManagedNode
from slipctl.ros.paramspec import NodeParameterError, ParamSpec, declare_parameters
from test.rosutil import Collector, make_executor, ros_context, spin_for, spin_until


class ToyNode(ManagedNode):
    """Out = gain * in, and its last value again every 20 ms (a watchdog's rate); a
    rover named ``refuse`` is refused as a bad rover file would be."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("toy", **kwargs)

    def configure(self) -> None:
        params = declare_parameters(self, [
            ParamSpec("gain", 2.0, "out / in", lo=0.0, hi=10.0),
            ParamSpec("rover", "toy", "the rover")])
        self.pub = self.create_publisher(Float64, "/toy/out", 10)
        if params["rover"] == "refuse":
            raise DomainError("toy: rover 'refuse' is not a rover: name a rover file")
        self.gain, self.last = float(params["gain"]), 0.0
        self.create_subscription(Float64, "/toy/in", self._on_in, 10)
        self.create_timer(0.02, lambda: self.pub.publish(Float64(data=self.last)))

    def _on_in(self, msg: Float64) -> None:
        self.last = self.gain * msg.data
        self.pub.publish(Float64(data=self.last))

    def deactivate(self) -> None:
        self.last = 0.0
        self.pub.publish(Float64(data=0.0))


class Manager:
    """The standard services of node ``name``, called from a client node."""

    def __init__(self, node: Node, executor: Any, name: str = "toy") -> None:
        self.executor = executor
        self.change = node.create_client(ChangeState, f"/{name}/change_state")
        self.get = node.create_client(GetState, f"/{name}/get_state")
        self.available = node.create_client(GetAvailableTransitions,
                                            f"/{name}/get_available_transitions")

    def call(self, client: Any, request: Any) -> Any:
        assert spin_until(self.executor, client.service_is_ready, timeout=10.0)
        future = client.call_async(request)
        assert spin_until(self.executor, future.done, timeout=10.0)
        return future.result()

    def transition(self, label: str) -> bool:
        return bool(self.call(self.change, ChangeState.Request(
            transition=Transition(label=label))).success)

    def state(self) -> str:
        return str(self.call(self.get, GetState.Request()).current_state.label)

    def can(self) -> set[str]:
        reply = self.call(self.available, GetAvailableTransitions.Request())
        return {t.transition.label for t in reply.available_transitions}


def _zero_then_silence(values: list[float], n: int) -> bool:
    """From index ``n`` - 1 (the last message before the transition was asked) on: at
    most the messages in flight, then a zero, then nothing but zeros (none at all: the
    publishers are off)."""
    after = values[max(n - 1, 0):]
    if 0.0 not in after:
        return False
    first_zero = after.index(0.0)
    return first_zero <= 2 and all(v == 0.0 for v in after[first_zero:]) and len(
        after) - first_zero <= 1


def _graph(ctx: Any, **params: Any) -> tuple[ToyNode, Node, Any, Manager]:
    toy = ToyNode(context=ctx, parameter_overrides=[Parameter(k, value=v)
                                                    for k, v in params.items()])
    client = Node("manager", context=ctx)
    ex = make_executor(ctx, toy, client)
    return toy, client, ex, Manager(client, ex)


def test_unmanaged_it_configures_and_activates_itself() -> None:
    with ros_context() as ctx:
        toy, client, ex, manager = _graph(ctx)
        out = Collector(client, Float64, "/toy/out")
        try:
            assert toy.state == "active" and manager.state() == "active"
            assert spin_until(ex, lambda: len(out.msgs) >= 3, timeout=10.0)
        finally:
            ex.shutdown()
            toy.destroy_node()
            client.destroy_node()


def test_unmanaged_a_refusal_is_raised_as_the_constructor_did() -> None:
    with ros_context() as ctx, pytest.raises(DomainError, match="rover 'refuse'"):
        ToyNode(context=ctx, parameter_overrides=[Parameter("rover", value="refuse")])
    with ros_context() as ctx, pytest.raises(NodeParameterError, match="'gain' refused"):
        ToyNode(context=ctx, parameter_overrides=[Parameter("gain", value=11.0)])


def test_every_transition_through_the_standard_services() -> None:
    with ros_context() as ctx:
        toy, client, ex, manager = _graph(ctx, managed=True)
        out = Collector(client, Float64, "/toy/out")
        feed = client.create_publisher(Float64, "/toy/in", 10)
        try:
            assert manager.state() == "unconfigured"
            assert manager.can() == {"configure", "shutdown"}
            # out of order: refused, the state unchanged
            assert not manager.transition("activate")
            assert manager.state() == "unconfigured"

            assert manager.transition("configure") and manager.state() == "inactive"
            spin_for(ex, 0.2)                        # ~10 watchdog ticks, publishers off
            assert out.msgs == []
            assert not manager.transition("configure")      # inactive: refused again

            assert manager.transition("activate") and manager.state() == "active"
            assert spin_until(ex, lambda: len(out.msgs) >= 3, timeout=10.0)
            # under traffic: in = 0.5 -> out = gain 2 * 0.5 = 1.0
            for _ in range(20):
                feed.publish(Float64(data=0.5))
                spin_for(ex, 0.01)
            assert spin_until(ex, lambda: out.msgs[-1].data == pytest.approx(1.0),
                              timeout=10.0)
            assert manager.transition("deactivate") and manager.state() == "inactive"
            n_at_deactivate = len(out.msgs)
            for _ in range(20):                       # the feed goes on
                feed.publish(Float64(data=0.5))
                spin_for(ex, 0.01)
            # the zero was the last message: sent in the transition, nothing after it
            assert _zero_then_silence([m.data for m in out.msgs], n_at_deactivate)

            assert manager.transition("cleanup") and manager.state() == "unconfigured"
            assert not toy.get_publishers_info_by_topic("/toy/out") or all(
                p.node_name != "toy" for p in toy.get_publishers_info_by_topic("/toy/out"))
            assert toy.count_subscribers("/toy/in") == 0
            # configured again: the parameters stay declared, their values are read
            toy.set_parameters([Parameter("gain", value=4.0)])
            assert manager.transition("configure") and manager.transition("activate")
            for _ in range(20):
                feed.publish(Float64(data=0.5))
                spin_for(ex, 0.01)
            assert spin_until(ex, lambda: out.msgs[-1].data == pytest.approx(2.0),
                              timeout=10.0)                      # 4 * 0.5
            # shutdown from active: the zero first, then finalized
            n = len(out.msgs)
            assert manager.transition("shutdown")
            assert toy.state == "finalized"
            spin_for(ex, 0.1)
            assert _zero_then_silence([m.data for m in out.msgs], n)
        finally:
            ex.shutdown()
            toy.destroy_node()
            client.destroy_node()


def test_a_refused_configure_says_why_and_leaves_it_unconfigured() -> None:
    with ros_context() as ctx:
        toy, client, ex, manager = _graph(ctx, managed=True, rover="refuse")
        diag: list[DiagnosticArray] = []
        client.create_subscription(DiagnosticArray, DIAGNOSTICS, diag.append, 10)
        try:
            assert not manager.transition("configure")
            assert manager.state() == "unconfigured"
            assert isinstance(toy.refusal, DomainError)
            assert "rover 'refuse'" in str(toy.refusal)
            # what the attempt made is gone: the publisher made before the refusal
            assert toy.count_publishers("/toy/out") == 0

            def lifecycle_error() -> bool:
                return any(s.name == "toy: lifecycle" and s.level == DiagnosticStatus.ERROR
                           and "rover 'refuse'" in s.message for a in diag for s in a.status)
            assert spin_until(ex, lifecycle_error, timeout=10.0)
            # corrected, configured
            toy.set_parameters([Parameter("rover", value="toy")])
            assert manager.transition("configure") and manager.state() == "inactive"
            assert toy.refusal is None
            assert manager.transition("shutdown") and manager.state() == "finalized"
        finally:
            ex.shutdown()
            toy.destroy_node()
            client.destroy_node()


def test_the_lifecycle_state_is_on_diagnostics() -> None:
    with ros_context() as ctx:
        toy, client, ex, manager = _graph(ctx, managed=True)
        diag: list[DiagnosticArray] = []
        client.create_subscription(DiagnosticArray, DIAGNOSTICS, diag.append, 10)

        def latest() -> tuple[bytes, str] | None:
            got = [s for a in diag for s in a.status if s.name == "toy: lifecycle"]
            return (got[-1].level, got[-1].message) if got else None

        try:
            assert spin_until(ex, lambda: latest() is not None, timeout=10.0)
            assert latest() == (DiagnosticStatus.WARN,
                                "unconfigured: configure it (ros2 lifecycle set /toy "
                                "configure)")
            assert manager.transition("configure") and manager.transition("activate")
            assert spin_until(ex, lambda: (latest() or (b"", ""))[1].startswith("active"),
                              timeout=10.0)
            assert latest() == (DiagnosticStatus.OK, "active: commanding")
        finally:
            ex.shutdown()
            toy.destroy_node()
            client.destroy_node()
