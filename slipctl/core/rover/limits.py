"""A rover file's joint limits: the URDF's ``<limit>``, the file's ``limits:`` over them,
and a documented default where a wheel or steering joint has none.

A valid URDF may leave them out: a ``continuous`` joint needs no ``<limit>``, and
``velocity``/``effort`` may be absent.  The rover model fills what the simulator and the
controller need, with one warning per kind of default (every consumer, the simulator,
the controller nodes and ``rover check``, then sees the same values):

* a wheel without a positive velocity limit: :data:`DEFAULT_WHEEL_VELOCITY`, the
  controller's ``omega_max`` default (config/controller.yaml, El-Dorado II's URDF);
* a wheel without a positive effort limit: :data:`DEFAULT_WHEEL_EFFORT`, El-Dorado II's
  wheel torque ``t_max`` (the effort limit of config/rovers/eldorado2.urdf);
* a steering joint without a travel (no ``lower`` or ``upper``, or both 0, as a
  ``<limit>`` without them reads in the URDF spec): +-:data:`DEFAULT_STEERING_ANGLE`,
  the controller's ``steering_limit`` default.

The file's ``limits:`` are applied before the defaults, so they always win.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from slipctl.core.errors import DomainError
from slipctl.core.rover.urdf_model import UrdfModel

#: Wheel speed limit of a wheel joint without one [rad/s] (the controller's omega_max).
DEFAULT_WHEEL_VELOCITY = 3.0
#: Wheel torque limit of a wheel joint without one [N m] (El-Dorado II's t_max).
DEFAULT_WHEEL_EFFORT = 15.0
#: Steering travel of a steering joint without one, +- [rad] (the controller's
#: steering_limit).
DEFAULT_STEERING_ANGLE = 1.2
#: Wheel acceleration limit of the command mux [rad/s^2] (``alpha_max``; a URDF has no
#: acceleration limits).  El-Dorado II's. assumption
DEFAULT_WHEEL_ACCELERATION = 10.0
#: Deceleration of a commanded standstill [rad/s^2] (the mux's ``stop_deceleration``;
#: docs/safety.md), chosen by the start-step benchmark (docs/controller-core.md): at
#: 0.2 m/s El-Dorado II's body swung back by 14.3 % of v_d after zeros at once; wound
#: down, 5.9 % (flat) and 5.8 % (bumped) at 10 (alpha_max), 1.2 % flat at 7, 0.5 % and
#: 1.3 % at 5, 0.6 % and 1.9 % at 3.  5: the figures' best with a margin to the 5 %, and
#: a short stop (0.43 s from 0.2 m/s, 0.46 m/s^2 of El-Dorado II's body).
DEFAULT_STOP_DECELERATION = 5.0
LIMIT_KEYS = ("lower", "upper", "velocity", "effort")
Limits = dict[str, dict[str, float | None]]


class LimitsError(DomainError):
    """A rover file's ``limits:`` is malformed; the message names the file and the key."""


def file_limits(where: str, v: Any, model: UrdfModel) -> Limits:
    """Per movable joint, the URDF's limits with the file's ``limits:`` mapping ``v``
    over them; raises LimitsError naming the key."""
    out: Limits = {j.name: {"lower": j.lower, "upper": j.upper, "velocity": j.velocity,
                            "effort": j.effort} for j in model.joints if j.movable}
    if v is None:
        return out
    if not isinstance(v, Mapping):
        raise LimitsError(f"{where}: 'limits' = {v!r} must map joint names to "
                          "{lower, upper, velocity, effort}")
    for joint, lim in v.items():
        if joint not in out:
            raise LimitsError(f"{where}: limits: {joint!r} is not a movable joint of the URDF")
        if not isinstance(lim, Mapping) or set(lim) - set(LIMIT_KEYS):
            raise LimitsError(f"{where}: limits.{joint} = {lim!r}: keys are "
                              + ", ".join(LIMIT_KEYS))
        for k, x in lim.items():
            if (isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x)
                    or (k in ("velocity", "effort") and x < 0)):
                raise LimitsError(f"{where}: limits.{joint}.{k} = {x!r} must be a finite"
                                  + (" non-negative" if k in ("velocity", "effort") else "")
                                  + " number")
            out[joint][k] = float(x)
        lo, hi = out[joint]["lower"], out[joint]["upper"]
        if lo is not None and hi is not None and lo > hi:
            raise LimitsError(f"{where}: limits.{joint}: lower {lo:g} > upper {hi:g}")
    return out


def _positive(v: float | None) -> bool:
    return v is not None and abs(float(v)) > 0.0


def with_defaults(limits: Limits, wheels: Sequence[str], steering: Sequence[str]
                  ) -> tuple[Limits, list[str]]:
    """``limits`` with the defaults of the module docstring filled in for the ``wheels``
    and ``steering`` joints, and one warning per kind of default taken."""
    out = {j: dict(v) for j, v in limits.items()}
    taken: dict[str, list[str]] = {"velocity": [], "effort": [], "angle": []}
    for w in wheels:
        lim = out.setdefault(w, dict.fromkeys(LIMIT_KEYS))
        for key, default in (("velocity", DEFAULT_WHEEL_VELOCITY),
                             ("effort", DEFAULT_WHEEL_EFFORT)):
            if not _positive(lim.get(key)):
                lim[key] = default
                taken[key].append(w)
    for s in steering:
        lim = out.setdefault(s, dict.fromkeys(LIMIT_KEYS))
        lo, hi = lim.get("lower"), lim.get("upper")
        if lo is None or hi is None or (lo == 0.0 and hi == 0.0):
            lim["lower"], lim["upper"] = -DEFAULT_STEERING_ANGLE, DEFAULT_STEERING_ANGLE
            taken["angle"].append(s)
    warnings = []
    if taken["velocity"]:
        warnings.append(f"wheel joints without a velocity limit: {', '.join(taken['velocity'])}"
                        f": {DEFAULT_WHEEL_VELOCITY:g} rad/s assumed (the controller's "
                        "omega_max; set limits: {JOINT: {velocity: ...}} in the rover file)")
    if taken["effort"]:
        warnings.append(f"wheel joints without an effort limit: {', '.join(taken['effort'])}: "
                        f"{DEFAULT_WHEEL_EFFORT:g} N m assumed (El-Dorado II's t_max; set "
                        "limits: {JOINT: {effort: ...}} in the rover file)")
    if taken["angle"]:
        warnings.append(f"steering joints without a travel: {', '.join(taken['angle'])}: "
                        f"+-{DEFAULT_STEERING_ANGLE:g} rad assumed (the controller's "
                        "steering_limit; set limits: {JOINT: {lower: ..., upper: ...}})")
    return out, warnings
