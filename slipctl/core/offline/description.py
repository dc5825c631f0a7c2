"""A rover's description: its wheels as the bag tools and the nodes need them.

:class:`RoverDescription` names the wheel joints (the names in
``sensor_msgs/JointState``), gives the wheel radius and the shearing radius
[m] (Eq. 3 uses ``r_s * omega``; ``r_s = r + lambda_s * h`` for a lugged wheel,
``r`` for a smooth one), each wheel centre in the base frame at zero joint
angles [m] (REP 103: x forward, y left, z up), and the steering joint of each
wheel where it has one.  It is frozen and validated on construction.

Sources, one builder each:

* the rover model (:class:`slipctl.core.rover.rover_file.RoverModel`, a rover file of
  docs/rovers.md or a URDF text): :func:`slipctl.core.offline.urdf_wheels.rover_description`,
  the bag tools' view of the one rover model; El-Dorado II's, the default rover's,
  is :func:`slipctl.core.offline.urdf_wheels.default_description` (built once);
* the bag tools' description YAML, the way to describe a rover that has no URDF
  (only its wheels: what the slip and work metrics need), a file the user writes
  (:func:`description_from_mapping`,
  :func:`slipctl.core.offline.description_file.load_description_file`), documented in
  docs/bags.md::

      rover_description:
        name: my_rover
        base_frame: base_link        # optional
        wheel_radius: 0.11           # [m]
        shearing_radius: 0.115       # [m], optional (default: wheel_radius)
        wheels:
          - joint: front_left_wheel_joint
            position: [0.25, 0.20, -0.05]    # [m], wheel centre in base_frame
            steering_joint: front_left_steering_joint   # optional
            kind: mecanum                    # optional: standard (default), mecanum, omni
            roller_angle: 0.7854             # [rad], mecanum / omni (see below)
          - ...
        effective_track: 0.62        # [m], optional: skid-steer turning (see below)

* a bare URDF text (a file, or ``/robot_description`` in a bag) with the rover
  file's role defaults: :func:`slipctl.core.offline.urdf_wheels.description_from_urdf`.

Wheel kinds.  A standard wheel drives along its heading; its slip is measured on
the heading.  A mecanum or omni wheel has free rollers on its rim, their axes at
``roller_angle`` gamma [rad] to the wheel's axle: the axis of the roller in
contact points along ``(sin gamma, cos gamma)`` in the wheel's (heading, left)
plane, so gamma = +pi/4 points front-left and -pi/4 front-right (the X and O
layouts mix both; omni: pi/2, the default).  The rollers roll
freely across their axes, so the hub's ``r_s * omega`` is matched by the travel
along the roller axis: the driven speed is ``v_h + v_l / tan(gamma)`` (``v_h``,
``v_l`` the wheel centre's velocity along and across its heading), and the slip
(Eq. 3) is measured on that: :meth:`RoverDescription.drive_cotangents`.

Skid-steer turning.  A skid-steered rover turns slower than its wheel speed
difference over its track says, the wheels scrubbing sideways; ``effective_track``
[m] is the track that does fit (often 1.2 to 2 times the geometric one).  Given,
the yaw rate acts on each wheel's travel as if its lateral offset were
``y_i * effective_track / track`` (:attr:`RoverDescription.travel_positions`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from slipctl.core.errors import DomainError
from slipctl.core.kinematics.skid_turning import TurningTracks, curvature_of
from slipctl.core.rover.wheel_kinds import wheel_kind_problem

FloatArray = NDArray[np.float64]


class DescriptionError(DomainError):
    """A rover description is malformed or inconsistent; the message names the field."""


@dataclass(frozen=True)
class WheelDescription:
    """One wheel: its joint, its centre in the base frame [m], its steering joint, its
    kind (standard, mecanum, omni) and the roller angle [rad] of the last two, and
    ``spin``: +1 when a positive joint speed rolls it forward (its axle along +y in the
    base frame at zero joints, the usual), -1 when its axle is along -y (a mirrored
    wheel: its encoder reads negative while the rover drives forward)."""

    joint: str
    position: tuple[float, float, float]
    steering_joint: str | None = None
    kind: str = "standard"
    roller_angle: float | None = None
    spin: int = 1

    def __post_init__(self) -> None:
        if self.spin not in (1, -1) or isinstance(self.spin, bool):
            raise DescriptionError(f"wheel {self.joint}: spin {self.spin!r} must be 1 or -1")
        problem = wheel_kind_problem(self.joint, self.kind, self.roller_angle)
        if problem:
            raise DescriptionError(problem)
        if not isinstance(self.joint, str) or not self.joint:
            raise DescriptionError(f"wheel joint name {self.joint!r} must be a non-empty "
                                   "string")
        if len(self.position) != 3 or not all(
                isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
                for v in self.position):
            raise DescriptionError(f"wheel {self.joint}: position {self.position!r} must be "
                                   "three finite numbers [m]")
        if self.steering_joint is not None and (
                not isinstance(self.steering_joint, str) or not self.steering_joint):
            raise DescriptionError(f"wheel {self.joint}: steering joint "
                                   f"{self.steering_joint!r} must be a non-empty string")


@dataclass(frozen=True)
class RoverDescription:
    """The wheels of a rover (see the module docstring).

    Attributes
    ----------
    name : rover name, for reports.
    wheels : the wheels, in the order every per-wheel array uses.
    wheel_radius : rim radius r [m].
    shearing_radius : shearing radius r_s [m] (Eq. 3).
    base_frame : the frame of the positions (the child frame of the odometry).
    source : where the description came from (rover file, file, bag topic).
    effective_track : skid-steer effective track [m] (None: the geometric one).
    turning : skid-steer effective track by path curvature (a rover file's
        ``effective_track_by_curvature``; None: ``effective_track``).
    """

    name: str
    wheels: tuple[WheelDescription, ...]
    wheel_radius: float
    shearing_radius: float
    base_frame: str = "base_link"
    source: str = ""
    effective_track: float | None = None
    turning: TurningTracks | None = None

    def __post_init__(self) -> None:
        if not self.wheels:
            raise DescriptionError(f"rover {self.name!r}: no wheels")
        e = self.effective_track
        if e is not None and (isinstance(e, bool) or not isinstance(e, int | float)
                              or not math.isfinite(e) or not 0.0 < e < 50.0):
            raise DescriptionError(f"rover {self.name!r}: effective_track = {e!r} must be "
                                   "in (0, 50) m")
        if e is not None and self.track <= 0.0:
            raise DescriptionError(f"rover {self.name!r}: effective_track given but the "
                                   "wheels have no lateral offset (track 0 m)")
        for name, value in (("wheel_radius", self.wheel_radius),
                            ("shearing_radius", self.shearing_radius)):
            if (isinstance(value, bool) or not isinstance(value, int | float)
                    or not math.isfinite(value) or not 0.0 < value < 10.0):
                raise DescriptionError(f"rover {self.name!r}: {name} = {value!r} must be in "
                                       "(0, 10) m")
        joints = [w.joint for w in self.wheels]
        steering = [w.steering_joint for w in self.wheels if w.steering_joint is not None]
        for label, names in (("wheel", joints), ("steering", steering)):
            dup = sorted({n for n in names if names.count(n) > 1})
            if dup:
                raise DescriptionError(f"rover {self.name!r}: duplicate {label} joint names "
                                       + ", ".join(dup))
        both = sorted(set(joints) & set(steering))
        if both:
            raise DescriptionError(f"rover {self.name!r}: joints both wheel and steering: "
                                   + ", ".join(both))
        pos = self.positions
        for i in range(len(pos)):
            for j in range(i):
                if float(np.linalg.norm(pos[i] - pos[j])) < 1e-3:
                    raise DescriptionError(
                        f"rover {self.name!r}: wheels {joints[j]} and {joints[i]} are at the "
                        f"same position {tuple(float(v) for v in pos[i])} m")

    @property
    def wheel_joints(self) -> tuple[str, ...]:
        """Wheel joint names, in wheel order."""
        return tuple(w.joint for w in self.wheels)

    @property
    def steering_joints(self) -> tuple[str | None, ...]:
        """Steering joint of each wheel (None: not steered), in wheel order."""
        return tuple(w.steering_joint for w in self.wheels)

    @property
    def positions(self) -> FloatArray:
        """Wheel centres in the base frame, (k, 3) [m]."""
        return np.array([w.position for w in self.wheels], dtype=float)

    @property
    def half_track(self) -> float:
        """Largest lateral wheel offset ``max |y_i|`` [m]."""
        return float(np.max(np.abs(self.positions[:, 1])))

    @property
    def track(self) -> float:
        """Geometric track: twice the mean lateral wheel offset ``2 mean |y_i|`` [m]."""
        return float(2.0 * np.mean(np.abs(self.positions[:, 1])))

    @property
    def travel_positions(self) -> FloatArray:
        """Wheel centres (k, 3) [m] for the travel velocity: the lateral offsets scaled
        by ``effective_track / track`` when an effective track is given."""
        pos = self.positions
        if self.effective_track is not None:
            pos[:, 1] *= self.effective_track / self.track
        return pos

    def travel_gain(self, v: FloatArray, yaw_rate: FloatArray) -> FloatArray | None:
        """Per sample, the factor on :attr:`travel_positions`' lateral offsets of the
        effective track by curvature at the body's measured ``v`` (n,) [m/s] and
        ``yaw_rate`` (n,) [rad/s]: ``B_eff(|yaw_rate / v|) / B`` (None: no table)."""
        if self.turning is None:
            return None
        kappa = curvature_of(np.asarray(v, float), np.asarray(yaw_rate, float))
        return np.asarray(self.turning.track_at(kappa), float) / self.track

    @property
    def spin_signs(self) -> FloatArray:
        """Each wheel's ``spin`` (k,): joint speed times it rolls the wheel forward."""
        return np.array([float(w.spin) for w in self.wheels])

    def drive_cotangents(self) -> FloatArray:
        """(k,) ``1 / tan(roller_angle)`` per wheel, 0 for standard wheels [-]: the
        driven speed is ``v_h + cot * v_l`` (see the module docstring)."""
        return np.array([0.0 if w.roller_angle is None else 1.0 / math.tan(w.roller_angle)
                         for w in self.wheels], dtype=float)

    def to_dict(self) -> dict[str, Any]:
        """The mapping :func:`description_from_mapping` reads (plus ``source``)."""
        return {"name": self.name, "base_frame": self.base_frame,
                "wheel_radius": self.wheel_radius, "shearing_radius": self.shearing_radius,
                "wheels": [{"joint": w.joint, "position": list(w.position),
                            **({"steering_joint": w.steering_joint} if w.steering_joint
                               else {}),
                            **({"kind": w.kind} if w.kind != "standard" else {}),
                            **({"roller_angle": w.roller_angle}
                               if w.roller_angle is not None else {})}
                           for w in self.wheels],
                **({"effective_track": self.effective_track}
                   if self.effective_track is not None else {}),
                "source": self.source}

    def with_radii(self, wheel_radius: float | None = None,
                   shearing_radius: float | None = None) -> RoverDescription:
        """A copy with the radii [m] replaced where given (r_s follows r unless given)."""
        r = self.wheel_radius if wheel_radius is None else wheel_radius
        if shearing_radius is not None:
            rs = shearing_radius
        elif wheel_radius is not None:
            rs = wheel_radius
        else:
            rs = self.shearing_radius
        return RoverDescription(self.name, self.wheels, r, rs, self.base_frame, self.source,
                                self.effective_track, self.turning)


