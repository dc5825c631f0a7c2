"""Any rover's transform tree for the 3-D view, from its URDF (pure; no rclpy).

:class:`RoverTree` is what the Foxglove bridge and ``slipctl bag enrich`` draw: the
rover's URDF text (the ``/robot_description``) and every joint of it below the base
link, as tf2 transforms::

    odom -> ROOT                          from /odom (the pose of the rover file's
                                          base_link) and the fixed ROOT -> BASE
    parent link -> child link             each movable joint, from /joint_states by name
                                          (wheel spin, steering, suspension: /tf)
    parent link -> child link             each fixed joint (/tf_static, as
                                          robot_state_publisher sends them)

ROOT is the URDF's root: the base link itself, or a ``base_footprint`` above it.  The
tree is published as robot_state_publisher and an odometry node publish it (REP 105's
odom -> base_footprint -> base_link): odom -> ROOT on /tf is /odom's base_link pose
times the transform base_link -> ROOT of the joints between them (at their zero values:
the body is base_link; a moving joint there would move nothing of the rover), and the
joints above the base link, with their other children (a laser frame), on /tf_static,
so that every link of the URDF is reachable from odom.  A joint transform is the URDF
``<origin>`` times the joint's motion: a rotation by the
joint value about its ``<axis>`` (revolute, continuous) or a translation along it
(prismatic).  Joints absent from /joint_states are drawn at 0, except
the passive (suspension) and steering joints, whose absence is a :class:`FrameError`
(the picture would be wrong, not only unspun).

:func:`load_view_rover` reads what ``--rover`` names: a rover file or the name of a
shipped one (docs/rovers.md; El-Dorado II, ``eldorado2``, the default), or a bare URDF
file.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import yaml
from numpy.typing import NDArray

from slipctl.core.errors import DomainError
from slipctl.core.kinematics.normals import mates_from_table
from slipctl.core.kinematics.rotations import (
    quaternion_from_rotation,
    rotation_from_quaternion,
)
from slipctl.core.rover.locate import rover_file_path
from slipctl.core.rover.meshes import resolve_meshes, rewrite_mesh_uris
from slipctl.core.rover.rover_file import (
    RoverModel,
    is_rover_file,
    load_rover_file,
    rover_from_urdf_text,
)
from slipctl.core.rover.urdf_model import UrdfJoint
from slipctl.foxglove.frames import ODOM_FRAME, FrameError
from slipctl.foxglove.tfmsg import Transform
from slipctl.paths import config_dir

FloatArray = NDArray[np.float64]
#: The rover drawn when none is named: El-Dorado II's rover file.
DEFAULT_ROVER = "eldorado2"


class RoverSpecError(DomainError, ValueError):
    """``--rover`` names nothing readable; the message names the value and the reason."""


def _cross_matrix(k: FloatArray) -> FloatArray:
    """The matrix ``K`` with ``K v = k x v``."""
    return np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])


def view_meshes(urdf: str, packages: dict[str, Path] | None, base_dir: Path | None,
                source: str, keep_package: bool = False, strict: bool = True
                ) -> tuple[str, dict[str, Path]]:
    """``urdf`` as a viewer reads it, and the assets a WebSocket client may fetch.

    Every mesh is resolved (:func:`slipctl.core.rover.meshes.resolve_meshes`: the
    rover file's ``packages``, the ament index, ROS_PACKAGE_PATH, ``file://``, paths
    relative to ``base_dir``) and written as its absolute ``file://`` URI (Foxglove's
    and Lichtblick's desktop apps read it; a bag keeps it), except that ``package://``
    URIs are kept with ``keep_package`` (the live bridge: the app fetches them through
    the server's asset capability, from the web app and a remote desktop too).  The
    assets map both the URDF's own URIs and the ``file://`` ones to the files.
    ``strict``: a mesh that cannot be found is a PackageError naming it; otherwise it
    is left as the URDF writes it (a driver's /robot_description, which the app may
    resolve itself).
    """
    resolved = resolve_meshes(urdf, packages, base_dir, source, strict=strict)
    assets = {**resolved, **{p.as_uri(): p for p in resolved.values()}}

    def fix(uri: str) -> str:
        if uri not in resolved or (keep_package and uri.startswith("package://")):
            return uri
        return resolved[uri].as_uri()

    return rewrite_mesh_uris(urdf, fix), assets


class RoverTree:
    """The transform tree and the description of one rover (see the module docstring).

    Parameters
    ----------
    model : the rover (:func:`slipctl.core.rover.rover_file.load_rover_file`).
    urdf : its URDF text, as served on /robot_description.
    assets : the files a client may fetch, by URI (:func:`view_meshes`).
    """

    def __init__(self, model: RoverModel, urdf: str,
                 assets: dict[str, Path] | None = None) -> None:
        self.model = model
        self.urdf = urdf
        self.assets: dict[str, Path] = dict(assets or {})
        self.name = model.name
        self.base_link = model.base_link
        u = model.urdf
        #: the URDF's root above the base link (odom's child on /tf); the base link itself
        self.root_link: str = u.root_of(self.base_link)
        above = {j.name for j in u.chain(self.root_link, self.base_link) or []}
        below = [j for j in u.joints if u.root_of(j.child) == self.root_link]
        self._moving: tuple[UrdfJoint, ...] = tuple(j for j in below if j.movable
                                                    and j.name not in above)
        self._fixed: tuple[UrdfJoint, ...] = tuple(j for j in below if not j.movable
                                                   or j.name in above)
        # base_link -> root at zero joints, for odom -> root
        T = u.pose_in(self.base_link, self.root_link)
        self._root_in_base = (T[:3, 3].copy(), T[:3, :3].copy())
        self._origins = {j.name: j.origin() for j in below}
        self._axes = {j.name: np.asarray(j.axis, dtype=float) for j in below}
        # Rodrigues, for the link frames of the markers:
        # R0 Rot(k, a) = R0 + sin(a) R0 K + (1 - cos(a)) R0 K^2
        self._rodrigues = {j.name: (self._origins[j.name][:3, :3] @ _cross_matrix(k),
                                    self._origins[j.name][:3, :3] @ _cross_matrix(k)
                                    @ _cross_matrix(k))
                           for j in below for k in [self._axes[j.name]]}
        # per joint, as plain floats for the per-message /tf: origin translation, origin
        # rotation as a quaternion (x, y, z, w), unit axis, axis in the parent link frame
        self._fast = {j.name: (tuple(float(v) for v in self._origins[j.name][:3, 3]),
                               quaternion_from_rotation(self._origins[j.name][:3, :3]),
                               tuple(float(v) for v in self._axes[j.name] / max(
                                   float(np.linalg.norm(self._axes[j.name])), 1e-300)),
                               tuple(float(v) for v in
                                     self._origins[j.name][:3, :3] @ self._axes[j.name]))
                      for j in below}
        self.required = frozenset((*model.roles.passive_joints, *model.steering_joints))
        self.wheel_joints: tuple[str, ...] = model.wheel_joints
        self.wheel_links: tuple[str, ...] = tuple(w.link for w in model.roles.wheels)
        self.radius = float(model.wheel.r)
        # each wheel's forward direction in its joint frame: s x z at zero joints
        # (s the spin axis, z the base z axis), as slipctl.core.kinematics.general
        fwd, centres = [], []
        zero = self.link_frames(np.zeros(3), np.eye(3), {})
        for wj in self.wheel_joints:
            j = u.joint(wj)
            p, Rj = self._joint_frame(j, zero)
            s = Rj @ self._axes[wj]
            f = np.cross(s, [0.0, 0.0, 1.0])
            fwd.append(Rj.T @ (f / max(float(np.linalg.norm(f)), 1e-12)))
            centres.append(p)
        self._fwd = np.array(fwd)
        # the wheel joints' frames need the links above them only
        on_chains = {n for w in model.roles.wheels for n in w.chain}
        self._not_needed = frozenset(j.name for j in below if j.name not in on_chains
                                     or j.name in self.wheel_joints)
        self._mates = mates_from_table(np.array(centres))

    def asset(self, uri: str) -> bytes | None:
        """The bytes of the mesh ``uri`` names (as the URDF writes it, or its
        ``file://`` URI); None for any other URI (only the rover's meshes are served)
        or a file that cannot be read."""
        path = self.assets.get(uri)
        if path is None:
            return None
        try:
            return path.read_bytes()
        except OSError:
            return None

    @property
    def joints(self) -> tuple[str, ...]:
        """The movable joints drawn from /joint_states (topological order)."""
        return tuple(j.name for j in self._moving)

    @property
    def n_wheels(self) -> int:
        """Number of wheels."""
        return len(self.wheel_joints)

    def joint_values(self, names: Sequence[str], positions: Sequence[float]
                     ) -> dict[str, float]:
        """Value of every movable joint [rad or m] from a JointState's names and positions.

        A joint absent from the message is at 0, unless it is passive or steering
        (FrameError naming it); a non-finite value of a drawn joint raises FrameError.
        """
        if len(names) != len(positions):
            raise FrameError(f"joint_states has {len(names)} names but {len(positions)} "
                             "positions")
        by_name = dict(zip(names, positions, strict=True))
        out: dict[str, float] = {}
        for j in self._moving:
            v = by_name.get(j.name)
            if v is None:
                if j.name in self.required:
                    raise FrameError(f"joint_states lacks joint {j.name!r} (has "
                                     f"{', '.join(names) or 'none'})")
                v = 0.0
            v = float(v)
            if not math.isfinite(v):
                raise FrameError(f"joint {j.name!r} position {v!r} is not finite")
            out[j.name] = v
        return out

    def _local(self, j: UrdfJoint, value: float) -> tuple[FloatArray, FloatArray]:
        """Child link in the parent link: (origin [m], rotation) at joint ``value``."""
        T = self._origins[j.name]
        p, R = T[:3, 3].copy(), T[:3, :3]
        if j.kind in ("revolute", "continuous"):
            RK, RK2 = self._rodrigues[j.name]
            R = R + math.sin(value) * RK + (1.0 - math.cos(value)) * RK2
        elif j.kind == "prismatic":
            p = p + R @ (self._axes[j.name] * value)
        return p, np.asarray(R, dtype=float)

    def _transform(self, j: UrdfJoint, value: float, stamp_ns: int) -> Transform:
        """Parent -> child at joint ``value``: the origin, then the motion (the
        quaternion product origin * axis-angle, or a shift along the axis)."""
        (tx, ty, tz), (x0, y0, z0, w0), (ax, ay, az), (px, py, pz) = self._fast[j.name]
        if j.kind in ("revolute", "continuous"):
            s, c = math.sin(0.5 * value), math.cos(0.5 * value)
            x1, y1, z1, w1 = ax * s, ay * s, az * s, c
            q = (w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1, w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1,
                 w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1, w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1)
            if q[3] < 0.0:
                q = (-q[0], -q[1], -q[2], -q[3])
            return Transform(j.parent, j.child, stamp_ns, (tx, ty, tz), q)
        if j.kind == "prismatic":
            tx, ty, tz = tx + px * value, ty + py * value, tz + pz * value
        return Transform(j.parent, j.child, stamp_ns, (tx, ty, tz), (x0, y0, z0, w0))

    def joint_tf(self, names: Sequence[str], positions: Sequence[float],
                 stamp_ns: int) -> list[Transform]:
        """The movable joints' transforms at ``stamp_ns`` [ns] (see :meth:`joint_values`)."""
        values = self.joint_values(names, positions)
        return [self._transform(j, values[j.name], stamp_ns) for j in self._moving]

    def static_tf(self, stamp_ns: int = 0) -> list[Transform]:
        """The fixed joints' transforms (/tf_static), those above the base link with them."""
        return [self._transform(j, 0.0, stamp_ns) for j in self._fixed]

    def odom_tf(self, position: Sequence[float], orientation: Sequence[float],
                stamp_ns: int) -> Transform:
        """odom -> :attr:`root_link` from base_link's pose in odom (an /odom pose:
        position [m], unit quaternion x, y, z, w): that pose itself when the base link is
        the root, else the pose times base_link -> root (the module docstring)."""
        p = tuple(float(v) for v in position)
        q = tuple(float(v) for v in orientation)
        if self.root_link == self.base_link:
            return Transform(ODOM_FRAME, self.root_link, stamp_ns, (p[0], p[1], p[2]),
                             (q[0], q[1], q[2], q[3]))
        R = rotation_from_quaternion(q[0], q[1], q[2], q[3])
        t, Rr = self._root_in_base
        pr = np.asarray(p) + R @ t
        return Transform(ODOM_FRAME, self.root_link, stamp_ns,
                         (float(pr[0]), float(pr[1]), float(pr[2])),
                         quaternion_from_rotation(R @ Rr))

    def link_frames(self, position: FloatArray, R: FloatArray, values: dict[str, float],
                    skip: frozenset[str] = frozenset()) -> dict[str, tuple[FloatArray,
                                                                          FloatArray]]:
        """Every link's (origin [m], rotation) in odom for the base at ``position`` [m],
        attitude ``R`` (base -> odom) and joint ``values`` (missing: 0); the links below
        the joints ``skip`` are left out."""
        out = {self.base_link: (np.asarray(position, dtype=float), np.asarray(R, dtype=float))}
        for j in self.model.urdf.joints:
            if j.parent in out and j.name in self._origins and j.name not in skip:
                pp, PR = out[j.parent]
                p, Rl = self._local(j, values.get(j.name, 0.0))
                out[j.child] = (pp + PR @ p, PR @ Rl)
        return out

    def _joint_frame(self, j: UrdfJoint, frames: dict[str, tuple[FloatArray, FloatArray]]
                     ) -> tuple[FloatArray, FloatArray]:
        """A joint's frame (parent link times ``<origin>``, before its motion) in odom."""
        pp, PR = frames[j.parent]
        T = self._origins[j.name]
        return pp + PR @ T[:3, 3], PR @ T[:3, :3]

    def wheel_frames(self, position: FloatArray, R: FloatArray, values: dict[str, float]
                     ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(centres (w, 3) [m], forward directions (w, 3) [-], triangle contact normals
        (w, 3) [-]) of the wheels in odom (the normals as
        :mod:`slipctl.core.kinematics.general` estimates them; body z where none fits)."""
        frames = self.link_frames(position, R, values, self._not_needed)
        u = self.model.urdf
        centres, fwd = [], []
        for i, wj in enumerate(self.wheel_joints):
            p, Rj = self._joint_frame(u.joint(wj), frames)
            centres.append(p)
            fwd.append(Rj @ self._fwd[i])
        c = np.array(centres)
        normals = np.tile(np.asarray(R, dtype=float)[:, 2], (len(c), 1))
        m, x = self._mates[:, 0], self._mates[:, 1]
        n = np.cross(c[m] - c, c[x] - c)            # rows without mates are not used
        norm = np.linalg.norm(n, axis=1)
        ok = (m >= 0) & (norm > 1e-12)
        normals[ok] = n[ok] / norm[ok, None]
        normals[normals[:, 2] < 0.0] *= -1.0
        return c, np.array(fwd), normals


def tree_from_urdf_text(text: str, source: str, keep_package: bool = False) -> RoverTree:
    """The tree of a bare URDF text (a driver's or a bag's ``/robot_description``);
    RoverSpecError naming ``source`` when it is not a rover.  Its meshes that can be
    found (the ament index, ROS_PACKAGE_PATH, ``file://``) are served as
    :func:`view_meshes` says; the others are left as they are."""
    try:
        model = rover_from_urdf_text(text, source=source)
        return RoverTree(model, *view_meshes(text, None, None, source, keep_package,
                                             strict=False))
    except DomainError as exc:
        raise RoverSpecError(f"{source}: {exc}") from None


def shipped_rovers() -> list[str]:
    """Names of the rover files in config/rovers/."""
    return sorted(p.stem for p in (config_dir() / "rovers").glob("*.yaml"))


def load_view_rover(spec: str | None = None, keep_package: bool = False) -> RoverTree:
    """The rover ``spec`` names (module docstring); None or '': :data:`DEFAULT_ROVER`.
    Its meshes are found and served as :func:`view_meshes` says (``keep_package``:
    the live bridge's ``package://`` URIs, answered by its asset capability).

    Raises RoverSpecError naming ``spec`` and the reason (missing file, not a rover,
    a broken URDF, a mesh or package not found...).
    """
    name = spec or DEFAULT_ROVER
    path = rover_file_path(name)
    if not path.is_file():
        raise RoverSpecError(f"rover {name!r}: no such file, and not a shipped rover "
                             f"(shipped: {', '.join(shipped_rovers())})")
    try:
        if path.suffix.lower() == ".urdf":
            text = path.read_text()
            model = rover_from_urdf_text(text, source=f"URDF {path}")
            return RoverTree(model, *view_meshes(text, None, path.resolve().parent,
                                                 f"URDF {path}", keep_package))
        doc = yaml.safe_load(path.read_text())
        if is_rover_file(doc):
            model = load_rover_file(path)
            assert model.urdf_path is not None
            text = model.urdf_text or model.urdf_path.read_text()
            return RoverTree(model, *view_meshes(text, model.packages,
                                                 model.urdf_path.resolve().parent,
                                                 f"URDF {model.urdf_path}", keep_package))
    except (DomainError, OSError, yaml.YAMLError) as exc:
        raise RoverSpecError(f"rover {name!r}: {exc}") from None
    if isinstance(doc, dict) and "rover" in doc:            # the old preset form
        raise RoverSpecError(f"rover {name!r}: {path} has 'rover:' without 'urdf:' (the "
                             "old rover preset form, no longer read): give a rover file "
                             "(docs/rovers.md)")
    raise RoverSpecError(f"rover {name!r}: {path} is neither a rover file (rover: with "
                         "urdf:, docs/rovers.md) nor a URDF")
