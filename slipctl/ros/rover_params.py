"""ROS parameters of the rover's limits and the inputs' plausibility, shared by the nodes.

The rover itself (joints, geometry, shearing radius) is the rover model's
(:mod:`slipctl.ros.rover_source`); the defaults here come from the default rover
(El-Dorado II, config/rovers/eldorado2.yaml, read when a node is built, never at import)
and from the bounded fields of the core dataclasses.  Each node declares only the
parameters it uses.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from slipctl.core.inputs.plausibility import InputLimits
from slipctl.core.rover.limits import DEFAULT_STOP_DECELERATION
from slipctl.ros.paramspec import ParamSpec


def steering_limit_spec(default: float) -> ParamSpec:
    """``steering_limit`` [rad]: the largest |steering angle| commanded (``default``: the
    default rover's steering travel); each steered wheel is also held to its own."""
    return ParamSpec("steering_limit", float(default),
                     "steering angle limit |delta| [rad]", lo=0.0, hi=3.2)


def wheel_ramp_specs() -> list[ParamSpec]:
    """The wheel command mux's ramp parameters beside ``omega_max`` and ``alpha_max``:
    ``keep_curvature`` and ``stop_deceleration`` [rad/s^2] (docs/safety.md)."""
    return [
        ParamSpec("keep_curvature", False, "at omega_max and alpha_max scale every wheel's "
                  "speed alike (a skid-steer's turn keeps its curvature, slower); false: "
                  "each wheel clipped on its own"),
        ParamSpec("stop_deceleration", DEFAULT_STOP_DECELERATION, "a standstill /cmd_vel "
                  "winds the wheels down to zero at this [rad/s^2] (the fastest wheel, the "
                  "others in proportion); any other stop: zeros at once", lo=0.0,
                  hi=1.0e4, lo_open=True),
    ]


def limit_specs(*names: str) -> list[ParamSpec]:
    """Plausibility bounds (fields of :class:`InputLimits`) as parameters."""
    return [ParamSpec.from_field(InputLimits, n) for n in names]


def limits_from(values: Mapping[str, Any]) -> InputLimits:
    """The InputLimits the parameters describe (fields not declared keep their default)."""
    fields = InputLimits.__dataclass_fields__
    return InputLimits(**{k: float(v) for k, v in values.items() if k in fields})