def _number(data: Mapping[str, Any], key: str, where: str) -> float:
    v = data.get(key)
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise DescriptionError(f"{where}: '{key}' = {v!r} must be a number [m]")
    return float(v)


def description_from_mapping(data: Mapping[str, Any], source: str = "") -> RoverDescription:
    """A description from the documented YAML mapping (see the module docstring).

    Raises DescriptionError naming the missing or bad field.
    """
    where = source or "rover_description"
    if not isinstance(data, Mapping):
        raise DescriptionError(f"{where}: expected a mapping, got {type(data).__name__}")
    unknown = sorted(set(data) - {"name", "base_frame", "wheel_radius", "shearing_radius",
                                  "wheels", "source", "effective_track"})
    if unknown:
        raise DescriptionError(f"{where}: unknown keys " + ", ".join(unknown))
    r = _number(data, "wheel_radius", where)
    rs = _number(data, "shearing_radius", where) if "shearing_radius" in data else r
    wheels_in = data.get("wheels")
    if not isinstance(wheels_in, Sequence) or isinstance(wheels_in, str) or not wheels_in:
        raise DescriptionError(f"{where}: 'wheels' must be a non-empty list of "
                               "{joint, position[, steering_joint]}")
    wheels = []
    for i, w in enumerate(wheels_in):
        if not isinstance(w, Mapping) or "joint" not in w or "position" not in w:
            raise DescriptionError(f"{where}: wheels[{i}] = {w!r} needs 'joint' and "
                                   "'position'")
        extra = sorted(set(w) - {"joint", "position", "steering_joint", "kind",
                                 "roller_angle"})
        if extra:
            raise DescriptionError(f"{where}: wheels[{i}]: unknown keys " + ", ".join(extra))
        pos = w["position"]
        if not isinstance(pos, Sequence) or isinstance(pos, str) or len(pos) != 3:
            raise DescriptionError(f"{where}: wheels[{i}].position = {pos!r} must be [x, y, z]"
                                   " [m]")
        kind = w.get("kind", "standard")
        gamma = w.get("roller_angle", math.pi / 2 if kind == "omni" else None)
        wheels.append(WheelDescription(str(w["joint"]), tuple(pos),
                                       w.get("steering_joint"), kind, gamma))
    return RoverDescription(str(data.get("name", "rover")), tuple(wheels), r, rs,
                            str(data.get("base_frame", "base_link")),
                            source or str(data.get("source") or where),
                            data.get("effective_track"))
