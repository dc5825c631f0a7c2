"""The Foxglove layout of ``slipctl view`` for any rover (``slipctl view --layout FILE``).

One 3-D panel (the rover's URDF on /robot_description, /tf, the terrain mesh, the
contact-force arrows and slip labels), a plot of the estimated slips and one of the
wheel commands with one line per wheel of the rover (``s1`` .. ``sn``, ``omega1`` ..
``omegan``, wheel order of the rover file, named in the plot titles), the body speed
against v_d, the Teleop panel and the stop button on /cmd_vel, the Parameters panel and
the Diagnostics panel (Foxglove's Diagnostics summary of ``/diagnostics``: every node's
statuses, the worst first; slipctl.ros.node_health).
docs/foxglove-layout.json is this layout for El-Dorado II (``slipctl view --layout
docs/foxglove-layout.json``; a test keeps them equal).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

_ZERO_TWIST = json.dumps({"linear": {"x": 0.0, "y": 0.0, "z": 0.0},
                          "angular": {"x": 0.0, "y": 0.0, "z": 0.0}}, indent=2)


def _plot(title: str, lines: Sequence[tuple[str, str]]) -> dict[str, Any]:
    return {"title": title,
            "paths": [{"value": v, "enabled": True, "timestampMethod": "receiveTime",
                       "label": label} for v, label in lines],
            "showXAxisLabels": True, "showYAxisLabels": True, "showLegend": True,
            "legendDisplay": "floating", "isSynced": True, "xAxisVal": "timestamp",
            "followingViewWidth": 20}


def _wheel_list(wheels: Sequence[str]) -> str:
    """``1 wheel_1, 2 wheel_2, ...``: which line is which wheel."""
    return ", ".join(f"{i} {w}" for i, w in enumerate(wheels, start=1))


def _three_d(label: str) -> dict[str, Any]:
    return {
        "cameraState": {"distance": 3.0, "perspective": True, "phi": 55, "thetaOffset": 35,
                        "targetOffset": [0, 0, 0], "target": [0, 0, 0],
                        "targetOrientation": [0, 0, 0, 1], "fovy": 45, "near": 0.01,
                        "far": 500},
        "followMode": "follow-position", "followTf": "base_link",
        "scene": {"enableStats": False, "transforms": {"showLabel": False, "axisScale": 0.5}},
        "transforms": {},
        "topics": {t: {"visible": True} for t in ("/terrain/mesh", "/wheel_markers",
                                                  "/robot_description", "/tf", "/tf_static")},
        "layers": {
            "grid": {"layerId": "foxglove.Grid", "visible": True, "frameId": "odom",
                     "size": 10, "divisions": 20, "lineWidth": 1, "color": "#248eff40",
                     "position": [0, 0, -0.001], "rotation": [0, 0, 0], "order": 1},
            "urdf": {"layerId": "foxglove.Urdf", "visible": True, "sourceType": "topic",
                     "topic": "/robot_description", "label": label, "order": 2}},
        "publish": {"type": "point", "poseTopic": "/move_base_simple/goal",
                    "pointTopic": "/clicked_point", "poseEstimateTopic": "/initialpose",
                    "poseEstimateXDeviation": 0.5, "poseEstimateYDeviation": 0.5,
                    "poseEstimateThetaDeviation": 0.26179939},
        "imageMode": {},
        "foxglovePanelTitle": "Rover on its terrain (forces: red arrows, slips: labels)"}


def layout(name: str, wheels: Sequence[str], base_link: str = "base_link") -> dict[str, Any]:
    """The layout (a JSON document) for a rover called ``name`` with ``wheels`` (wheel
    link or joint names, wheel order) and body frame ``base_link`` (the camera follows
    it)."""
    three_d = _three_d(name)
    three_d["followTf"] = base_link
    n = range(len(wheels))
    return {
        "configById": {
            "3D!rover": three_d,
            "Plot!slips": _plot(
                f"Wheel slips (estimated) [-]: {_wheel_list(wheels)}",
                [(f"/slip_estimator/slip.data[{i}]", f"s{i + 1}") for i in n]),
            "Plot!speed": _plot("Body speed v against v_d [m/s]",
                                [("/odom.twist.twist.linear.x", "v (odom)"),
                                 ("/cmd_vel.linear.x", "v_d (cmd_vel)")]),
            "Plot!wheels": _plot(
                f"Wheel commands [rad/s]: {_wheel_list(wheels)}",
                [(f"/wheel_velocity_controller/commands.data[{i}]", f"omega{i + 1}")
                 for i in n]),
            "Teleop!drive": {
                "topic": "/cmd_vel", "publishRate": 10,
                "upButton": {"field": "linear-x", "value": 0.2},
                "downButton": {"field": "linear-x", "value": -0.2},
                "leftButton": {"field": "angular-z", "value": 0.3},
                "rightButton": {"field": "angular-z", "value": -0.3},
                "foxglovePanelTitle": "Teleop: v_d on /cmd_vel (slipctl view --allow-control)"},
            "Publish!stop": {
                "topicName": "/cmd_vel", "datatype": "geometry_msgs/msg/Twist",
                "buttonText": "STOP (v_d = 0)",
                "buttonTooltip": "publish a zero Twist on /cmd_vel now",
                "buttonColor": "#d32f2f", "advancedView": False, "value": _ZERO_TWIST,
                "foxglovePanelTitle": "Stop"},
            "Parameters!controller": {
                "title": "Controller parameters (/wheel_command_mux.method, "
                         "/velocity_compensator.kp, ...)"},
            "DiagnosticSummary!health": {
                "topicToRender": "/diagnostics", "minLevel": 0, "sortByLevel": True,
                "pinnedIds": [], "hardwareIdFilter": "",
                "foxglovePanelTitle": "Diagnostics: each node's inputs, stops, saturation, "
                                      "slip trust, rover, clock"}},
        "globalVariables": {}, "userNodes": {}, "playbackConfig": {"speed": 1},
        "layout": {
            "first": "3D!rover",
            "second": {
                "first": "Plot!slips",
                "second": {
                    "first": {"first": "Plot!speed", "second": "Plot!wheels",
                              "direction": "column"},
                    "second": {
                        "first": {"first": "Teleop!drive", "second": "Publish!stop",
                                  "direction": "column", "splitPercentage": 70},
                        "second": {"first": "Parameters!controller",
                                   "second": "DiagnosticSummary!health",
                                   "direction": "column", "splitPercentage": 40},
                        "direction": "row", "splitPercentage": 40},
                    "direction": "column", "splitPercentage": 55},
                "direction": "column", "splitPercentage": 25},
            "direction": "row", "splitPercentage": 55}}


def layout_text(name: str, wheels: Sequence[str], base_link: str = "base_link") -> str:
    """:func:`layout` as the JSON text written to a file (indent 2, final newline)."""
    return json.dumps(layout(name, wheels, base_link), indent=2) + "\n"


def write_layout(path: str | Path, name: str, wheels: Sequence[str],
                 base_link: str = "base_link") -> Path:
    """Write :func:`layout_text` to ``path`` (folders made); returns the path."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(layout_text(name, wheels, base_link))
    return p
