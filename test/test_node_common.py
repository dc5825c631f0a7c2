"""Validated ROS parameters (slipctl.ros.paramspec) on a real rclpy node."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future

from slipctl.ros.entry import make_executor
from slipctl.ros.paramspec import NodeParameterError, ParamSpec, declare_parameters

SPECS = [
    ParamSpec("gain", 10.0, "proportional gain [-]", lo=0.0, hi=100.0),
    ParamSpec("mode", "M3", "command law", choices=("M1", "M2", "M3")),
    ParamSpec("joints", ["a", "b"], "joint names", min_len=2, max_len=2, read_only=True),
]


@pytest.fixture
def context() -> Iterator[Context]:
    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


def test_defaults_and_descriptor(context: Context) -> None:
    node = Node("p", context=context)
    values = declare_parameters(node, SPECS)
    assert values == {"gain": 10.0, "mode": "M3", "joints": ["a", "b"]}
    desc = node.describe_parameter("gain")
    assert desc.description == "proportional gain [-]"
    assert desc.floating_point_range[0].to_value == 100.0
    assert node.describe_parameter("joints").read_only
    node.destroy_node()


def test_bad_initial_value_names_parameter_value_range(context: Context) -> None:
    node = Node("p", context=context, parameter_overrides=[Parameter("gain", value=-5.0)])
    with pytest.raises(NodeParameterError) as exc:
        declare_parameters(node, SPECS)
    text = str(exc.value)
    assert "gain" in text and "-5.0" in text and "[0, 100]" in text
    node.destroy_node()


def test_bad_choice_at_start(context: Context) -> None:
    node = Node("p", context=context, parameter_overrides=[Parameter("mode", value="M9")])
    with pytest.raises(NodeParameterError, match=r"'mode' = 'M9'.*M1, M2, M3"):
        declare_parameters(node, SPECS)
    node.destroy_node()


def test_runtime_change_validated_and_reported(context: Context) -> None:
    node = Node("p", context=context)
    seen: list[dict[str, object]] = []
    declare_parameters(node, SPECS, on_change=seen.append)
    ok = node.set_parameters([Parameter("mode", value="m1")])[0]
    assert ok.successful
    assert seen == [{"mode": "M1"}]      # accepted in any case, handed over canonical
    bad = node.set_parameters([Parameter("mode", value="M7")])[0]
    assert not bad.successful
    assert "M7" in bad.reason and "M1" in bad.reason
    assert bad.reason.startswith("p: ")      # the refusal names the node
    nan = node.set_parameters([Parameter("gain", value=float("nan"))])[0]
    assert not nan.successful
    ro = node.set_parameters([Parameter("joints", value=["x", "y"])])[0]
    assert not ro.successful
    assert node.get_parameter("mode").value == "m1"
    node.destroy_node()


def _one_tick(executor: Executor, context: Context) -> int:
    """Spin ``executor`` on a node whose 1 ms timer cancels itself at its first call and
    completes the future spun on; how often the timer's callback ran."""
    node = Node("ticker", context=context)
    done: Future = Future()
    ticks: list[int] = []

    def tick() -> None:
        ticks.append(1)
        timer.cancel()
        done.set_result(len(ticks))

    timer = node.create_timer(0.001, tick)
    executor.add_node(node)
    executor.spin_until_future_complete(done, timeout_sec=30.0)
    executor.remove_node(node)
    node.destroy_node()
    return len(ticks)


def test_make_executor(context: Context) -> None:
    # each name gives its executor (rclpy.experimental.EventsExecutor is a factory of the
    # C++ class of that name), on the given context (names in any case), and the executor
    # runs the callbacks of the nodes added to it: the timer fires once, then cancels
    for kind, cls in (("events", "EventsExecutor"), ("single", "SingleThreadedExecutor"),
                      ("Events", "EventsExecutor")):
        ex = make_executor(kind, context=context)
        assert type(ex).__name__ == cls, (kind, type(ex))
        assert ex.context is context
        assert _one_tick(ex, context) == 1, kind
        ex.shutdown()
    with pytest.raises(ValueError, match=r"executor 'bogus' is not one of: events, single"):
        make_executor("bogus", context=context)


def test_initial_choice_is_normalised(context: Context) -> None:
    node = Node("p", context=context, parameter_overrides=[Parameter("mode", value="m2")])
    assert declare_parameters(node, SPECS)["mode"] == "M2"
    node.destroy_node()


def test_spec_from_a_bounded_field_and_plain_numbers(context: Context) -> None:
    import numpy as np

    from slipctl.core.control.pid import PidParams

    spec = ParamSpec.from_field(PidParams, "tau_d", "derivative_filter")
    assert spec.default == PidParams().tau_d and "[s]" in spec.description
    assert spec.check(-1.0) is not None and spec.check(0.5) is None
    lim = ParamSpec.from_field(PidParams, "max_accel")      # an open interval (0, 1e4]
    reason = lim.check(np.float64(0.0))
    assert reason is not None and "np.float64" not in reason and "(0, 10000]" in reason
    joints = ParamSpec("joints", ["a", "b"], "names", min_len=2, max_len=2, unique=True)
    assert joints.check(["a", "a"]) is not None and joints.check(["a", "b"]) is None
