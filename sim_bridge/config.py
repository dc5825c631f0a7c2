"""Configuration of the simulated world (no pybullet): :class:`SimConfig`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import yaml

from sim_bridge.contact import ContactParams, SoilPatch
from sim_bridge.rover import SimRover
from slipctl.core.rover.params import soil_from_mapping, soil_preset
from slipctl.core.terrain.heightfield import Heightfield
from slipctl.core.validation import ParameterError, check_range

CONTACT_MODES = ("terramechanics", "rigid")


@dataclass(frozen=True)
class SimConfig:
    """Configuration of a :class:`SimWorld`.

    Attributes
    ----------
    terrain : name in ``config/terrains.yaml``.
    seed : overrides the random terrain's seed (None: the preset's); the only
        randomness of the world.
    heightfield : a ready terrain, used instead of ``terrain`` when given.
    rover : the rover, a :class:`sim_bridge.rover.SimRover` (None: the default rover,
        El-Dorado II, :func:`sim_bridge.rover.sim_rover`).
    dt : physics step [s].
    contact : ``"terramechanics"`` or ``"rigid"`` (bare pybullet contact).
    contact_params : regularisation and damping of the terramechanics contact.
    start_x, start_y : start position of base_link over the terrain [m].
    start_yaw : start heading [rad].
    start_clearance : height [m] added to the start pose, in which the wheels sit at
        their static sinkage (> 0: the rover is dropped and settles).
    gravity : [m/s^2].
    steering_torque : steering motor torque limit [N*m]. assumption
    steering_gain : pybullet position gain of the steering motors [-]. assumption
    solver_iterations : pybullet constraint-solver iterations [-].
    rigid_friction : wheel and body friction coefficient of rigid contact [-].
    differential_erp : position-error reduction of the rocker gear constraint [-].
    held_torque : torque limit [N*m] of the motors holding the held joints at zero.
    soil_patches : regions of the ground on other soils than the rover's
        (:class:`sim_bridge.contact.SoilPatch`; :func:`soil_patches` reads them).
    """

    terrain: str = "flat"
    seed: int | None = None
    heightfield: Heightfield | None = None
    rover: SimRover | None = None
    dt: float = 1e-3
    contact: str = "terramechanics"
    contact_params: ContactParams = field(default_factory=ContactParams)
    start_x: float = 0.0
    start_y: float = 0.0
    start_yaw: float = 0.0
    start_clearance: float = 0.0
    gravity: float = 9.81
    steering_torque: float = 20.0
    steering_gain: float = 0.3
    solver_iterations: int = 50
    rigid_friction: float = 0.8
    differential_erp: float = 0.1
    held_torque: float = 1000.0
    soil_patches: tuple[SoilPatch, ...] = ()

    def __post_init__(self) -> None:
        check_range("sim.dt", self.dt, 1e-5, 0.02)
        if self.contact not in CONTACT_MODES:
            raise ParameterError(f"sim.contact = {self.contact!r} is not one of {CONTACT_MODES}")
        check_range("sim.start_clearance", self.start_clearance, -0.05, 1.0)
        for name in ("start_x", "start_y", "start_yaw"):
            check_range(f"sim.{name}", getattr(self, name))
        check_range("sim.gravity", self.gravity, 0.0, 50.0)
        check_range("sim.steering_torque", self.steering_torque, 0.0, None, lo_open=True)
        check_range("sim.steering_gain", self.steering_gain, 0.0, 1.0, lo_open=True)
        check_range("sim.solver_iterations", self.solver_iterations, 1, 1000)
        check_range("sim.rigid_friction", self.rigid_friction, 0.0, 10.0)
        check_range("sim.differential_erp", self.differential_erp, 0.0, 1.0)
        check_range("sim.held_torque", self.held_torque, 0.0, None, lo_open=True)
        if not all(isinstance(p, SoilPatch) for p in self.soil_patches):
            raise ParameterError(f"sim.soil_patches = {self.soil_patches!r} must be "
                                 "SoilPatch records")


def soil_patches(text: str) -> tuple[SoilPatch, ...]:
    """The soil patches of ``text``, a YAML (or JSON) list of mappings ``{x_from: X0
    [m], x_to: X1 [m] (optional, default: no end), soil: NAME of config/soils.yaml or a
    soil mapping as a rover file's soil}``; empty text: none.

    Raises ParameterError naming the bad entry.
    """
    if not text.strip():
        return ()
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ParameterError(f"soil patches: not YAML: {exc}") from None
    if not isinstance(doc, list):
        raise ParameterError(f"soil patches: {text!r} is not a list of patches")
    return tuple(_patch(i, e) for i, e in enumerate(doc))


def _patch(i: int, e: Any) -> SoilPatch:
    if not isinstance(e, dict) or "x_from" not in e or "soil" not in e:
        raise ParameterError(f"soil patch {i}: {e!r} must be a mapping with x_from and soil")
    extra = set(e) - {"x_from", "x_to", "soil"}
    if extra:
        raise ParameterError(f"soil patch {i}: unknown keys {sorted(extra)}")
    v = e["soil"]
    try:
        soil = (soil_preset(v) if isinstance(v, str)
                else soil_from_mapping(str(v.get("name", f"patch_{i}")), v)
                if isinstance(v, dict) else None)
        if soil is None:
            raise ParameterError(f"soil = {v!r} must be a preset name or a mapping")
        x_to = e.get("x_to")
        return SoilPatch(float(e["x_from"]), math.inf if x_to is None else float(x_to), soil)
    except (ParameterError, TypeError, ValueError) as exc:
        raise ParameterError(f"soil patch {i}: {exc}") from None
