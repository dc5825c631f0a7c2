"""The rover file: any rover from its URDF, plus what a URDF lacks (docs/rovers.md).

A YAML file, every path relative to it::

    rover:
      name: my_rover
      urdf: my_rover.urdf         # kinematic chain, wheel radii, axes, limits, inertials
      wheel: ElDoradoII           # preset of config/wheels.yaml (width, lugs), or a
                                  # mapping {b, h, n_lugs, lambda_s}; radius from the URDF
      soil: hit_lss1_ding2015     # preset of config/soils.yaml
      mass: 60.0                  # optional [kg]: scale the URDF's inertials to this total
                                  # (needed only when the URDF's links weigh 0)
      # optional, for what the URDF leaves ambiguous (defaults: slipctl.core.rover.roles)
      base_link: base_link
      wheel_joints: [fl_wheel, ...]          # wheel order of every per-wheel array
      steering_joints: {fl_wheel: fl_steer, ml_wheel: null}
      passive_joints: [rocker_l, rocker_r]   # free suspension
      held_joints: [mast_joint]              # held at 0
      differential: [rocker_l, rocker_r]     # body pitch = mean of the two (default: a
                                             # <mimic> pair turning opposite ways)
      limits: {fl_steer: {lower: -1.0, upper: 1.0}, fl_wheel: {velocity: 3.0, effort: 15}}
      wheel_kinds: {fl_wheel: {kind: mecanum, roller_angle: 0.785}}   # default standard
      effective_track: 0.62                  # [m], skid-steer turning (docs/bags.md)
      packages: {my_rover_description: ../my_rover_description}  # package:// and $(find)
      xacro_args: {prefix: ""}               # with urdf: my_rover.urdf.xacro (expanded)

:func:`load_rover_file` reads it (:func:`rover_from_urdf_text` a bare URDF text, such
as a driver's ``/robot_description``, with the same keys as options) into a
:class:`RoverModel`: the parsed URDF
(:func:`slipctl.core.rover.urdf_model.parse_urdf`), the joint roles
(:func:`slipctl.core.rover.roles.assign_roles`), the link masses, the wheel (radius
from the URDF) and the soil.  :meth:`RoverModel.joint_table` is the general Eq. 14's
input (:class:`slipctl.core.kinematics.chain.JointTable`); :meth:`RoverModel.description`
is what the bag tools read.

What a valid URDF leaves out is read as the URDF spec says, or defaulted with a
warning, never refused:

* links without ``<inertial>`` are massless; ``mass:`` is needed only when the whole
  rover weighs 0 (then the masses come from the shapes, :mod:`slipctl.core.rover.masses`);
* an inertia tensor a little off the triangle inequality is repaired, with one warning
  (:mod:`slipctl.core.rover.inertia`);
* a wheel or steering joint without velocity, effort or travel limits gets the
  controller's defaults, with a warning (:mod:`slipctl.core.rover.limits`);
* a ``<mimic>`` rocker pair turning opposite ways is the differential
  (:mod:`slipctl.core.rover.couplings`).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from slipctl.core.kinematics.chain import FIXED, PRISMATIC, REVOLUTE, JointTable
from slipctl.core.kinematics.skid_turning import TurningTracks
from slipctl.core.rover.couplings import differential as find_differential
from slipctl.core.rover.file_options import (
    RoverFileError,
    effective_track_option,
    packages_option,
    turning_tracks_option,
    wheel_kinds_option,
)
from slipctl.core.rover.limits import LimitsError, file_limits, with_defaults
from slipctl.core.rover.locate import default_rover_path
from slipctl.core.rover.masses import (
    DEFAULT_DENSITY,
    FRAME_INERTIA,
    FRAME_MASS,
    LinkMass,
    link_masses,
    massless_links,
)
from slipctl.core.rover.params import (
    SoilParams,
    WheelParams,
    soil_from_mapping,
    soil_preset,
    wheel_from_mapping,
    wheel_preset,
)
from slipctl.core.rover.roles import Roles, assign_roles
from slipctl.core.rover.urdf_model import MAX_MASS, UrdfModel, parse_urdf
from slipctl.core.rover.xacro_file import read_urdf
from slipctl.core.validation import ParameterError

__all__ = ["DEFAULT_DENSITY", "DEFAULT_SOIL", "DEFAULT_WHEEL", "FRAME_INERTIA",
           "FRAME_MASS", "LinkMass", "RoverFileError", "RoverModel", "default_rover",
           "is_rover_file", "link_masses", "load_rover_file", "rover_from_mapping",
           "rover_from_urdf_text"]

#: The wheel and soil presets a bare URDF is read with (:func:`rover_from_urdf_text`).
DEFAULT_WHEEL = "ElDoradoII"
DEFAULT_SOIL = "hit_lss1_ding2015"

_KEYS = {"name", "urdf", "wheel", "soil", "mass", "base_link", "wheel_joints",
         "steering_joints", "passive_joints", "held_joints", "differential", "limits",
         "wheel_kinds", "effective_track", "effective_track_by_curvature", "packages",
         "xacro_args"}


@dataclass(frozen=True, eq=False)
class RoverModel:
    """A rover read from a rover file (see the module docstring).

    Attributes
    ----------
    name : rover name.
    path : the rover file (None when built from a URDF alone).
    urdf_path : the URDF file (None when read from a URDF text).
    urdf : the parsed URDF.
    roles : wheels (order of every per-wheel array), steering, passive, held joints.
    wheel : the wheel, its radius ``r`` [m] the URDF's (mean over the wheels).
    soil : the soil.
    link_masses : per link below the base link, after the ``mass`` scaling.
    differential : two passive joints ``(a, b)`` whose mean is the body pitch, or None.
    limits : per joint, ``lower``/``upper`` [rad or m], ``velocity`` [rad/s or m/s],
        ``effort`` [N m or N] (the URDF's, with the file's ``limits`` over them, and the
        defaults of :mod:`slipctl.core.rover.limits` for wheels and steering).
    warnings : what was defaulted or repaired, for the user to see.
    differential_ratio : ``q_b = differential_ratio * q_a`` in joint coordinates [-]
        (-1: parallel axes; +1: through a frame turned by pi).
    packages : the rover file's ``packages:`` map, name -> folder (absolute).
    urdf_text : the URDF text read (a xacro expanded), None when not kept.
    effective_track_by_curvature : a skid-steer's effective track [m] by path curvature
        (:mod:`slipctl.core.kinematics.skid_turning`), None: ``effective_track`` or the
        geometric track.
    """

    name: str
    path: Path | None
    urdf_path: Path | None
    urdf: UrdfModel
    roles: Roles
    wheel: WheelParams
    soil: SoilParams
    link_masses: dict[str, LinkMass]
    differential: tuple[str, str] | None = None
    limits: dict[str, dict[str, float | None]] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    wheel_kinds: dict[str, tuple[str, float | None]] = field(default_factory=dict)
    effective_track: float | None = None
    differential_ratio: float = -1.0
    packages: dict[str, Path] = field(default_factory=dict)
    urdf_text: str | None = None
    effective_track_by_curvature: TurningTracks | None = None

    @property
    def massless_links(self) -> tuple[str, ...]:
        """Links without ``<inertial>``: massless (URDF spec)."""
        return massless_links(self.link_masses)

    @property
    def rigid(self) -> bool:
        """No passive joint between the body and the wheels: no suspension."""
        on_chains = {n for w in self.roles.wheels for n in w.chain}
        return not any(p in on_chains for p in self.roles.passive_joints)

    @property
    def fixed_on_chains(self) -> tuple[str, ...]:
        """Fixed joints between the body and the wheels (rockers declared fixed, brackets),
        in topological order."""
        on_chains = {n for w in self.roles.wheels for n in w.chain}
        return tuple(j.name for j in self.urdf.joints if j.name in on_chains and not j.movable)

    @property
    def base_link(self) -> str:
        """The body's link (base frame)."""
        return self.roles.base_link

    @property
    def wheel_joints(self) -> tuple[str, ...]:
        """Wheel joint names, wheel order."""
        return tuple(w.joint for w in self.roles.wheels)

    @property
    def steering_joints(self) -> tuple[str, ...]:
        """Steering joint names in wheel order (unsteered wheels skipped): the order of
        the steering command."""
        return self.roles.steering_joints

    @property
    def positions(self) -> np.ndarray:
        """Wheel centres in the base frame at zero joints, (w, 3) [m]."""
        return np.array([w.position for w in self.roles.wheels], dtype=float)

    @property
    def mass(self) -> float:
        """Total mass of the links below the base link (base included) [kg]."""
        return float(sum(m.mass for m in self.link_masses.values()))

    def joint_table(self) -> JointTable:
        """The joints on the chains from the base link to the wheels, as the general
        Eq. 14 reads them (topological order; see :class:`JointTable`)."""
        used = {n for w in self.roles.wheels for n in w.chain}
        joints = [j for j in self.urdf.joints if j.name in used]
        index = {j.name: i for i, j in enumerate(joints)}
        parent = np.array([index.get(getattr(self.urdf.parent_joint(j.parent), "name", ""), -1)
                           if j.parent != self.base_link else -1 for j in joints],
                          dtype=np.int64)
        kinds = {"fixed": FIXED, "revolute": REVOLUTE, "continuous": REVOLUTE,
                 "prismatic": PRISMATIC}
        wheels = self.roles.wheels
        return JointTable(
            names=tuple(j.name for j in joints), parent=parent,
            origin=np.array([j.origin() for j in joints]).reshape(len(joints), 4, 4),
            axis=np.array([j.axis for j in joints], dtype=float).reshape(len(joints), 3),
            kind=np.array([kinds[j.kind] for j in joints], dtype=np.int64),
            wheels=np.array([index[w.joint] for w in wheels], dtype=np.int64),
            steering=np.array([index[w.steering_joint] if w.steering_joint else -1
                               for w in wheels], dtype=np.int64),
            radius=np.array([w.radius for w in wheels], dtype=float))

    def to_dict(self) -> dict[str, Any]:
        """What ``slipctl rover check --json`` prints (SI units)."""
        return {
            "name": self.name, "file": str(self.path) if self.path else None,
            "urdf": str(self.urdf_path) if self.urdf_path else self.urdf.source,
            "base_link": self.base_link,
            "wheels": [{"joint": w.joint, "link": w.link, "radius": w.radius,
                        "position": list(w.position), "steering_joint": w.steering_joint,
                        "chain": list(w.chain), "limits": self.limits.get(w.joint, {})}
                       for w in self.roles.wheels],
            "steering_joints": list(self.steering_joints),
            "steering_limits": {s: self.limits.get(s, {}) for s in self.steering_joints},
            "passive_joints": list(self.roles.passive_joints),
            "held_joints": list(self.roles.held_joints),
            "differential": list(self.differential) if self.differential else None,
            "differential_ratio": self.differential_ratio if self.differential else None,
            "rigid": self.rigid, "fixed_on_chains": list(self.fixed_on_chains),
            "mass": self.mass,
            "links": {n: {"mass": m.mass, "defaulted": m.defaulted, "inertial": m.inertial}
                      for n, m in self.link_masses.items()},
            "massless_links": list(self.massless_links),
            "interfaces": {n: {"command": list(i.command), "state": list(i.state)}
                           for n, i in self.urdf.interfaces.items()},
            "wheel": {"preset": self.wheel.name, "r": self.wheel.r, "b": self.wheel.b,
                      "h": self.wheel.h, "n_lugs": self.wheel.n_lugs,
                      "lambda_s": self.wheel.lambda_s, "r_s": self.wheel.r_s},
            "soil": self.soil.name, "warnings": list(self.warnings)}


