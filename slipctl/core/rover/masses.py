"""The masses of a rover file's links, as the URDF spec reads them.

A link's ``<inertial>`` gives its mass [kg], centre of mass [m] and inertia [kg m^2]
(repaired when a little off the triangle inequality: :mod:`slipctl.core.rover.inertia`).
A link **without** ``<inertial>`` is massless (URDF spec): mass 0, no warning.  A
Husky-style URDF keeps its chassis mass on a child link joined by a fixed joint
(``inertial_link``) and gives ``base_link`` only a collision box: its mass is the sum
of the URDF's own inertials.

Only when the whole rover weighs 0 kg is a mass asked for (the rover file's ``mass:``);
with it, the links get a default from their shapes (a solid of :data:`DEFAULT_DENSITY`
filling their collision, else visual, boxes, cylinders and spheres, with the inertia of
a sphere of that volume; :data:`FRAME_MASS` and :data:`FRAME_INERTIA` for a link with
no such geometry), scaled to that mass, with a warning.  A ``mass:`` given for a rover
that has inertials scales them (inertias too) to it.

The simulator gives massless links a tiny mass (``sim_bridge.rover``): pybullet takes a
mass-0 base as static and freezes a mass-0 moving link.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from slipctl.core.rover.urdf_model import UrdfError, UrdfModel

#: Density of the default solid of a link when the whole rover weighs 0 [kg/m^3] (water).
DEFAULT_DENSITY = 1000.0
#: Default mass of such a link without primitive geometry [kg].
FRAME_MASS = 0.01
#: Its inertia (a 5 cm solid sphere of FRAME_MASS) [kg m^2].
FRAME_INERTIA = 0.4 * FRAME_MASS * 0.05 ** 2
_ZERO = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


@dataclass(frozen=True)
class LinkMass:
    """A link's mass [kg], centre of mass in the link frame [m], inertia about it in the
    link frame [kg m^2] (3 x 3 nested tuples), whether it is a default (not the URDF's)
    and whether the URDF gives the link an ``<inertial>`` (False: massless)."""

    mass: float
    com: tuple[float, float, float]
    inertia: tuple[tuple[float, ...], ...]
    defaulted: bool = False
    inertial: bool = True


def _default_mass(model: UrdfModel, name: str) -> LinkMass:
    vol = model.links[name].volume
    if vol is not None and vol > 0:
        m = DEFAULT_DENSITY * vol
        r = (3.0 * vol / (4.0 * math.pi)) ** (1.0 / 3.0)
        i = 0.4 * m * r * r
    else:
        m, i = FRAME_MASS, FRAME_INERTIA
    return LinkMass(m, (0.0, 0.0, 0.0), ((i, 0.0, 0.0), (0.0, i, 0.0), (0.0, 0.0, i)), True,
                    model.links[name].inertial is not None)


def link_masses(model: UrdfModel, base: str, total: float | None = None,
                shapes_if_massless: bool = False) -> tuple[dict[str, LinkMass], list[str]]:
    """Masses of the base link and the links below it (module docstring), scaled to
    ``total`` [kg] when given; and the warnings (defaults taken, tensors repaired).

    A rover that weighs 0 kg is refused (UrdfError asking for ``mass:``) unless
    ``total`` is given or ``shapes_if_massless`` (a bare URDF, read with every
    default): then the shapes' defaults are taken, with a warning."""
    names = [base] + [j.child for j in model.joints if model.chain(base, j.child)]
    out: dict[str, LinkMass] = {}
    for n in names:
        inert = model.links[n].inertial
        out[n] = (LinkMass(0.0, (0.0, 0.0, 0.0), _ZERO, False, False) if inert is None
                  else LinkMass(inert.mass, inert.com, inert.inertia))
    warnings = repair_warnings(model)
    s = sum(m.mass for m in out.values())
    if s <= 0:
        if total is None and not shapes_if_massless:
            raise UrdfError(f"{model.source}: the links below {base!r} weigh 0 kg (no "
                            "<inertial> with a mass): give the rover's mass (mass:)")
        out = {n: _default_mass(model, n) for n in names}
        s = sum(m.mass for m in out.values())
        warnings.append(f"the URDF's links weigh 0 kg: masses from their shapes (a solid of "
                        f"{DEFAULT_DENSITY:g} kg/m^3, {FRAME_MASS:g} kg for a link without "
                        "primitive shapes), "
                        + (f"scaled to mass {total:g} kg" if total is not None else
                           f"{s:.3g} kg in all; give the rover's mass (mass:) in a rover "
                           "file"))
    if total is not None:
        k = total / s
        out = {n: LinkMass(m.mass * k, m.com, tuple(tuple(v * k for v in row)
                                                    for row in m.inertia), m.defaulted,
                           m.inertial)
               for n, m in out.items()}
    return out, warnings


def repair_warnings(model: UrdfModel) -> list[str]:
    """One warning naming every link whose inertia tensor was repaired (empty: none)."""
    if not model.repairs:
        return []
    return ["inertia tensors a little off the triangle inequality (CAD rounding), repaired "
            "keeping the principal axes and the largest moment: "
            + "; ".join(f"{n}: {r.describe()}" for n, r in model.repairs)]


def massless_links(masses: dict[str, LinkMass]) -> tuple[str, ...]:
    """The links without ``<inertial>`` (massless in the URDF spec)."""
    return tuple(n for n, m in masses.items() if not m.inertial and not m.defaulted)
