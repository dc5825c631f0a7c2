"""Recorded wheel speeds to wheel angular velocity [rad/s]: the unit, gear and encoder.

One scale for the live slip estimator (its ``wheel_speed_unit``, ``gear_ratio`` and
``ticks_per_rev`` parameters) and the offline slip of a whole recording (the bag
tools' ``--wheel-speed-unit``): a real rover's /joint_states may report motor rpm or
encoder ticks per second, not the wheel's rad/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from slipctl.core.errors import DomainError

#: The units a recorded wheel speed may be in.
UNITS = ("rad/s", "rpm", "ticks")


class WheelSpeedError(DomainError):
    """A wheel speed scale that cannot be: an unknown unit, a zero gear ratio."""


@dataclass(frozen=True)
class WheelSpeedScale:
    """How recorded wheel speeds map to wheel angular velocity [rad/s].

    ``unit``: ``rad/s`` (value / gear_ratio), ``rpm`` (motor revolutions per
    minute: value * 2 pi / 60 / gear_ratio) or ``ticks`` (encoder ticks per
    second: value * 2 pi / (ticks_per_rev * gear_ratio)).  ``gear_ratio``: motor
    revolutions per wheel revolution (1: the value is the wheel's own);
    ``ticks_per_rev``: encoder ticks per motor revolution.
    """

    unit: str = "rad/s"
    gear_ratio: float = 1.0
    ticks_per_rev: float | None = None

    def __post_init__(self) -> None:
        if self.unit not in UNITS:
            raise WheelSpeedError(f"wheel speed unit {self.unit!r} is not one of "
                                  + ", ".join(UNITS))
        if not (math.isfinite(self.gear_ratio) and self.gear_ratio != 0.0):
            raise WheelSpeedError(f"gear ratio {self.gear_ratio!r} must be finite and "
                                  "non-zero")
        if self.unit == "ticks" and not (self.ticks_per_rev is not None
                                         and math.isfinite(self.ticks_per_rev)
                                         and self.ticks_per_rev > 0.0):
            raise WheelSpeedError(f"unit ticks needs ticks_per_rev > 0, got "
                                  f"{self.ticks_per_rev!r}")

    @property
    def factor(self) -> float:
        """Wheel rad/s per recorded unit."""
        if self.unit == "rpm":
            return 2.0 * math.pi / 60.0 / self.gear_ratio
        if self.unit == "ticks":
            return 2.0 * math.pi / (float(self.ticks_per_rev or 1.0) * self.gear_ratio)
        return 1.0 / self.gear_ratio
