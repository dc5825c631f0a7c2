"""ROS parameters describing the rover and its inputs, shared by the nodes.

Defaults come from the rover preset (config/eldorado2.yaml, read when a node is
built, never at import) and from the bounded fields of the core dataclasses; a
real rover overrides them from its params file.  Geometry and joint names are
read-only: they do not change while a node runs.  Each node declares only the
parameters it uses.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from slipctl.core.inputs.plausibility import InputLimits
from slipctl.core.rover.preset import RoverGeometry, RoverParams
from slipctl.ros.paramspec import ParamSpec

#: Parameter name of each joint group, and what it lists.
JOINT_GROUPS = {
    "wheel_joints": ("wheel joint names, command order (1 FL, 2 RL, 3 RR, 4 FR)", 4),
    "steering_joints": ("steering joint names, command order", 4),
    "rocker_joints": ("rocker joint names (left, right)", 2),
}


def joint_specs(rover: RoverParams, *groups: str) -> list[ParamSpec]:
    """Read-only joint-name lists (``wheel_joints``, ``steering_joints``, ``rocker_joints``)."""
    names = {"wheel_joints": rover.wheel_joints, "steering_joints": rover.steering_joints,
             "rocker_joints": rover.rocker_joints}
    out = []
    for g in groups:
        doc, n = JOINT_GROUPS[g]
        out.append(ParamSpec(g, list(names[g]), doc, min_len=n, max_len=n, read_only=True,
                             unique=True))
    return out


def geometry_specs(rover: RoverParams) -> list[ParamSpec]:
    """Eq. 15 dimensions l, d, h [m], read-only."""
    g = rover.geometry
    return [
        ParamSpec("half_wheelbase", g.l, "l of Eq. 15: rocker pivot to steering axis [m]",
                  lo=0.01, hi=5.0, read_only=True),
        ParamSpec("half_track", g.d, "d of Eq. 15: body centre to rocker pivot [m]",
                  lo=0.01, hi=5.0, read_only=True),
        ParamSpec("steering_to_wheel", g.h, "h of Eq. 15: steering joint to wheel centre [m]",
                  lo=0.01, hi=5.0, read_only=True),
    ]


def shearing_radius_spec(rover: RoverParams) -> ParamSpec:
    """``shearing_radius`` r_s [m] of the wheels (Eq. 3), read-only."""
    return ParamSpec("shearing_radius", rover.wheel.r_s,
                     "r_s = r + lambda_s*h of the wheels (Eq. 3) [m]", lo=0.005, hi=2.0,
                     read_only=True)


def steering_limit_spec(rover: RoverParams) -> ParamSpec:
    """``steering_limit`` [rad]: the largest |steering angle| commanded."""
    return ParamSpec("steering_limit", rover.steering_limit,
                     "steering angle limit |delta| [rad]", lo=0.0, hi=3.2)


def limit_specs(*names: str) -> list[ParamSpec]:
    """Plausibility bounds (fields of :class:`InputLimits`) as parameters."""
    return [ParamSpec.from_field(InputLimits, n) for n in names]


def limits_from(values: Mapping[str, Any]) -> InputLimits:
    """The InputLimits the parameters describe (fields not declared keep their default)."""
    fields = InputLimits.__dataclass_fields__
    return InputLimits(**{k: float(v) for k, v in values.items() if k in fields})


def geometry_from(values: Mapping[str, Any]) -> RoverGeometry:
    """The RoverGeometry the parameters describe."""
    return RoverGeometry(l=float(values["half_wheelbase"]), d=float(values["half_track"]),
                         h=float(values["steering_to_wheel"]))