# ------------------------------------------------------------------------------- the file


def _str_list(where: str, key: str, v: Any) -> list[str]:
    if not isinstance(v, list) or not all(isinstance(x, str) and x for x in v):
        raise RoverFileError(f"{where}: '{key}' = {v!r} must be a list of joint names")
    return v


def _wheel_params(where: str, v: Any, r: float) -> WheelParams:
    try:
        if isinstance(v, str):
            p = wheel_preset(v)
            return WheelParams(r, p.b, p.h, p.n_lugs, p.lambda_s, p.name)
        if isinstance(v, Mapping):
            return wheel_from_mapping(str(v.get("name", "custom")), {**v, "r": r})
    except ParameterError as exc:
        raise RoverFileError(f"{where}: wheel: {exc}") from None
    raise RoverFileError(f"{where}: 'wheel' = {v!r} must be a preset of config/wheels.yaml "
                         "or a mapping {b, h, n_lugs, lambda_s}")


def _soil_params(where: str, v: Any) -> SoilParams:
    try:
        if isinstance(v, str):
            return soil_preset(v)
        if isinstance(v, Mapping):
            return soil_from_mapping(str(v.get("name", "custom")), v)
    except ParameterError as exc:
        raise RoverFileError(f"{where}: soil: {exc}") from None
    raise RoverFileError(f"{where}: 'soil' = {v!r} must be a preset of config/soils.yaml "
                         "or a mapping of its parameters")


