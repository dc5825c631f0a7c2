"""Four-wheel skid-steer test rovers with the wheel-axle and root patterns of public URDFs
(issue 26, items 1 and 6), written here (no third-party file).

All share one body (20 kg, inertial 0.05 m above base_link) and four 1 kg wheels of
radius :data:`R` [m], width :data:`B` [m], centres at (+-X, +-Y, Z) in base_link [m],
effort 20 N m and velocity 6 rad/s limits.  The patterns:

* ``"y"``: the plain pattern (axis ``0 1 0``, the cylinder turned onto y);
* ``"z"``: the testbeds' ``<origin rpy="-1.5708 0 0"/>`` with ``<axis xyz="0 0 1"/>``,
  the cylinder along the wheel link's own z, and a CAD-like wheel ``<inertial>``
  (offset 2-3 mm from the axle and turned by 0.2 and 0.1 rad);
* ``"-y"``: every axis ``0 -1 0`` (a positive joint speed rolls the wheel backwards);
* ``"mixed"``: left wheels ``0 1 0``, right wheels ``0 -1 0`` (mirrored CAD wheels);
* ``"footprint"``: the ``"y"`` rover under a massless ``base_footprint`` root on the
  ground (fixed joint ``base_joint``) with a second child, a massless ``laser`` frame;
* ``"footprint_revolute"``: the same with ``base_joint`` revolute (to be refused).
"""

from __future__ import annotations

from pathlib import Path

R, B = 0.1, 0.08                 # wheel radius, width [m]
X, Y, Z = 0.25, 0.25, -0.05      # wheel centres in base_link [m]
#: base_footprint -> base_link: base_link above the ground at the wheels' radius [m]
FOOTPRINT_Z = R - Z
WHEELS = ("fl", "fr", "rl", "rr")


def _inertial(m: float, ixx: float, iyy: float, izz: float, xyz: str = "0 0 0",
              rpy: str = "0 0 0") -> str:
    return (f'<inertial><origin xyz="{xyz}" rpy="{rpy}"/><mass value="{m}"/>'
            f'<inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/>'
            '</inertial>')


def skid_urdf(pattern: str) -> str:
    """The URDF text of one pattern (module docstring)."""
    axial, radial = 0.5 * R * R, (3 * R * R + B * B) / 12     # 1 kg cylinder [kg m^2]
    out = [f'<?xml version="1.0"?>\n<robot name="skid_{pattern}">']
    if pattern.startswith("footprint"):
        kind = "revolute" if pattern.endswith("revolute") else "fixed"
        limit = ('<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>'
                 if kind == "revolute" else "")
        out.append('<link name="base_footprint"/>')
        out.append(f'<joint name="base_joint" type="{kind}"><parent link="base_footprint"/>'
                   f'<child link="base_link"/><origin xyz="0 0 {FOOTPRINT_Z:.4f}" '
                   f'rpy="0 0 0"/>{limit}</joint>')
        out.append('<link name="laser"/><joint name="laser_joint" type="fixed">'
                   '<parent link="base_footprint"/><child link="laser"/>'
                   '<origin xyz="0.1 0 0.4" rpy="0 0 0"/></joint>')
    out.append('<link name="base_link">' + _inertial(20.0, 0.3, 0.5, 0.7, "0 0 0.05")
               + '<collision><origin xyz="0 0 0.05"/><geometry><box size="0.6 0.35 0.15"/>'
               '</geometry></collision></link>')
    for name in WHEELS:
        sx = 1 if name[0] == "f" else -1
        sy = 1 if name[1] == "l" else -1
        if pattern == "z":
            rpy, axis, cyl_rpy = "-1.5708 0 0", "0 0 1", "0 0 0"
            inert = _inertial(1.0, radial, radial, axial, "0.002 0.001 0.003", "0.2 0.1 0")
        else:
            rpy, cyl_rpy = "0 0 0", "1.5708 0 0"
            neg = pattern == "-y" or (pattern == "mixed" and sy < 0)
            axis = "0 -1 0" if neg else "0 1 0"
            inert = _inertial(1.0, radial, axial, radial)
        geo = f'<geometry><cylinder radius="{R}" length="{B}"/></geometry>'
        out.append(f'<link name="wheel_{name}_link">{inert}'
                   f'<visual><origin rpy="{cyl_rpy}"/>{geo}</visual>'
                   f'<collision><origin rpy="{cyl_rpy}"/>{geo}</collision></link>')
        out.append(f'<joint name="wheel_{name}_joint" type="continuous">'
                   f'<parent link="base_link"/><child link="wheel_{name}_link"/>'
                   f'<origin xyz="{sx * X} {sy * Y} {Z}" rpy="{rpy}"/><axis xyz="{axis}"/>'
                   '<limit effort="20" velocity="6"/></joint>')
    out.append("</robot>\n")
    return "\n".join(out)


def write_rover(folder: Path, pattern: str, extra: str = "") -> Path:
    """The rover file (name, urdf, wheel, soil: docs/rovers.md) and the URDF of one
    pattern in ``folder``; ``extra`` is appended to the rover block.  Returns its path."""
    urdf = folder / f"skid_{pattern}.urdf"
    urdf.write_text(skid_urdf(pattern))
    path = folder / f"skid_{pattern}.yaml"
    path.write_text(f"rover:\n  name: skid_{pattern}\n  urdf: {urdf.name}\n"
                    f"  wheel: Wh11\n  soil: hit_lss1_ding2015\n{extra}")
    return path
