"""The kinds of wheel a rover may have and the rule of their roller angle.

A standard wheel rolls along its heading; a mecanum or omni wheel carries rollers at
``roller_angle`` [rad] to its axle (omni: pi/2 by default).  The rover file's
``wheel_kinds`` option and the bag tools' wheel description check a kind by this one
rule.
"""

from __future__ import annotations

import math

#: The wheel kinds, standard first (the default).
WHEEL_KINDS = ("standard", "mecanum", "omni")


def wheel_kind_problem(joint: str, kind: str, roller_angle: float | None) -> str | None:
    """What is wrong with wheel ``joint`` of ``kind`` and ``roller_angle`` [rad], or None.

    A standard wheel has no roller angle, a mecanum wheel needs one, and a given angle
    is a number with ``0.05 <= |angle| <= pi/2`` [rad].
    """
    if kind not in WHEEL_KINDS:
        return f"wheel {joint}: kind {kind!r} is not one of " + ", ".join(WHEEL_KINDS)
    g = roller_angle
    if kind == "standard" and g is not None:
        return (f"wheel {joint}: roller_angle {g!r} given for a standard wheel (give kind: "
                "mecanum or omni)")
    if kind == "mecanum" and g is None:
        return (f"wheel {joint}: a mecanum wheel needs its roller_angle [rad] (+-0.7854 for "
                "45 degrees)")
    if g is not None and (isinstance(g, bool) or not isinstance(g, int | float)
                          or not 0.05 <= abs(g) <= math.pi / 2 + 1e-9):
        return (f"wheel {joint}: roller_angle = {g!r} must be a number with "
                "0.05 <= |angle| <= pi/2 [rad]")
    return None
