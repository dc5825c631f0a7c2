"""A rover's differential: two passive joints (rockers) that turn opposite ways in the
body frame, so that the body's pitch is the mean of theirs.

It is declared by the rover file (``differential: [a, b]``) or read from the URDF: a
``<mimic>`` between two passive joints whose rotations are opposite in the base frame,
``multiplier * (axis_a . axis_b) < 0`` with both axes in the base link's frame at zero
joints (multiplier 1 through a right rocker frame turned by pi about z, or multiplier -1
with parallel axes), is one.  A mimic pair that turns the same way is a rigid coupling,
not a differential (said in a warning; the simulator does not couple it).

The joint-coordinate relation is carried as a ratio: ``q_b = ratio * q_a``.  For a
mimic, ``ratio`` is its multiplier (``b`` mimics ``a``).  For a pair the file names
without a mimic, ``ratio = -sign(axis_a . axis_b)``: -1 for parallel axes (``q_a =
-q_b``, as El-Dorado II's rockers), +1 through a frame turned by pi.  A mimic offset
is not simulated (the pair starts at zero), said in a warning.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from slipctl.core.rover.urdf_model import UrdfError, UrdfModel

#: Smallest |cos| of the angle between the two joints' axes of a differential [-].
MIN_AXIS_COS = math.cos(math.radians(30.0))
#: Sizes of a mimic multiplier read as a differential's ratio [-] (the simulator's gear).
RATIO_RANGE = (0.01, 100.0)


def axes_dot(model: UrdfModel, base: str, a: str, b: str) -> float:
    """``axis_a . axis_b``, both in the frame of ``base`` at zero joints [-]."""
    return float(np.dot(model.axis_in(base, model.joint(a)), model.axis_in(base, model.joint(b))))


def mimic_ratio(model: UrdfModel, a: str, b: str) -> tuple[float, float] | None:
    """``(ratio, offset)`` of ``q_b = ratio * q_a + offset`` when one of the two mimics
    the other, else None."""
    ja, jb = model.joint(a), model.joint(b)
    if jb.mimic is not None and jb.mimic.joint == a:
        return jb.mimic.multiplier, jb.mimic.offset
    if ja.mimic is not None and ja.mimic.joint == b and ja.mimic.multiplier != 0.0:
        return 1.0 / ja.mimic.multiplier, -ja.mimic.offset / ja.mimic.multiplier
    return None


def differential(model: UrdfModel, base: str, passive: Sequence[str],
                 declared: Sequence[str] | None, where: str
                 ) -> tuple[tuple[str, str] | None, float, list[str]]:
    """The differential pair ``(a, b)`` (None: none), its ratio ``q_b = ratio * q_a``
    and the warnings (module docstring); raises UrdfError for a declared pair that
    cannot be one."""
    warnings: list[str] = []
    if declared is not None:
        a, b = declared[0], declared[1]
        dot = axes_dot(model, base, a, b)
        if abs(dot) < MIN_AXIS_COS:
            raise UrdfError(f"{where}: differential [{a}, {b}]: their axes are "
                            f"{math.degrees(math.acos(min(1.0, abs(dot)))):.0f} deg apart in "
                            f"{base!r}: not a pair that turns about one axis")
        mim = mimic_ratio(model, a, b)
        if mim is None:
            return (a, b), -math.copysign(1.0, dot), warnings
        if not RATIO_RANGE[0] <= abs(mim[0]) <= RATIO_RANGE[1]:
            raise UrdfError(f"{where}: differential [{a}, {b}], but their <mimic> ratio "
                            f"{mim[0]:g} is outside {RATIO_RANGE[0]:g}...{RATIO_RANGE[1]:g} "
                            "in size")
        if mim[0] * dot >= 0.0:
            raise UrdfError(f"{where}: differential [{a}, {b}], but their <mimic> (ratio "
                            f"{mim[0]:g}) turns them the same way in {base!r}: a rigid "
                            "coupling, not a differential")
        return (a, b), mim[0], _offset(a, b, mim[1])
    found: list[tuple[str, str, float, float]] = []
    for j in model.joints:
        if j.mimic is None or j.name not in passive or j.mimic.joint not in passive:
            continue
        a, b = j.mimic.joint, j.name
        dot = axes_dot(model, base, a, b)
        d = j.mimic.multiplier * dot
        if not RATIO_RANGE[0] <= abs(j.mimic.multiplier) <= RATIO_RANGE[1]:
            warnings.append(f"joint {b!r} mimics {a!r} with multiplier "
                            f"{j.mimic.multiplier:g}: outside {RATIO_RANGE[0]:g}..."
                            f"{RATIO_RANGE[1]:g} in size, not a differential (not coupled "
                            "in the simulator)")
        elif abs(dot) < MIN_AXIS_COS:
            warnings.append(f"joint {b!r} mimics {a!r} about an axis "
                            f"{math.degrees(math.acos(min(1.0, abs(dot)))):.0f} deg from "
                            "its own: not a differential (not coupled in the simulator)")
        elif d > 0.0:
            warnings.append(f"joints {a!r} and {b!r} are coupled by <mimic> (multiplier "
                            f"{j.mimic.multiplier:g}) to turn the same way in {base!r}: a "
                            "rigid coupling, not a differential (not coupled in the "
                            "simulator; name a differential: or make them fixed)")
        else:
            found.append((a, b, j.mimic.multiplier, j.mimic.offset))
    if not found:
        return None, -1.0, warnings
    a, b, ratio, offset = found[0]
    if len(found) > 1:
        warnings.append("several <mimic> differentials: "
                        + ", ".join(f"{x}+{y}" for x, y, _, _ in found)
                        + f"; the first ({a}+{b}) is the rover's")
    return (a, b), ratio, warnings + _offset(a, b, offset)


def _offset(a: str, b: str, offset: float) -> list[str]:
    if offset == 0.0:
        return []
    return [f"differential {a} + {b}: the <mimic> offset {offset:g} is not simulated (both "
            "start at 0)"]
