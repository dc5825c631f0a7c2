"""A :class:`~slipctl.core.offline.description.RoverDescription` from a URDF text.

The URDF is read by the one URDF walker, :func:`slipctl.core.rover.urdf_model.parse_urdf`,
and its joints get the roles of :func:`slipctl.core.rover.roles.assign_roles` (the rover
file's defaults, docs/rovers.md):

* wheels: the joints named by the caller, else every ``continuous`` joint whose
  child link has a ``cylinder`` (collision first, then visual);
* wheel centre: the joint frame's origin expressed in the base frame (the
  ``base_frame`` link if the URDF has it, else the root link), every joint at zero [m];
* wheel radius: the cylinder radius (all wheels must agree within 1 %);
* steering joint: the nearest ``revolute``/``continuous`` joint between the base and
  the wheel, not passive (effort 0), whose axis is within 30 deg of the base z axis.

The shearing radius is not in a URDF: it is the wheel radius unless given.

:func:`rover_description` is the description of a rover model (a rover file's: the
shearing radius of its wheel preset), :func:`default_description` El-Dorado II's.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence

import numpy as np

from slipctl.core.offline.description import DescriptionError, RoverDescription, WheelDescription
from slipctl.core.rover.roles import WheelRole, assign_roles, spin_sign
from slipctl.core.rover.rover_file import RoverModel, default_rover
from slipctl.core.rover.urdf_model import UrdfError, UrdfModel, parse_urdf


def described_wheels(model: UrdfModel, base: str, wheels: Sequence[WheelRole],
                     kinds: Mapping[str, tuple[str, float | None]] | None = None
                     ) -> tuple[WheelDescription, ...]:
    """The bag tools' wheels of the ``wheels`` roles: joint, centre, steering joint, kind
    and roller angle (``kinds``: joint -> (kind, roller angle); default standard), spin
    sign (:func:`slipctl.core.rover.roles.spin_sign`)."""
    return tuple(WheelDescription(w.joint, w.position, w.steering_joint,
                                  *(kinds or {}).get(w.joint, ("standard", None)),
                                  spin=spin_sign(model, base, w.joint)) for w in wheels)


def description_from_urdf(text: str, wheel_joints: Sequence[str] | None = None,
                          base_frame: str = "base_link", shearing_radius: float | None = None,
                          source: str = "URDF") -> RoverDescription:
    """The wheels of a URDF (see the module docstring); raises DescriptionError."""
    try:
        model = parse_urdf(text, source=source)
        if wheel_joints is not None:
            missing = [n for n in wheel_joints if n not in model.joint_names]
            if missing:
                raise DescriptionError(f"{source}: no joints " + ", ".join(missing)
                                       + " (joints: " + ", ".join(sorted(model.joint_names))
                                       + ")")
        base = base_frame if base_frame in model.links else None
        roles = assign_roles(model, base, wheel_joints)
    except UrdfError as exc:
        raise DescriptionError(str(exc)) from None
    r0 = float(np.mean([w.radius for w in roles.wheels]))
    wheels = described_wheels(model, roles.base_link, roles.wheels)
    return RoverDescription(model.name, wheels, r0,
                            shearing_radius if shearing_radius is not None else r0,
                            roles.base_link, source)


def rover_description(model: RoverModel) -> RoverDescription:
    """The bag tools' description of a rover file's rover (r_s of the wheel preset)."""
    return RoverDescription(
        model.name, described_wheels(model.urdf, model.base_link, model.roles.wheels,
                                     model.wheel_kinds),
        model.wheel.r, model.wheel.r_s, model.base_link,
        f"rover file {model.path}" if model.path else model.urdf.source,
        model.effective_track,
        None if model.steering_joints else model.effective_track_by_curvature)


@functools.cache
def default_description() -> RoverDescription:
    """The bag tools' description of the default rover, El-Dorado II
    (:func:`~slipctl.core.rover.rover_file.default_rover`), built once (frozen)."""
    return rover_description(default_rover())
