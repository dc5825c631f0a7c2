"""The pure parts of the Foxglove bridge's control surface: parameter names and values,
control topics, the exposure rule, the latched channels and the layout's panels."""

from __future__ import annotations

import json
from pathlib import Path

import foxglove
import pytest
from rcl_interfaces.msg import ParameterType, ParameterValue
from rclpy.parameter import Parameter

from slipctl.core.terrain.heightfield import load_terrain
from slipctl.foxglove import derived as dv
from slipctl.foxglove.control import (
    TWIST,
    ControlSpecError,
    exposure_warning,
    is_loopback,
    normalize_type,
    parse_topics,
)
from slipctl.foxglove.params import full_name, split_name, to_foxglove, to_ros
from slipctl.foxglove.rover_tree import load_view_rover
from slipctl.ros.timeouts import INPUT_TIMEOUT

LAYOUT = Path(__file__).resolve().parents[1] / "docs" / "foxglove-layout.json"


def test_names_round_trip_with_dotted_parameters() -> None:
    # node names hold no dot, parameter names may (qos_overrides./clock....)
    for node, name in (("wheel_command_mux", "method"),
                       ("sim_bridge", "qos_overrides./clock.publisher.depth")):
        assert split_name(full_name(node, name)) == (node, name)
    assert full_name("/velocity_compensator", "kp") == "/velocity_compensator.kp"
    for bad in ("method", "/mux.", "/.kp", ""):
        assert split_name(bad) is None


def _value(t: int, **kw: object) -> ParameterValue:
    return ParameterValue(type=t, **kw)


def test_values_keep_their_ros_type() -> None:
    p = to_foxglove("/n.kp", _value(ParameterType.PARAMETER_DOUBLE, double_value=10.0))
    assert p.type == foxglove.ParameterType.Float64 and p.get_value() == 10.0
    p = to_foxglove("/n.a", _value(ParameterType.PARAMETER_DOUBLE_ARRAY,
                                   double_array_value=[1.0, 2.0]))
    assert p.type == foxglove.ParameterType.Float64Array and p.get_value() == [1.0, 2.0]
    p = to_foxglove("/n.m", _value(ParameterType.PARAMETER_STRING, string_value="M3"))
    assert p.get_value() == "M3"
    # JSON sends 12 for 12.0: the node's type decides
    double = _value(ParameterType.PARAMETER_DOUBLE, double_value=1.0)
    integer = _value(ParameterType.PARAMETER_INTEGER, integer_value=1)
    assert to_ros("kp", 12, double).type_ == Parameter.Type.DOUBLE
    assert to_ros("n", 3.0, integer).value == 3
    assert to_ros("n", 3.5, integer).type_ == Parameter.Type.DOUBLE   # the node refuses it
    assert to_ros("flag", True, double).type_ == Parameter.Type.BOOL  # not made a float
    with pytest.raises(ValueError, match="no ROS parameter value"):
        to_ros("x", {"a": 1}, None)


def test_control_topics() -> None:
    assert parse_topics(["/cmd_vel"]) == {"/cmd_vel": TWIST}
    assert parse_topics(["/cmd_vel", "/teleop:geometry_msgs/TwistStamped", ""]) == {
        "/cmd_vel": TWIST, "/teleop": "geometry_msgs/msg/TwistStamped"}
    assert normalize_type("geometry_msgs/Twist") == TWIST
    with pytest.raises(ControlSpecError, match="absolute"):
        parse_topics(["cmd_vel"])
    with pytest.raises(ControlSpecError, match="not installed"):
        parse_topics(["/x:no_such_msgs/msg/Nothing"])


def test_exposure() -> None:
    for host in ("127.0.0.1", "127.0.0.2", "::1", "localhost"):
        assert is_loopback(host) and exposure_warning(host, 8765, True, ["mux"]) is None
    for host in ("0.0.0.0", "192.168.1.5", "rover.local"):
        assert not is_loopback(host)
    line = exposure_warning("0.0.0.0", 8765, True, ["mux"])
    assert line is not None and "\n" not in line
    assert "anyone who can reach this port can drive the rover" in line
    assert "parameters of mux" in (exposure_warning("0.0.0.0", 1, False, ["mux"]) or "")
    assert exposure_warning("0.0.0.0", 1, False, []) is None


def test_latched_channels_have_one_definition() -> None:
    rover = load_view_rover("eldorado2")
    assert set(dv.LATCHED) | set(dv.STREAMED) == set(dv.TYPES)
    assert list(dv.Derived(rover).latched_messages()) == [dv.DESCRIPTION_TOPIC]
    d = dv.Derived(rover, load_terrain("flat", None))
    assert list(d.latched_messages()) == list(dv.LATCHED)


def _panels(node: object) -> list[str]:
    if isinstance(node, str):
        return [node]
    assert isinstance(node, dict)
    return _panels(node["first"]) + _panels(node["second"])


def test_layout_has_teleop_stop_and_parameters() -> None:
    doc = json.loads(LAYOUT.read_text())
    cfg = doc["configById"]
    assert sorted(_panels(doc["layout"])) == sorted(cfg)     # every panel placed
    teleop = next(v for k, v in cfg.items() if k.startswith("Teleop!"))
    assert teleop["topic"] == "/cmd_vel"
    # the panel publishes only while a button is held: faster than the silence limit
    assert teleop["publishRate"] > 1.0 / INPUT_TIMEOUT
    stop = next(v for k, v in cfg.items() if k.startswith("Publish!"))
    assert (stop["topicName"], stop["datatype"]) == ("/cmd_vel", TWIST)
    value = json.loads(stop["value"])
    assert all(v == 0.0 for part in ("linear", "angular") for v in value[part].values())
    assert set(value["linear"]) == set(value["angular"]) == {"x", "y", "z"}
    assert any(k.startswith("Parameters!") for k in cfg)
    diagnostics = next(v for k, v in cfg.items() if k.startswith("DiagnosticSummary!"))
    assert diagnostics["topicToRender"] == "/diagnostics"