def rover_from_mapping(data: Mapping[str, Any], base_dir: Path, where: str = "rover file",
                       path: Path | None = None) -> RoverModel:
    """A :class:`RoverModel` from the ``rover:`` mapping; paths relative to ``base_dir``."""
    if not isinstance(data, Mapping):
        raise RoverFileError(f"{where}: 'rover' must be a mapping, got {data!r}")
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise RoverFileError(f"{where}: unknown keys {', '.join(map(str, unknown))} (known: "
                             + ", ".join(sorted(_KEYS)) + ")")
    for key in ("urdf", "wheel", "soil"):
        if key not in data:
            raise RoverFileError(f"{where}: '{key}' is missing")
    if not isinstance(data["urdf"], str) or not data["urdf"]:
        raise RoverFileError(f"{where}: 'urdf' = {data['urdf']!r} must be a file name")
    urdf_path = (base_dir / data["urdf"]).resolve()
    packages = packages_option(where, data.get("packages"), base_dir)
    text = read_urdf(urdf_path, data.get("xacro_args"), packages, where)
    model = parse_urdf(text, source=f"URDF {urdf_path}")
    return replace(_build(model, data, where, path, urdf_path), packages=packages,
                   urdf_text=text)


def rover_from_urdf_text(text: str, options: Mapping[str, Any] | None = None,
                         source: str = "/robot_description") -> RoverModel:
    """A :class:`RoverModel` from a URDF text (a driver's ``/robot_description``) and the
    rover file's keys other than ``urdf`` (``options``; all optional here: ``wheel``
    defaults to :data:`DEFAULT_WHEEL`, ``soil`` to :data:`DEFAULT_SOIL`, with a warning)."""
    if options is not None and not isinstance(options, Mapping):
        raise RoverFileError(f"{source}: options = {options!r} must be a mapping of the "
                             "rover file's keys")
    opts = dict(options or {})
    if "urdf" in opts:
        raise RoverFileError(f"{source}: options must not name a 'urdf' (the text is given)")
    notes = []
    for key, default in (("wheel", DEFAULT_WHEEL), ("soil", DEFAULT_SOIL)):
        if key not in opts:
            opts[key] = default
            notes.append(f"no {key} given: preset {default} assumed")
    model = parse_urdf(text, source=source)
    rover = _build(model, opts, source, None, None, bare=True)
    return dataclasses.replace(rover, warnings=(*notes, *rover.warnings))


