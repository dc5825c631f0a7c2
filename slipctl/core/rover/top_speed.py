"""A rover's top speed, and the refusal of a speed it cannot reach (issue 26, item 9).

The top speed [m/s] is the tightest wheel velocity limit [rad/s] times the shearing
radius r_s [m]: the body speed of wheels at their limit at zero slip (Eq. 3, ``v = r_s
omega (1 - s)``).  On soil the rover is slower by its slip, so a v_d near the top
speed is reached only where the slip is small; above it, never (a run would end
``stuck`` or far behind the path).  A wheel joint without a velocity limit in the URDF
(or the rover file's ``limits:``) has the rover model's default
(:data:`slipctl.core.rover.limits.DEFAULT_WHEEL_VELOCITY`), so the top speed is always
finite for a rover file; :func:`wheel_speed_limit` returns inf only for a model whose
limits were emptied by hand.

The experiment commands (:func:`slipctl.experiments.engine.rover.refuse_unreachable`)
and the path follower's ``speed`` say so before they start.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from slipctl.core.errors import DomainError
from slipctl.core.rover.rover_file import RoverModel


class SpeedError(DomainError, ValueError):
    """A commanded speed is above the rover's top speed; the message names both."""


def wheel_speed_limit(model: RoverModel) -> float:
    """The tightest velocity limit [rad/s] of the wheel joints (inf: none given)."""
    speeds = [abs(float(v)) for w in model.wheel_joints
              if (v := model.limits.get(w, {}).get("velocity")) is not None and v]
    return min(speeds) if speeds else math.inf


def top_speed(rover: RoverModel) -> tuple[float, float, float]:
    """(top speed [m/s], wheel velocity limit [rad/s], r_s [m]) of a rover model."""
    omega = wheel_speed_limit(rover)
    r_s = float(rover.wheel.r_s)
    return omega * r_s, omega, r_s


def unreachable(speeds: Iterable[float], rover: RoverModel,
                what: str = "v_d") -> str | None:
    """None when every speed [m/s] is within the rover's top speed, else the line that
    says which is not: ``v_d 0.2 m/s is above this rover's top speed 0.071 m/s (...)``."""
    top, omega, r_s = top_speed(rover)
    for v in speeds:
        if abs(float(v)) > top:
            return (f"{what} {float(v):g} m/s is above this rover's top speed {top:.3g} m/s "
                    f"({rover.name}: wheel velocity limit {omega:g} rad/s x r_s "
                    f"{r_s:g} m)")
    return None
