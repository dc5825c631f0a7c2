"""The rover file: any rover from its URDF, plus what a URDF lacks (docs/rovers.md).

A YAML file, every path relative to it::

    rover:
      name: my_rover
      urdf: my_rover.urdf         # kinematic chain, wheel radii, axes, limits, inertials
      wheel: ElDoradoII           # preset of config/wheels.yaml (width, lugs), or a
                                  # mapping {b, h, n_lugs, lambda_s}; radius from the URDF
      soil: hit_lss1_ding2015     # preset of config/soils.yaml
      mass: 60.0                  # optional [kg]: scale the URDF's inertials to this total
      # optional, for what the URDF leaves ambiguous (defaults: slipctl.core.rover.roles)
      base_link: base_link
      wheel_joints: [fl_wheel, ...]          # wheel order of every per-wheel array
      steering_joints: {fl_wheel: fl_steer, ml_wheel: null}
      passive_joints: [rocker_l, rocker_r]   # free suspension
      held_joints: [mast_joint]              # held at 0
      differential: [rocker_l, rocker_r]     # body pitch = mean of the two (q_a = -q_b)
      limits: {fl_steer: {lower: -1.0, upper: 1.0}, fl_wheel: {velocity: 3.0, effort: 15}}
      wheel_kinds: {fl_wheel: {kind: mecanum, roller_angle: 0.785}}   # default standard
      effective_track: 0.62                  # [m], skid-steer turning (docs/bags.md)

:func:`load_rover_file` reads it (:func:`rover_from_urdf_text` a bare URDF text, such
as a driver's ``/robot_description``, with the same keys as options) into a
:class:`RoverModel`: the parsed URDF
(:func:`slipctl.core.rover.urdf_model.parse_urdf`), the joint roles
(:func:`slipctl.core.rover.roles.assign_roles`), the link masses, the wheel (radius
from the URDF) and the soil.  :meth:`RoverModel.joint_table` is the general Eq. 14's
input (:class:`slipctl.core.kinematics.chain.JointTable`); :meth:`RoverModel.description`
is what the bag tools read.

Links without ``<inertial>`` get a warning and a default: a solid of
:data:`DEFAULT_DENSITY` filling their collision (else visual) boxes, cylinders and
spheres, with the inertia of a sphere of that volume; a link with no such geometry
(a frame, or a mesh) gets :data:`FRAME_MASS` and :data:`FRAME_INERTIA`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from slipctl.core.errors import DomainError
from slipctl.core.kinematics.chain import FIXED, PRISMATIC, REVOLUTE, JointTable
from slipctl.core.offline.description import RoverDescription
from slipctl.core.offline.urdf_wheels import described_wheels
from slipctl.core.rover.params import (
    ParameterError,
    SoilParams,
    WheelParams,
    soil_from_mapping,
    soil_preset,
    wheel_from_mapping,
    wheel_preset,
)
from slipctl.core.rover.roles import Roles, assign_roles
from slipctl.core.rover.urdf_model import MAX_MASS, UrdfError, UrdfModel, parse_urdf

#: The wheel and soil presets a bare URDF is read with (:func:`rover_from_urdf_text`).
DEFAULT_WHEEL = "ElDoradoII"
DEFAULT_SOIL = "hit_lss1_ding2015"
#: Density of the default solid of a link without ``<inertial>`` [kg/m^3] (water).
DEFAULT_DENSITY = 1000.0
#: Mass of a link without ``<inertial>`` and without primitive geometry [kg].
FRAME_MASS = 0.01
#: Its inertia (a 5 cm solid sphere of FRAME_MASS) [kg m^2].
FRAME_INERTIA = 0.4 * FRAME_MASS * 0.05 ** 2

_KEYS = {"name", "urdf", "wheel", "soil", "mass", "base_link", "wheel_joints",
         "steering_joints", "passive_joints", "held_joints", "differential", "limits",
         "wheel_kinds", "effective_track"}
_LIMIT_KEYS = ("lower", "upper", "velocity", "effort")


class RoverFileError(DomainError):
    """A rover file is malformed; the message names the file, the key and the value."""


@dataclass(frozen=True)
class LinkMass:
    """A link's mass [kg], centre of mass in the link frame [m], inertia about it in the
    link frame [kg m^2] (3 x 3 nested tuples), and whether it is a default."""

    mass: float
    com: tuple[float, float, float]
    inertia: tuple[tuple[float, ...], ...]
    defaulted: bool = False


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
    differential : two passive joints whose mean is the body pitch, or None.
    limits : per joint, ``lower``/``upper`` [rad or m], ``velocity`` [rad/s or m/s],
        ``effort`` [N m or N] (the URDF's, with the file's ``limits`` over them).
    warnings : what was defaulted, for the user to see.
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

    def description(self) -> RoverDescription:
        """The bag tools' description of this rover (r_s of the wheel preset)."""
        return RoverDescription(
            self.name, described_wheels(self.urdf, self.base_link, self.roles.wheels,
                                        self.wheel_kinds),
            self.wheel.r, self.wheel.r_s, self.base_link,
            f"rover file {self.path}" if self.path else self.urdf.source,
            self.effective_track)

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
            "mass": self.mass,
            "links": {n: {"mass": m.mass, "defaulted": m.defaulted}
                      for n, m in self.link_masses.items()},
            "wheel": {"preset": self.wheel.name, "r": self.wheel.r, "b": self.wheel.b,
                      "h": self.wheel.h, "n_lugs": self.wheel.n_lugs,
                      "lambda_s": self.wheel.lambda_s, "r_s": self.wheel.r_s},
            "soil": self.soil.name, "warnings": list(self.warnings)}


