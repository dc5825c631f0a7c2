"""The rover preset (El-Dorado II): geometry, masses, actuators, joint names."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from slipctl.core.rover.params import (
    SoilParams,
    WheelParams,
    load_yaml_mapping,
    soil_preset,
    wheel_preset,
)
from slipctl.core.validation import ParameterError, check_range
from slipctl.paths import config_dir


@dataclass(frozen=True)
class RoverGeometry:
    """Eq. 15 dimensions [m]: half wheelbase l, half track d, steering-to-wheel drop h."""

    l: float
    d: float
    h: float
    body_com: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name in ("l", "d", "h"):
            check_range(f"geometry.{name}", getattr(self, name), 0.0, None, lo_open=True)

    def wheel_offsets(self) -> np.ndarray:
        """Wheel centres in base_link at zero joint angles, rows = wheels 1-4 [m]."""
        l, d, h = self.l, self.d, self.h
        return np.array([[l, d, -h], [-l, d, -h], [-l, -d, -h], [l, -d, -h]])


@dataclass(frozen=True)
class RoverParams:
    """A four-wheeled rocker rover (El-Dorado II).  Masses [kg], torques [N*m]."""

    name: str
    wheel: WheelParams
    soil: SoilParams
    geometry: RoverGeometry
    body_mass: float
    rocker_mass: float
    steering_mass: float
    wheel_mass: float
    body_size: tuple[float, float, float]
    differential: bool
    rocker_limit: float
    steering_limit: float
    t_max: float
    omega_max: float
    alpha_max: float
    wheel_joints: tuple[str, ...]
    steering_joints: tuple[str, ...]
    rocker_joints: tuple[str, ...]

    def __post_init__(self) -> None:
        for name in ("body_mass", "rocker_mass", "steering_mass", "wheel_mass", "t_max",
                     "omega_max", "alpha_max", "rocker_limit", "steering_limit"):
            check_range(f"rover.{name}", getattr(self, name), 0.0, None, lo_open=True)
        if len(self.wheel_joints) != 4 or len(self.steering_joints) != 4:
            raise ParameterError(
                f"rover needs 4 wheel and 4 steering joints, got {self.wheel_joints!r}, "
                f"{self.steering_joints!r}")
        if len(self.rocker_joints) != 2:
            raise ParameterError(f"rover needs 2 rocker joints, got {self.rocker_joints!r}")

    @property
    def total_mass(self) -> float:
        """Whole-rover mass [kg]."""
        return self.body_mass + 2 * self.rocker_mass + 4 * (self.steering_mass + self.wheel_mass)

    def weight(self, g: float = 9.81) -> float:
        """Whole-rover weight G [N] for gravity g [m/s^2]."""
        return self.total_mass * g


def load_rover(path: Path | None = None) -> RoverParams:
    """The rover of ``config/eldorado2.yaml`` (or ``path``), wheel and soil resolved."""
    p = path or config_dir() / "eldorado2.yaml"
    try:
        data = load_yaml_mapping(p)["rover"]
        g = data["geometry"]
        m = data["mass"]
        a = data["actuators"]
        j = data["joints"]
        return RoverParams(
            name=str(data["name"]), wheel=wheel_preset(data["wheel"]),
            soil=soil_preset(data["soil"]),
            geometry=RoverGeometry(l=float(g["l"]), d=float(g["d"]), h=float(g["h"]),
                                   body_com=tuple(float(v) for v in g["body_com"])),  # type: ignore[arg-type]
            body_mass=float(m["body"]), rocker_mass=float(m["rocker"]),
            steering_mass=float(m["steering"]), wheel_mass=float(m["wheel"]),
            body_size=tuple(float(v) for v in data["body_size"]),  # type: ignore[arg-type]
            differential=bool(data["differential"]),
            rocker_limit=float(data["rocker_limit"]),
            steering_limit=float(data["steering_limit"]),
            t_max=float(a["t_max"]), omega_max=float(a["omega_max"]),
            alpha_max=float(a["alpha_max"]),
            wheel_joints=tuple(j["wheel"]), steering_joints=tuple(j["steering"]),
            rocker_joints=tuple(j["rocker"]))
    except (OSError, KeyError, TypeError, yaml.YAMLError) as exc:
        raise ParameterError(f"bad rover preset {p}: {exc!r}") from exc
