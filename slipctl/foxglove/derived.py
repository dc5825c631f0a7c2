"""Derived channels from the driver topics: /tf, the wheel markers, the static scene.

:class:`Derived` keeps the latest /odom pose, /joint_states, wheel wrenches, contact
normals and slip estimates (fed as plain values, so live messages and bag messages
share it) and produces the serialized messages of the derived channels:

=====================  ============================  ===================================
topic                  type                          content
=====================  ============================  ===================================
``/tf``                tf2_msgs/msg/TFMessage        odom -> the URDF's root (base_link, or
                                                     a base_footprint above it) and every
                                                     movable joint
``/tf_static``         tf2_msgs/msg/TFMessage        odom -> terrain, the fixed joints
``/robot_description`` std_msgs/msg/String           the rover's URDF (transient local)
``/terrain/mesh``      visualization_msgs/Marker     the heightfield, TRIANGLE_LIST
``/wheel_markers``     visualization_msgs/MarkerArr  contact-force arrows, slip texts
=====================  ============================  ===================================

The rover is any :class:`slipctl.foxglove.rover_tree.RoverTree` (a rover file's URDF);
the per-wheel inputs (``/sim/wheel_wrench/wheel_1..n``, the n x 3 contact normals, the n
slips) follow its wheel order.

Inputs that are malformed (missing joint, non-finite value, bad quaternion) raise
:class:`slipctl.foxglove.frames.FrameError` from the ``set_*`` methods; callers log
and drop the message.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from slipctl.bag.decoding.decode import stamp_ns as decoded_stamp_ns
from slipctl.core.kinematics.rotations import rotation_from_quaternion
from slipctl.core.terrain.heightfield import Heightfield
from slipctl.foxglove import markers, tfmsg
from slipctl.foxglove.frames import FrameError, odom_tf, terrain_tf
from slipctl.foxglove.rover_tree import RoverTree
from slipctl.foxglove.scene import contact_arrows

TF_TOPIC = "/tf"
TF_STATIC_TOPIC = "/tf_static"
DESCRIPTION_TOPIC = "/robot_description"
TERRAIN_TOPIC = "/terrain/mesh"
MARKERS_TOPIC = "/wheel_markers"
#: topic -> message type of every derived channel
TYPES = {
    TF_TOPIC: tfmsg.TYPE_NAME,
    TF_STATIC_TOPIC: tfmsg.TYPE_NAME,
    DESCRIPTION_TOPIC: "std_msgs/msg/String",
    TERRAIN_TOPIC: "visualization_msgs/msg/Marker",
    MARKERS_TOPIC: "visualization_msgs/msg/MarkerArray",
}
#: Latched channels (sent once, and again to every new subscriber; transient local in
#: bags): the one list the bridge and ``bag enrich`` use, through
#: :meth:`Derived.latched_messages`.
LATCHED = (TF_STATIC_TOPIC, DESCRIPTION_TOPIC, TERRAIN_TOPIC)
#: Channels computed per /odom message.
STREAMED = tuple(t for t in TYPES if t not in LATCHED)
WRENCH_PREFIX = "/sim/wheel_wrench/wheel_"


def wrench_topics(n_wheels: int) -> tuple[str, ...]:
    """The simulator's wheel wrench topics of ``n_wheels`` wheels (wheel order)."""
    return tuple(f"{WRENCH_PREFIX}{i}" for i in range(1, n_wheels + 1))


def inputs(n_wheels: int) -> dict[str, tuple[str, ...]]:
    """Driver topics each streamed channel is computed from, for ``n_wheels`` wheels."""
    return {TF_TOPIC: ("/odom", "/joint_states"),
            MARKERS_TOPIC: ("/odom", "/joint_states", "/sim/contact_normals",
                            "/slip_estimator/slip", *wrench_topics(n_wheels))}


def definition(type_name: str) -> str:
    """Complete ros2msg definition of a derived channel's type."""
    from slipctl.bag.decoding import msgdefs

    return tfmsg.definition() if type_name == tfmsg.TYPE_NAME else \
        msgdefs.full_definition(type_name)


