"""URDFs written by the tests (no third-party file): the loading patterns of issue 26.

:func:`rocker_rover` is a 4-wheel rocker skid-steer (two rockers, a wheel at each end,
no steering); its options give the patterns: a right rocker frame turned by pi about z
with a ``<mimic>`` of the left one, continuous wheels without ``<limit>``, CAD-rounded
inertia tensors, a ``<ros2_control>`` block.  :func:`husky_like` is a skid-steer whose
base_link has only a collision box and whose chassis mass is on a fixed child link.
"""

from __future__ import annotations

import math
from pathlib import Path

#: CAD-rounded principal moments, 2 % over the triangle inequality [kg m^2].
CAD_MOMENTS = (3.58e-5, 4.60e-5, 8.35e-5)
PI = f"{math.pi:.9f}"


def inertial(mass: float, moments: tuple[float, float, float] | None = None,
             rpy: str = "0 0 0") -> str:
    """An ``<inertial>`` of ``mass`` [kg] with diagonal ``moments`` [kg m^2] in a frame
    turned by ``rpy`` (default: a 0.1 m solid sphere's)."""
    i = moments or (0.4 * mass * 0.01,) * 3
    return (f'<inertial><origin xyz="0 0 0" rpy="{rpy}"/><mass value="{mass}"/>'
            f'<inertia ixx="{i[0]}" ixy="0" ixz="0" iyy="{i[1]}" iyz="0" izz="{i[2]}"/>'
            "</inertial>")


def wheel_link(name: str, r: float, mass: float | None = 1.5,
               moments: tuple[float, float, float] | None = None) -> str:
    """A wheel link: a cylinder of radius ``r`` [m] along the link's y."""
    inert = "" if mass is None else inertial(mass, moments)
    return (f'<link name="{name}">{inert}<collision><origin rpy="1.5707963 0 0"/>'
            f'<geometry><cylinder radius="{r}" length="0.08"/></geometry></collision></link>')


def joint(name: str, kind: str, parent: str, child: str, xyz: str, rpy: str = "0 0 0",
          axis: str = "0 1 0", limit: str = "", extra: str = "") -> str:
    """A ``<joint>``; ``limit`` is the inside of its ``<limit .../>`` (empty: none)."""
    lim = f"<limit {limit}/>" if limit else ""
    ax = "" if kind == "fixed" else f'<axis xyz="{axis}"/>'
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}" rpy="{rpy}"/>{ax}{lim}{extra}'
            "</joint>")


def rocker_rover(turned: bool = True, multiplier: float | None = 1.0,
                 wheel_limits: bool = False, cad: bool = True, rocker_kind: str = "revolute",
                 ros2_control: str = "", rocker_effort: str = "10") -> str:
    """The 4-wheel rocker skid-steer (module docstring).

    ``turned``: the right rocker's joint frame is turned by pi about z (its wheel
    joints turn back, so every wheel frame is aligned with the body); ``multiplier``:
    the right rocker ``<mimic>``s the left one with it (None: no mimic);
    ``wheel_limits``: the wheels get ``<limit effort="15" velocity="3"/>`` (else none);
    ``cad``: the rockers get :data:`CAD_MOMENTS` (repaired on reading);
    ``rocker_kind``: ``revolute`` or ``fixed`` (a rigid rover).
    Rockers at y = +-0.2 m, wheels 0.2 m before and behind them, 0.12 m below; r 0.1 m;
    masses: body 20 kg, rockers 1 kg, wheels 1.5 kg (28 kg).
    """
    rl = f'lower="-0.6" upper="0.6" effort="{rocker_effort}" velocity="5"'
    wl = 'effort="15" velocity="3"' if wheel_limits else ""
    parts = ['<robot name="rocker4">',
             f'<link name="base_link">{inertial(20.0, (0.3, 0.5, 0.6))}<collision><geometry>'
             '<box size="0.5 0.3 0.1"/></geometry></collision></link>']
    for side, y in (("l", 0.2), ("r", -0.2)):
        turn = turned and side == "r"
        mim = ""
        if side == "r" and multiplier is not None:
            mim = f'<mimic joint="rocker_l_joint" multiplier="{multiplier}" offset="0"/>'
        parts.append(f'<link name="rocker_{side}">'
                     f'{inertial(1.0, CAD_MOMENTS if cad else None)}</link>')
        parts.append(joint(f"rocker_{side}_joint", rocker_kind, "base_link", f"rocker_{side}",
                           f"0 {y} 0", f"0 0 {PI}" if turn else "0 0 0",
                           limit=rl if rocker_kind != "fixed" else "", extra=mim))
        for end, x in (("f", 0.2), ("r", -0.2)):
            w = f"wheel_{end}{side}"
            parts.append(wheel_link(w, 0.1))
            xr = -x if turn else x
            yr = -0.05 if side == "l" else 0.05
            yr = -yr if turn else yr
            parts.append(joint(f"{w}_joint", "continuous", f"rocker_{side}", w,
                               f"{xr} {yr} -0.12", f"0 0 {PI}" if turn else "0 0 0",
                               limit=wl))
    parts.append(ros2_control)
    parts.append("</robot>")
    return "\n".join(parts)