# ------------------------------------------------------------------------------- masses


def _default_mass(model: UrdfModel, name: str) -> LinkMass:
    vol = model.links[name].volume
    if vol is not None and vol > 0:
        m = DEFAULT_DENSITY * vol
        r = (3.0 * vol / (4.0 * math.pi)) ** (1.0 / 3.0)
        i = 0.4 * m * r * r
    else:
        m, i = FRAME_MASS, FRAME_INERTIA
    return LinkMass(m, (0.0, 0.0, 0.0), ((i, 0.0, 0.0), (0.0, i, 0.0), (0.0, 0.0, i)), True)


def link_masses(model: UrdfModel, base: str, total: float | None = None
                ) -> tuple[dict[str, LinkMass], list[str]]:
    """Masses of the base link and the links below it, scaled to ``total`` [kg] when
    given; and the warnings for the defaulted ones."""
    names = [base] + [j.child for j in model.joints if model.chain(base, j.child)]
    out: dict[str, LinkMass] = {}
    framed: list[str] = []
    solid: list[str] = []
    for n in names:
        inert = model.links[n].inertial
        if inert is None:
            out[n] = _default_mass(model, n)
            (solid if model.links[n].volume else framed).append(n)
        else:
            out[n] = LinkMass(inert.mass, inert.com, inert.inertia)
    warnings = []
    if solid:
        warnings.append(f"links without <inertial>: {', '.join(solid)}: a solid of "
                        f"{DEFAULT_DENSITY:g} kg/m^3 filling their shapes")
    if framed:
        warnings.append(f"links without <inertial> nor primitive shapes: {', '.join(framed)}"
                        f": {FRAME_MASS:g} kg each")
    s = sum(m.mass for m in out.values())
    if total is not None:
        if s <= 0:
            raise UrdfError(f"{model.source}: mass {total:g} kg given but the links weigh 0")
        k = total / s
        out = {n: LinkMass(m.mass * k, m.com, tuple(tuple(v * k for v in row)
                                                    for row in m.inertia), m.defaulted)
               for n, m in out.items()}
    elif s <= 0:
        raise UrdfError(f"{model.source}: the links below {base!r} weigh 0 kg; give the "
                        "rover's mass (mass:)")
    return out, warnings


# ------------------------------------------------------------------------------- the file


def _str_list(where: str, key: str, v: Any) -> list[str]:
    if not isinstance(v, list) or not all(isinstance(x, str) and x for x in v):
        raise RoverFileError(f"{where}: '{key}' = {v!r} must be a list of joint names")
    return v


def _limits(where: str, v: Any, model: UrdfModel) -> dict[str, dict[str, float | None]]:
    out = {j.name: {"lower": j.lower, "upper": j.upper, "velocity": j.velocity,
                    "effort": j.effort} for j in model.joints if j.movable}
    if v is None:
        return out
    if not isinstance(v, Mapping):
        raise RoverFileError(f"{where}: 'limits' = {v!r} must map joint names to "
                             "{lower, upper, velocity, effort}")
    for joint, lim in v.items():
        if joint not in out:
            raise RoverFileError(f"{where}: limits: {joint!r} is not a movable joint of the "
                                 "URDF")
        if not isinstance(lim, Mapping) or set(lim) - set(_LIMIT_KEYS):
            raise RoverFileError(f"{where}: limits.{joint} = {lim!r}: keys are "
                                 + ", ".join(_LIMIT_KEYS))
        for k, x in lim.items():
            if (isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x)
                    or (k in ("velocity", "effort") and x < 0)):
                raise RoverFileError(f"{where}: limits.{joint}.{k} = {x!r} must be a finite"
                                     + (" non-negative" if k in ("velocity", "effort") else "")
                                     + " number")
            out[joint][k] = float(x)
        lo, hi = out[joint]["lower"], out[joint]["upper"]
        if lo is not None and hi is not None and lo > hi:
            raise RoverFileError(f"{where}: limits.{joint}: lower {lo:g} > upper {hi:g}")
    return out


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
    if urdf_path.suffix == ".xacro":
        raise RoverFileError(f"{where}: urdf {urdf_path} is a xacro file: expand it first "
                             "(xacro FILE > FILE.urdf)")
    try:
        text = urdf_path.read_text()
    except OSError as exc:
        raise RoverFileError(f"{where}: urdf {urdf_path}: {exc.strerror or exc}") from None
    model = parse_urdf(text, source=f"URDF {urdf_path}")
    return _build(model, data, where, path, urdf_path)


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
    rover = _build(model, opts, source, None, None)
    return RoverModel(rover.name, None, None, model, rover.roles, rover.wheel, rover.soil,
                      rover.link_masses, rover.differential, rover.limits,
                      (*notes, *rover.warnings))