def _build(model: UrdfModel, data: Mapping[str, Any], where: str, path: Path | None,
           urdf_path: Path | None, bare: bool = False) -> RoverModel:
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise RoverFileError(f"{where}: unknown keys {', '.join(map(str, unknown))} (known: "
                             + ", ".join(sorted(_KEYS)) + ")")
    steering = data.get("steering_joints")
    if steering is not None and (not isinstance(steering, Mapping) or not all(
            isinstance(k, str) and (s is None or isinstance(s, str))
            for k, s in steering.items())):
        raise RoverFileError(f"{where}: 'steering_joints' = {steering!r} must map wheel "
                             "joints to steering joints (or null)")
    lists = {k: _str_list(where, k, data[k]) if data.get(k) is not None else None
             for k in ("wheel_joints", "passive_joints", "held_joints")}
    base = data.get("base_link")
    if base is not None and not isinstance(base, str):
        raise RoverFileError(f"{where}: 'base_link' = {base!r} must be a link name")
    roles = assign_roles(model, base, lists["wheel_joints"], steering,
                         lists["passive_joints"], lists["held_joints"])
    mass = data.get("mass")
    if mass is not None and (isinstance(mass, bool) or not isinstance(mass, int | float)
                             or not 0.0 < mass <= MAX_MASS):
        raise RoverFileError(f"{where}: 'mass' = {mass!r} must be in (0, {MAX_MASS:g}] kg")
    masses, warnings = link_masses(model, roles.base_link,
                                   None if mass is None else float(mass), bare)
    diff = data.get("differential")
    pair = None
    if diff is not None:
        pair = _str_list(where, "differential", diff)
        if len(pair) != 2 or not set(pair) <= set(roles.passive_joints):
            raise RoverFileError(f"{where}: 'differential' = {diff!r} must name two passive "
                                 "joints (passive: "
                                 + (", ".join(roles.passive_joints) or "none") + ")")
    couple, ratio, notes = find_differential(model, roles.base_link, roles.passive_joints,
                                             pair, where)
    warnings += notes
    try:
        limits, notes = with_defaults(file_limits(where, data.get("limits"), model),
                                      [w.joint for w in roles.wheels], roles.steering_joints)
    except LimitsError as exc:
        raise RoverFileError(str(exc)) from None
    warnings += notes
    on_chains = {n for w in roles.wheels for n in w.chain}
    held = [n for n in roles.held_joints if n in on_chains]
    if held:
        warnings.append(f"joints between the body and the wheels held at 0: {', '.join(held)}"
                        " (a suspension? name it in passive_joints)")
    r = float(np.mean([w.radius for w in roles.wheels]))
    name = data.get("name", model.name)
    out = RoverModel(str(name), path, urdf_path, model, roles,
                     _wheel_params(where, data["wheel"], r), _soil_params(where, data["soil"]),
                     masses, couple, limits, tuple(warnings),
                     wheel_kinds_option(where, data.get("wheel_kinds"), roles),
                     effective_track_option(where, data.get("effective_track")), ratio,
                     effective_track_by_curvature=turning_tracks_option(
                         where, data.get("effective_track_by_curvature"),
                         data.get("effective_track")))
    return out


