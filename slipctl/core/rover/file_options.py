"""The rover file's optional keys that need no URDF walk (pure; docs/rovers.md).

:class:`RoverFileError` (a malformed rover file) and the readers of ``wheel_kinds``,
``effective_track``, ``effective_track_by_curvature`` and ``packages``;
:mod:`slipctl.core.rover.rover_file` reads the rest.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from slipctl.core.errors import DomainError
from slipctl.core.kinematics.skid_turning import TurningTableError, TurningTracks
from slipctl.core.rover.roles import Roles
from slipctl.core.rover.wheel_kinds import wheel_kind_problem


class RoverFileError(DomainError):
    """A rover file is malformed; the message names the file, the key and the value."""


def wheel_kinds_option(where: str, v: Any, roles: Roles) -> dict[str, tuple[str, float | None]]:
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
        problem = wheel_kind_problem(str(joint), kind, gamma)
        if problem:
            raise RoverFileError(f"{where}: {problem}")
        out[str(joint)] = (str(kind), None if gamma is None else float(gamma))
    return out


def effective_track_option(where: str, v: Any) -> float | None:
    if v is not None and (isinstance(v, bool) or not isinstance(v, int | float)
                          or not 0.0 < v < 100.0):
        raise RoverFileError(f"{where}: 'effective_track' = {v!r} must be in (0, 100) m")
    return None if v is None else float(v)


def turning_tracks_option(where: str, v: Any, effective_track: float | None
                          ) -> TurningTracks | None:
    """``effective_track_by_curvature: {0.25: 1.43, 0.5: 1.6, in_place: 1.8}``: a
    skid-steer's effective track [m] by path curvature [1/m]
    (:class:`~slipctl.core.kinematics.skid_turning.TurningTracks`); not with
    ``effective_track``."""
    if v is None:
        return None
    if effective_track is not None:
        raise RoverFileError(f"{where}: give one of 'effective_track' and "
                             "'effective_track_by_curvature', not both")
    try:
        return TurningTracks.from_mapping(v)
    except TurningTableError as exc:
        raise RoverFileError(f"{where}: 'effective_track_by_curvature': {exc}") from None


def packages_option(where: str, v: Any, base_dir: Path) -> dict[str, Path]:
    """``packages: {name: folder}``: where the URDF's ``package://NAME`` and xacro's
    ``$(find NAME)`` are (folders relative to ``base_dir``, the rover file's folder;
    each must exist).  None gives ``{}``."""
    if v is None:
        return {}
    if not isinstance(v, Mapping) or not all(
            isinstance(k, str) and k and isinstance(p, str) and p for k, p in v.items()):
        raise RoverFileError(f"{where}: 'packages' = {v!r} must map package names to "
                             "folders (relative to the rover file)")
    out = {}
    for name, folder in v.items():
        p = (base_dir / folder).resolve()
        if not p.is_dir():
            raise RoverFileError(f"{where}: packages.{name} = {folder!r}: no folder {p}")
        out[name] = p
    return out
