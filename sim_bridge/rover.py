"""What the simulator needs of a rover, for any number of wheels (no pybullet).

:class:`SimRover` names the URDF and the roles of its joints: the wheels (velocity
motors, terramechanics contact at each), the steering joints of the steered wheels
(position motors), the passive joints (no motor: suspension), the held joints
(position motors at zero: deployment or walking joints) and an optional
differential (two passive joints geared to turn opposite in the body frame, as
El-Dorado II's and a rocker-bogie's rockers; ``q_b = differential_ratio * q_a`` in joint
coordinates).  :func:`sim_rover_from_model` gives any rover of a rover file
(docs/rovers.md), El-Dorado II (config/rovers/eldorado2.yaml) the default.
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from sim_bridge.meshes import pybullet_meshes
from slipctl.core.errors import DomainError
from slipctl.core.kinematics.rotations import rotation_from_rpy, rpy_from_rotation
from slipctl.core.rover.locate import rover_file_path
from slipctl.core.rover.params import SoilParams, WheelParams
from slipctl.core.rover.rover_file import LinkMass, RoverModel, default_rover, load_rover_file
from slipctl.core.validation import ParameterError, check_range

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class SimRover:
    """A rover as the simulator plays it.

    Attributes
    ----------
    name : the rover's name.
    urdf : the URDF text pybullet loads (inertials complete).
    wheel_joints : the wheels' spin joints, in wheel order (the command order).
    steering_joints : the steering joints of the steered wheels, in command order
        (empty for a skid-steer rover).
    passive_joints : joints without a motor (suspension).
    held_joints : actuated joints held at zero position.
    differential : two passive joints ``(a, b)`` geared to ``q_b = differential_ratio *
        q_a``, or None.
    wheel, soil : the wheel-soil model's parameters.
    mass : whole-rover mass [kg] (the static sinkage at the start pose).
    wheel_offsets : (n, 3) wheel centres in base_link at zero joint values [m].
    omega_max : wheel speed limit [rad/s]; t_max : wheel torque limit [N*m];
    steering_limit : steering angle limit [rad].
    differential_ratio : the differential's joint-coordinate ratio [-] (-1: parallel
        axes, El-Dorado II; +1: through a frame turned by pi).
    wheel_axes : (n, 3) each wheel's axle, a unit vector in its wheel link frame [-]:
        the wheel joint's ``<axis>`` (the child link frame is the joint frame); None:
        ``(0, 1, 0)`` for every wheel (El-Dorado II's).  A positive joint speed turns
        the wheel about it (right hand): an axle along -y rolls the wheel backwards.
    wheel_links : each wheel joint's child link, in wheel order (the frame of its
        wrench); empty: the joint names without ``_joint``.
    """

    name: str
    urdf: str
    wheel_joints: tuple[str, ...]
    steering_joints: tuple[str, ...]
    passive_joints: tuple[str, ...]
    held_joints: tuple[str, ...]
    differential: tuple[str, str] | None
    wheel: WheelParams
    soil: SoilParams
    mass: float
    wheel_offsets: FloatArray
    omega_max: float
    t_max: float
    steering_limit: float
    differential_ratio: float = -1.0
    wheel_axes: FloatArray | None = None
    wheel_links: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        n = len(self.wheel_joints)
        if n < 1:
            raise ParameterError(f"rover {self.name}: no wheel joints")
        if not self.wheel_links:
            object.__setattr__(self, "wheel_links", tuple(j.removesuffix("_joint")
                                                          for j in self.wheel_joints))
        if len(self.wheel_links) != n:
            raise ParameterError(f"rover {self.name}: {len(self.wheel_links)} wheel links "
                                 f"for {n} wheel joints")
        object.__setattr__(self, "wheel_axes", _unit_axes(self.name, self.wheel_axes, n))
        if np.shape(self.wheel_offsets) != (n, 3) or not np.all(
                np.isfinite(self.wheel_offsets)):
            raise ParameterError(f"rover {self.name}: wheel_offsets must be ({n}, 3) finite "
                                 f"numbers [m], got {np.asarray(self.wheel_offsets).tolist()}")
        names = self.joint_names
        if len(set(names)) != len(names):
            raise ParameterError(f"rover {self.name}: a joint has two roles in {names}")
        if self.differential is not None and not set(self.differential) <= set(
                self.passive_joints):
            raise ParameterError(f"rover {self.name}: differential {self.differential} "
                                 "must join two passive joints")
        for field in ("mass", "omega_max", "t_max", "steering_limit"):
            check_range(f"rover.{field}", getattr(self, field), 0.0, None, lo_open=True)
        r = self.differential_ratio
        if not (math.isfinite(r) and 0.01 <= abs(r) <= 100.0):
            raise ParameterError(f"rover {self.name}: differential_ratio {r!r} must be a "
                                 "finite number with 0.01 <= |ratio| <= 100")

    @property
    def gear_ratio(self) -> float:
        """pybullet's JOINT_GEAR ratio for the differential: the constraint holds
        ``qdot_a + gear_ratio * qdot_b = 0``; with ``q_b = k q_a`` that is ``-1 / k``
        (+1 for El-Dorado II's ``q_b = -q_a``)."""
        return -1.0 / self.differential_ratio

    @property
    def n_wheels(self) -> int:
        """Number of wheels."""
        return len(self.wheel_joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The joints of ``/joint_states``: passive, held, steering, then wheels."""
        return (*self.passive_joints, *self.held_joints, *self.steering_joints,
                *self.wheel_joints)

    def weight(self, g: float = 9.81) -> float:
        """Whole-rover weight [N] for gravity g [m/s^2]."""
        return self.mass * g


def _unit_axes(name: str, axes: FloatArray | None, n: int) -> FloatArray:
    """``axes`` (n, 3) normalised and read-only (None: ``(0, 1, 0)`` each); ParameterError
    for a wrong shape, a non-finite or a zero-length axis."""
    a = np.tile([0.0, 1.0, 0.0], (n, 1)) if axes is None else np.array(axes, dtype=float)
    norm = np.linalg.norm(a, axis=-1) if a.ndim == 2 else np.zeros(0)
    if a.shape != (n, 3) or not np.all(np.isfinite(a)) or not np.all(norm > 1e-9):
        raise ParameterError(f"rover {name}: wheel_axes must be ({n}, 3) finite non-zero "
                             f"vectors [-], got {np.asarray(axes).tolist()}")
    a = a / norm[:, None]
    a.setflags(write=False)
    return a


def wheel_axes_of(model: RoverModel) -> FloatArray:
    """Each wheel's axle in its link frame (n, 3) [-]: its joint's URDF ``<axis>``."""
    return np.array([model.urdf.joint(j).axis for j in model.wheel_joints], dtype=float)


def _limit(model: RoverModel, joints: tuple[str, ...], key: str, what: str) -> float:
    """The tightest ``key`` limit over ``joints`` (steering: the smaller of |lower|,
    upper).  The rover model fills a missing wheel or steering limit with its default
    (:mod:`slipctl.core.rover.limits`), so this only guards a zero one: ParameterError
    naming the joint."""
    values = []
    for j in joints:
        lim = model.limits.get(j, {})
        if key == "angle":
            lo, hi = lim.get("lower"), lim.get("upper")
            v = None if lo is None or hi is None else min(abs(float(lo)), abs(float(hi)))
        else:
            raw = lim.get(key)
            v = None if raw is None else abs(float(raw))
        if v is None or not v > 0.0:
            raise ParameterError(
                f"rover {model.name}: joint {j} has no positive {what} limit (URDF <limit> "
                f"or the rover file's limits: {{{j}: {{...}}}}): the simulator needs it")
        values.append(v)
    return min(values)


#: Mass pybullet gets for a massless link [kg]: pybullet takes a mass-0 base as static
#: and freezes a moving link of mass 0 (a joint that never turns).  Negligible against a
#: rover (1 g; 1 kg and more for any rover).
SIM_MASSLESS_MASS = 1.0e-3
#: Its inertia about each axis [kg m^2] (a 5 cm solid sphere of that mass).
SIM_MASSLESS_INERTIA = 0.4 * SIM_MASSLESS_MASS * 0.05 ** 2


def _tiny(m: LinkMass | None) -> LinkMass:
    i = SIM_MASSLESS_INERTIA
    return LinkMass(SIM_MASSLESS_MASS, m.com if m is not None else (0.0, 0.0, 0.0),
                    ((i, 0.0, 0.0), (0.0, i, 0.0), (0.0, 0.0, i)), False, False)


def sim_link_masses(model: RoverModel) -> dict[str, LinkMass]:
    """What pybullet gets per link of the model's URDF: the model's link masses (below
    the base link), the URDF's inertial (repaired) for a link above it, and
    :data:`SIM_MASSLESS_MASS` for a massless link (URDF spec: no ``<inertial>``, or mass
    0).  A massless link on a fixed joint adds nothing; its fixed children (a Husky's
    ``inertial_link``) carry the body's mass."""
    out: dict[str, LinkMass] = {}
    for name, link in model.urdf.links.items():
        m = model.link_masses.get(name)
        if m is None and link.inertial is not None:
            m = LinkMass(link.inertial.mass, link.inertial.com, link.inertial.inertia)
        out[name] = m if m is not None and m.mass > 0.0 else _tiny(m)
    return out


def urdf_with_inertials(text: str, masses: Mapping[str, LinkMass]) -> str:
    """The URDF ``text`` with every link of ``masses`` given that ``<inertial>`` (mass
    [kg], centre of mass [m] and inertia [kg m^2] in the link frame): what pybullet
    loads, so that defaulted, repaired and rescaled masses are the ones simulated."""
    root = ET.fromstring(text)
    for link in root.iter("link"):
        m = masses.get(link.get("name", ""))
        if m is None:
            continue
        for old in link.findall("inertial"):
            link.remove(old)
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "origin", xyz=" ".join(f"{v:.9g}" for v in m.com),
                      rpy="0 0 0")
        ET.SubElement(inertial, "mass", value=f"{m.mass:.9g}")
        i = m.inertia
        ET.SubElement(inertial, "inertia", ixx=f"{i[0][0]:.9g}", ixy=f"{i[0][1]:.9g}",
                      ixz=f"{i[0][2]:.9g}", iyy=f"{i[1][1]:.9g}", iyz=f"{i[1][2]:.9g}",
                      izz=f"{i[2][2]:.9g}")
    return ET.tostring(root, encoding="unicode")


def reroot_urdf(text: str, base: str, name: str = "rover") -> str:
    """The URDF ``text`` re-rooted at the link ``base`` (pure XML): each joint on the path
    from the URDF's root down to ``base`` (a ``base_footprint`` above ``base_link``) is
    turned round, its parent and child swapped and its ``<origin>`` inverted, so that
    pybullet's base, the body of /odom and of the start pose, is ``base``.  Every link
    keeps its frame, its ``<inertial>`` and its shapes, and every other joint (other
    children of the links above, a sensor frame) stays as it is.  A link above ``base``
    without ``<inertial>`` is massless (the URDF spec): it gets a zero mass, not
    pybullet's 1 kg (so does any link outside ``base``'s subtree: the rover file's masses
    are those below ``base``).  ``text`` is returned unchanged when ``base`` is the root.

    Raises ParameterError naming the joint when one on that path is not fixed (the
    body's own motion is the odometry's: nothing may move between it and the root).
    """
    root = ET.fromstring(text)
    by_child: dict[str, ET.Element] = {}
    for j in root.findall("joint"):
        child = j.find("child")
        if child is not None:
            by_child[child.get("link", "")] = j
    path: list[ET.Element] = []
    link = base
    while link in by_child and len(path) <= len(by_child):
        j = by_child[link]
        path.append(j)
        link = j.find("parent").get("link", "")  # type: ignore[union-attr]
    if not path:
        return text
    for j in path:
        if j.get("type") != "fixed":
            raise ParameterError(
                f"rover {name}: joint {j.get('name')!r} ({j.get('type')}) is above the base "
                f"link {base!r}: the simulator needs fixed joints between the URDF's root "
                f"and the base link (make it fixed, or make its child the base_link)")
    links = {el.get("name", ""): el for el in root.findall("link")}
    below = _below(by_child, base)
    for j in path:
        parent, child = j.find("parent"), j.find("child")
        assert parent is not None and child is not None
        above = parent.get("link", "")
        origin = j.find("origin")
        xyz = (0.0, 0.0, 0.0) if origin is None else _floats(origin.get("xyz"))
        rpy = (0.0, 0.0, 0.0) if origin is None else _floats(origin.get("rpy"))
        R = rotation_from_rpy(*rpy)
        p = -(R.T @ np.array(xyz))
        if origin is None:
            origin = ET.SubElement(j, "origin")
        origin.set("xyz", " ".join(f"{v:.17g}" for v in p))
        origin.set("rpy", " ".join(f"{v:.17g}" for v in rpy_from_rotation(R.T)))
        parent.set("link", child.get("link", ""))
        child.set("link", above)
    for link_name, el in links.items():
        if link_name not in below and el.find("inertial") is None:
            inertial = ET.SubElement(el, "inertial")
            ET.SubElement(inertial, "mass", value="0")
            ET.SubElement(inertial, "inertia", ixx="0", ixy="0", ixz="0", iyy="0", iyz="0",
                          izz="0")
    return ET.tostring(root, encoding="unicode")


def _below(by_child: dict[str, ET.Element], base: str) -> set[str]:
    """``base`` and the links below it in the original tree (``by_child``: the joint of
    each child link, read before the re-rooting)."""
    parent_of = {c: j.find("parent").get("link", "")  # type: ignore[union-attr]
                 for c, j in by_child.items()}
    out = {base}
    for link in parent_of:
        chain: list[str] = []
        cur = link
        while cur not in out and cur in parent_of and len(chain) <= len(parent_of):
            chain.append(cur)
            cur = parent_of[cur]
        if cur in out:
            out.update(chain)
    return out


def _floats(text: str | None) -> tuple[float, float, float]:
    """Three numbers of an ``xyz``/``rpy`` attribute (missing: zeros)."""
    v = [float(t) for t in (text or "0 0 0").split()]
    return (v[0], v[1], v[2]) if len(v) == 3 else (0.0, 0.0, 0.0)


def sim_rover_from_model(model: RoverModel, urdf_text: str | None = None) -> SimRover:
    """The simulator's rover from a rover file's model (docs/rovers.md): its URDF (the
    model's text or file, or ``urdf_text`` for a model read from a text) with the
    meshes pybullet reads (:mod:`sim_bridge.meshes`) and the model's link masses
    (:func:`sim_link_masses`), its joint roles, differential (with its ratio) and limits
    (defaults included).  Raises ParameterError (naming the joint or the mesh) for a
    limit the simulator cannot use (zero) or a mesh it cannot use."""
    if urdf_text is not None or model.urdf_text is not None:
        text = urdf_text if urdf_text is not None else str(model.urdf_text)
    elif model.urdf_path is None:
        raise ParameterError(f"rover {model.name}: read from a URDF text: give the text")
    else:
        try:
            text = Path(model.urdf_path).read_text()
        except OSError as exc:
            raise ParameterError(f"rover {model.name}: URDF {model.urdf_path}: "
                                 f"{exc.strerror or exc}") from None
    text = _simulated_meshes(model, text)
    wheels, steering = model.wheel_joints, model.steering_joints
    off = np.asarray(model.positions, dtype=float)
    off.setflags(write=False)
    return SimRover(
        name=model.name,
        urdf=reroot_urdf(urdf_with_inertials(text, sim_link_masses(model)), model.base_link,
                         model.name),
        wheel_joints=wheels, steering_joints=steering,
        passive_joints=tuple(model.roles.passive_joints),
        held_joints=tuple(model.roles.held_joints), differential=model.differential,
        wheel=model.wheel, soil=model.soil, mass=model.mass, wheel_offsets=off,
        omega_max=_limit(model, wheels, "velocity", "velocity"),
        t_max=_limit(model, wheels, "effort", "effort"),
        steering_limit=(_limit(model, steering, "angle", "lower/upper angle")
                        if steering else math.pi / 2),
        differential_ratio=model.differential_ratio, wheel_axes=wheel_axes_of(model),
        wheel_links=tuple(w.link for w in model.roles.wheels))


def _simulated_meshes(model: RoverModel, text: str) -> str:
    """``text`` with the meshes pybullet reads, by absolute path
    (:func:`sim_bridge.meshes.pybullet_meshes`); ParameterError naming the file."""
    try:
        return pybullet_meshes(text, model.packages, model.urdf_path.parent
                               if model.urdf_path is not None else None,
                               f"URDF {model.urdf_path or model.name}")
    except DomainError as exc:
        raise ParameterError(f"rover {model.name}: {exc}") from None


def sim_rover(path: str, t_max: float | None = None) -> SimRover:
    """The rover of the ``rover`` parameter (empty: the default rover, El-Dorado II;
    ``t_max`` [N*m] overrides its wheel torque limit); ParameterError naming the file and
    the reason."""
    try:
        sr = sim_rover_from_model(load_rover_file(rover_file_path(path)) if path
                                  else default_rover())
    except DomainError as exc:
        raise ParameterError(f"rover file {path}: {exc}") from exc
    return sr if t_max is None else dataclasses.replace(sr, t_max=t_max)