def is_rover_file(doc: Any) -> bool:
    """True when a parsed YAML document is a rover file (``rover:`` with ``urdf:``)."""
    return (isinstance(doc, Mapping) and isinstance(doc.get("rover"), Mapping)
            and "urdf" in doc["rover"])


@functools.cache
def default_rover() -> RoverModel:
    """The default rover, El-Dorado II (:data:`slipctl.core.rover.locate.DEFAULT_ROVER`),
    read once (the model is frozen: every caller may share it)."""
    return load_rover_file(default_rover_path())


def load_rover_file(path: str | Path) -> RoverModel:
    """Read a rover file (see the module docstring).

    Raises RoverFileError or UrdfError (both DomainError) naming the file, the element
    and the reason.
    """
    p = Path(path)
    try:
        doc = yaml.safe_load(p.read_text())
    except OSError as exc:
        raise RoverFileError(f"rover file {p}: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        raise RoverFileError(f"rover file {p}: not valid YAML ({exc})") from None
    if not isinstance(doc, Mapping) or "rover" not in doc:
        raise RoverFileError(f"rover file {p}: expected a 'rover:' mapping (docs/rovers.md)"
                             " or, where a controller node reads it, a "
                             "'rover_description:' (docs/bags.md)")
    return rover_from_mapping(doc["rover"], p.resolve().parent, f"rover file {p}", p)