def _build(model: UrdfModel, data: Mapping[str, Any], where: str, path: Path | None,
           urdf_path: Path | None) -> RoverModel:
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
                                   None if mass is None else float(mass))
    diff = data.get("differential")
    if diff is not None:
        pair = _str_list(where, "differential", diff)
        if len(pair) != 2 or not set(pair) <= set(roles.passive_joints):
            raise RoverFileError(f"{where}: 'differential' = {diff!r} must name two passive "
                                 "joints (passive: "
                                 + (", ".join(roles.passive_joints) or "none") + ")")
    on_chains = {n for w in roles.wheels for n in w.chain}
    held = [n for n in roles.held_joints if n in on_chains]
    if held:
        warnings.append(f"joints between the body and the wheels held at 0: {', '.join(held)}"
                        " (a suspension? name it in passive_joints)")
    r = float(np.mean([w.radius for w in roles.wheels]))
    name = data.get("name", model.name)
    out = RoverModel(str(name), path, urdf_path, model, roles,
                     _wheel_params(where, data["wheel"], r), _soil_params(where, data["soil"]),
                     masses, (pair[0], pair[1]) if diff is not None else None,
                     _limits(where, data.get("limits"), model), tuple(warnings),
                     _wheel_kinds(where, data.get("wheel_kinds"), roles),
                     _effective_track(where, data.get("effective_track")))
    try:
        out.description()               # the kinds checked as the bag tools read them
    except DomainError as exc:
        raise RoverFileError(f"{where}: {exc}") from None
    return out


def _wheel_kinds(where: str, v: Any, roles: Roles) -> dict[str, tuple[str, float | None]]:
    """``wheel_kinds: {wheel_joint: {kind: mecanum, roller_angle: 0.785}}`` (docs/bags.md:
    standard, mecanum or omni, roller angle [rad])."""
    if v is None:
        return {}
    wheels = {w.joint for w in roles.wheels}
    if not isinstance(v, Mapping):
        raise RoverFileError(f"{where}: 'wheel_kinds' = {v!r} must map wheel joints to "
                             "{kind, roller_angle}")
    out: dict[str, tuple[str, float | None]] = {}
    for joint, spec in v.items():
        if joint not in wheels:
            raise RoverFileError(f"{where}: wheel_kinds.{joint}: not a wheel joint (wheels: "
                                 + ", ".join(sorted(wheels)) + ")")
        if not isinstance(spec, Mapping) or set(spec) - {"kind", "roller_angle"}:
            raise RoverFileError(f"{where}: wheel_kinds.{joint} = {spec!r}: keys are kind, "
                                 "roller_angle")
        kind = spec.get("kind", "standard")
        gamma = spec.get("roller_angle", math.pi / 2 if kind == "omni" else None)
        if gamma is not None and (isinstance(gamma, bool)
                                  or not isinstance(gamma, int | float)):
            raise RoverFileError(f"{where}: wheel_kinds.{joint}.roller_angle = {gamma!r} "
                                 "must be a number [rad]")
        out[str(joint)] = (str(kind), None if gamma is None else float(gamma))
    return out


def _effective_track(where: str, v: Any) -> float | None:
    if v is not None and (isinstance(v, bool) or not isinstance(v, int | float)
                          or not 0.0 < v < 100.0):
        raise RoverFileError(f"{where}: 'effective_track' = {v!r} must be in (0, 100) m")
    return None if v is None else float(v)


def is_rover_file(doc: Any) -> bool:
    """True when a parsed YAML document is a rover file (``rover:`` with ``urdf:``)."""
    return (isinstance(doc, Mapping) and isinstance(doc.get("rover"), Mapping)
            and "urdf" in doc["rover"])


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
        raise RoverFileError(f"rover file {p}: expected a 'rover:' mapping (docs/rovers.md)")
    return rover_from_mapping(doc["rover"], p.resolve().parent, f"rover file {p}", p)