def stamp_ns(msg: Mapping[str, Any]) -> int:
    """``header.stamp`` of a decoded message [ns] (:func:`slipctl.bag.decoding.decode.stamp_ns`)."""
    ns = decoded_stamp_ns(dict(msg))
    if ns is None:
        raise KeyError("message has no header.stamp")
    return ns


def _finite(values: Any, n: int, what: str) -> np.ndarray:
    a = np.asarray(values, dtype=float).ravel()
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise FrameError(f"{what}: {a.tolist()} is not {n} finite numbers")
    return a


@dataclass
class _Pose:
    stamp_ns: int
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]


class Derived:
    """State and message builders of the derived channels for one rover.

    Parameters
    ----------
    rover : the rover's tree and URDF (:func:`slipctl.foxglove.rover_tree.load_view_rover`).
    terrain : the heightfield, or None (no terrain mesh, no odom -> terrain).
    terrain_step : terrain mesh vertex spacing [m].
    force_scale : arrow length per newton [m/N].
    """

    def __init__(self, rover: RoverTree, terrain: Heightfield | None = None,
                 terrain_step: float = 0.1, force_scale: float = 0.002) -> None:
        self.frames = rover
        self.n_wheels = self.frames.n_wheels
        #: Driver topics each streamed channel is computed from (this rover's wheels).
        self.inputs = inputs(self.n_wheels)
        self._wrench_index = {t: i for i, t in enumerate(wrench_topics(self.n_wheels))}
        self.terrain = terrain
        self.terrain_step = terrain_step
        self.force_scale = force_scale
        self._pose: _Pose | None = None
        self._joints: tuple[int, tuple[str, ...], tuple[float, ...]] | None = None
        self._forces: list[np.ndarray | None] = [None] * self.n_wheels
        self._normals: np.ndarray | None = None
        self._slips: np.ndarray | None = None

    # ------------------------------------------------------------------ inputs
    def set_odom(self, msg: Mapping[str, Any]) -> None:
        """A decoded nav_msgs/Odometry (pose of base_link in odom)."""
        pose = msg["pose"]["pose"]
        p, o = pose["position"], pose["orientation"]
        t = odom_tf((p["x"], p["y"], p["z"]), (o["x"], o["y"], o["z"], o["w"]), stamp_ns(msg))
        self._pose = _Pose(t.stamp_ns, t.translation, t.rotation)

    def set_joint_states(self, msg: Mapping[str, Any]) -> None:
        """A decoded sensor_msgs/JointState (checked when the transforms are built)."""
        names = tuple(str(n) for n in msg["name"])
        self._joints = (stamp_ns(msg), names, tuple(float(v) for v in msg["position"]))

    def set_wrench(self, wheel: int, msg: Mapping[str, Any]) -> None:
        """A decoded geometry_msgs/WrenchStamped of wheel ``wheel`` (0 .. n-1)."""
        f = msg["wrench"]["force"]
        self._forces[wheel] = _finite((f["x"], f["y"], f["z"]), 3, f"wheel {wheel + 1} force")

    def set_normals(self, msg: Mapping[str, Any]) -> None:
        """A decoded /sim/contact_normals (Float64MultiArray, n x 3)."""
        n = _finite(msg["data"], 3 * self.n_wheels, "contact normals").reshape(-1, 3)
        # zero rows: a wheel without contact (the first period); estimate instead
        self._normals = n if np.all(np.linalg.norm(n, axis=1) > 1e-6) else None

    def set_slips(self, msg: Mapping[str, Any]) -> None:
        """A decoded /slip_estimator/slip (Float64MultiArray, wheels 1-n; NaN allowed)."""
        a = np.asarray(msg["data"], dtype=float).ravel()
        if a.shape != (self.n_wheels,):
            raise FrameError(f"slip estimate {a.tolist()} is not {self.n_wheels} values")
        self._slips = a

    def feed(self, topic: str, msg: Mapping[str, Any]) -> bool:
        """Route a decoded message of an input topic; returns whether it was one."""
        if topic == "/odom":
            self.set_odom(msg)
        elif topic == "/joint_states":
            self.set_joint_states(msg)
        elif topic == "/sim/contact_normals":
            self.set_normals(msg)
        elif topic == "/slip_estimator/slip":
            self.set_slips(msg)
        elif topic in self._wrench_index:
            self.set_wrench(self._wrench_index[topic], msg)
        else:
            return False
        return True

    @property
    def pose_stamp_ns(self) -> int | None:
        """Stamp of the latest odometry pose [ns] (None before the first)."""
        return None if self._pose is None else self._pose.stamp_ns

    # ------------------------------------------------------------------ outputs
    def transforms(self) -> list[tfmsg.Transform]:
        """odom -> the URDF's root (from the latest /odom's base_link pose,
        :meth:`RoverTree.odom_tf`) and the joint transforms (latest
        /joint_states, at its own stamp); empty before the first of each."""
        out: list[tfmsg.Transform] = []
        if self._pose is not None:
            p = self._pose
            out.append(self.frames.odom_tf(p.position, p.orientation, p.stamp_ns))
        if self._joints is not None:
            t, names, pos = self._joints
            out.extend(self.frames.joint_tf(names, pos, t))
        return out

    def tf_message(self) -> bytes | None:
        """/tf CDR bytes, or None when nothing is known yet."""
        ts = self.transforms()
        return tfmsg.encode(ts) if ts else None

    def static_transforms(self) -> list[tfmsg.Transform]:
        """The /tf_static transforms: the rover's fixed joints, and odom -> terrain when
        a terrain is known."""
        out = self.frames.static_tf()
        if self.terrain is not None:
            out.append(terrain_tf(self.terrain.x0, self.terrain.y0))
        return out

    def tf_static_message(self) -> bytes | None:
        """/tf_static CDR bytes, or None (no terrain, no fixed joint)."""
        ts = self.static_transforms()
        return tfmsg.encode(ts) if ts else None

    def description_message(self) -> bytes:
        """/robot_description CDR bytes (the rover's URDF)."""
        return markers.serialize(markers.robot_description(self.frames.urdf))

    def terrain_message(self) -> bytes | None:
        """/terrain/mesh CDR bytes, or None (no terrain)."""
        if self.terrain is None:
            return None
        return markers.serialize(markers.terrain_marker(self.terrain, self.terrain_step))

    def latched_messages(self) -> dict[str, bytes]:
        """CDR bytes of each :data:`LATCHED` channel that can be built now (/tf_static
        and /terrain/mesh need a terrain), by topic."""
        build = {TF_STATIC_TOPIC: self.tf_static_message,
                 DESCRIPTION_TOPIC: self.description_message,
                 TERRAIN_TOPIC: self.terrain_message}
        return {t: data for t in LATCHED if (data := build[t]()) is not None}

    def wheel_markers_message(self) -> bytes | None:
        """/wheel_markers CDR bytes, or None until pose, joints and every wheel's wrench
        are known.  Raises FrameError / SceneError for a degenerate wheel state."""
        if self._pose is None or self._joints is None or any(f is None for f in self._forces):
            return None
        p = self._pose
        _, names, pos = self._joints
        values = self.frames.joint_values(names, pos)
        R = rotation_from_quaternion(*p.orientation)
        forces = np.stack([f for f in self._forces if f is not None])
        centres, forward, estimate = self.frames.wheel_frames(np.asarray(p.position), R,
                                                              values)
        normals = estimate if self._normals is None else self._normals
        starts, ends, centres = contact_arrows(centres, forward, normals, self.frames.radius,
                                               forces, self.force_scale)
        slips: Sequence[float] | None = (None if self._slips is None
                                         else [float(s) for s in self._slips])
        return markers.serialize(markers.wheel_markers(starts, ends, centres, slips,
                                                       p.stamp_ns))