def ros2_control_block(interfaces: dict[str, tuple[str, ...]]) -> str:
    """A ``<ros2_control>`` block: per joint, its command interfaces (state: position,
    velocity)."""
    out = ['<ros2_control name="hw" type="system"><hardware><plugin>x/Y</plugin></hardware>']
    for j, cmds in interfaces.items():
        out.append(f'<joint name="{j}">'
                   + "".join(f'<command_interface name="{c}"/>' for c in cmds)
                   + '<state_interface name="position"/><state_interface name="velocity"/>'
                   "</joint>")
    out.append("</ros2_control>")
    return "".join(out)


#: Husky-like masses [kg]: the chassis on inertial_link, four wheels.
CHASSIS_MASS = 46.034
WHEEL_MASS = 2.637


def husky_like(inertial_on_base: bool = False) -> str:
    """A skid-steer whose base_link has a big collision box and no ``<inertial>``; the
    chassis mass on ``inertial_link`` (fixed joint); wheels without ``<limit>``."""
    base_inert = inertial(CHASSIS_MASS) if inertial_on_base else ""
    parts = ['<robot name="husky_like">',
             f'<link name="base_link">{base_inert}<collision><origin xyz="0 0 0.25"/>'
             '<geometry><box size="0.99 0.67 0.39"/></geometry></collision></link>',
             f'<link name="inertial_link">{inertial(CHASSIS_MASS, (0.61, 1.76, 2.03))}</link>',
             joint("inertial_joint", "fixed", "base_link", "inertial_link", "0 0 0.06")]
    for name, x, y in (("front_left", 0.256, 0.2854), ("front_right", 0.256, -0.2854),
                       ("rear_left", -0.256, 0.2854), ("rear_right", -0.256, -0.2854)):
        parts.append(wheel_link(f"{name}_wheel_link", 0.1651, WHEEL_MASS))
        parts.append(joint(f"{name}_wheel", "continuous", "base_link",
                           f"{name}_wheel_link", f"{x} {y} 0.03282"))
    parts.append("</robot>")
    return "\n".join(parts)


def write_rover_file(tmp: Path, urdf: str, extra: str = "") -> Path:
    """``urdf`` as tmp/m.urdf and its four-line rover file tmp/rover.yaml (ElDoradoII wheel,
    hit_lss1_ding2015 soil) with the lines ``extra``; returns the rover file."""
    (tmp / "m.urdf").write_text(urdf)
    f = tmp / "rover.yaml"
    f.write_text("rover:\n  urdf: m.urdf\n  wheel: ElDoradoII\n  soil: hit_lss1_ding2015\n"
                 + extra)
    return f
