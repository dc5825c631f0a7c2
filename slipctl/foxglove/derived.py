"""Derived channels from the driver topics: /tf, the wheel markers, the static scene.

:class:`Derived` keeps the latest /odom pose, /joint_states, wheel wrenches, contact
normals and slip estimates (fed as plain values, so live messages and bag messages
share it) and produces the serialized messages of the derived channels:

=====================  ============================  ===================================
topic                  type                          content
=====================  ============================  ===================================
``/tf``                tf2_msgs/msg/TFMessage        odom -> base_link and the 10 joints
``/tf_static``         tf2_msgs/msg/TFMessage        odom -> terrain (grid origin)
``/robot_description`` std_msgs/msg/String           the URDF (transient local)
``/terrain/mesh``      visualization_msgs/Marker     the heightfield, TRIANGLE_LIST
``/wheel_markers``     visualization_msgs/MarkerArr  contact-force arrows, slip texts
=====================  ============================  ===================================

Inputs that are malformed (missing joint, non-finite value, bad quaternion) raise
:class:`slipctl.foxglove.frames.FrameError` from the ``set_*`` methods; callers log
and drop the message.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sim_bridge.terrain import Heightfield
from sim_bridge.urdf import rover_urdf
from slipctl.bag.decoding.decode import stamp_ns as decoded_stamp_ns
from slipctl.core.kinematics.rotations import KinematicsError, rotation_from_quaternion
from slipctl.core.rover.preset import RoverParams
from slipctl.foxglove import markers, tfmsg
from slipctl.foxglove.frames import FrameError, RoverFrames, odom_tf, terrain_tf
from slipctl.foxglove.scene import SceneError, contact_arrows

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
#: Driver topics each derived channel is computed from.
INPUTS = {
    TF_TOPIC: ("/odom", "/joint_states"),
    MARKERS_TOPIC: ("/odom", "/joint_states", "/sim/contact_normals", "/slip_estimator/slip",
                    *(f"/sim/wheel_wrench/wheel_{i}" for i in range(1, 5))),
}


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
    rover : the rover preset (joint names, geometry, wheel radius, URDF).
    terrain : the heightfield, or None (no terrain mesh, no odom -> terrain).
    terrain_step : terrain mesh vertex spacing [m].
    force_scale : arrow length per newton [m/N].
    """

    def __init__(self, rover: RoverParams, terrain: Heightfield | None = None,
                 terrain_step: float = 0.1, force_scale: float = 0.002) -> None:
        self.rover = rover
        self.frames = RoverFrames.from_rover(rover)
        self.terrain = terrain
        self.terrain_step = terrain_step
        self.force_scale = force_scale
        self._pose: _Pose | None = None
        self._joints: tuple[int, tuple[str, ...], tuple[float, ...]] | None = None
        self._forces: list[np.ndarray | None] = [None] * 4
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
        """A decoded geometry_msgs/WrenchStamped of wheel ``wheel`` (0-3)."""
        f = msg["wrench"]["force"]
        self._forces[wheel] = _finite((f["x"], f["y"], f["z"]), 3, f"wheel {wheel + 1} force")

    def set_normals(self, msg: Mapping[str, Any]) -> None:
        """A decoded /sim/contact_normals (Float64MultiArray, 4 x 3)."""
        n = _finite(msg["data"], 12, "contact normals").reshape(4, 3)
        # zero rows: a wheel without contact (the first period); estimate instead
        self._normals = n if np.all(np.linalg.norm(n, axis=1) > 1e-6) else None

    def set_slips(self, msg: Mapping[str, Any]) -> None:
        """A decoded /slip_estimator/slip (Float64MultiArray, wheels 1-4; NaN allowed)."""
        a = np.asarray(msg["data"], dtype=float).ravel()
        if a.shape != (4,):
            raise FrameError(f"slip estimate {a.tolist()} is not 4 values")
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
        elif topic.startswith("/sim/wheel_wrench/wheel_") and topic[-1] in "1234":
            self.set_wrench(int(topic[-1]) - 1, msg)
        else:
            return False
        return True

    @property
    def pose_stamp_ns(self) -> int | None:
        """Stamp of the latest odometry pose [ns] (None before the first)."""
        return None if self._pose is None else self._pose.stamp_ns

    # ------------------------------------------------------------------ outputs
    def transforms(self) -> list[tfmsg.Transform]:
        """odom -> base_link (latest /odom) and the joint transforms (latest
        /joint_states, at its own stamp); empty before the first of each."""
        out: list[tfmsg.Transform] = []
        if self._pose is not None:
            p = self._pose
            out.append(tfmsg.Transform("odom", "base_link", p.stamp_ns, p.position,
                                       p.orientation))
        if self._joints is not None:
            t, names, pos = self._joints
            out.extend(self.frames.joint_tf(names, pos, t))
        return out

    def tf_message(self) -> bytes | None:
        """/tf CDR bytes, or None when nothing is known yet."""
        ts = self.transforms()
        return tfmsg.encode(ts) if ts else None

    def static_transforms(self) -> list[tfmsg.Transform]:
        """The /tf_static transforms: odom -> terrain when a terrain is known."""
        if self.terrain is None:
            return []
        return [terrain_tf(self.terrain.x0, self.terrain.y0)]

    def tf_static_message(self) -> bytes | None:
        """/tf_static CDR bytes, or None (no terrain)."""
        ts = self.static_transforms()
        return tfmsg.encode(ts) if ts else None

    def description_message(self) -> bytes:
        """/robot_description CDR bytes (the URDF of the rover preset)."""
        return markers.serialize(markers.robot_description(rover_urdf(self.rover)))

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
        """/wheel_markers CDR bytes, or None until pose, joints and all four wrenches
        are known.  Raises FrameError / SceneError for a degenerate wheel state."""
        if self._pose is None or self._joints is None or any(f is None for f in self._forces):
            return None
        p = self._pose
        _, names, pos = self._joints
        q, delta, _spin = self.frames.joint_positions(names, pos)
        qq = (float(q[0]), float(q[1]))
        R = rotation_from_quaternion(*p.orientation)
        forces = np.stack([f for f in self._forces if f is not None])
        try:
            starts, ends, centres = contact_arrows(
                self.rover.geometry, self.rover.wheel.r, p.position, R, qq, delta, forces,
                self._normals, self.force_scale)
        except KinematicsError as exc:       # degenerate normal / collinear centres
            raise SceneError(str(exc)) from None
        slips: Sequence[float] | None = (None if self._slips is None
                                         else [float(s) for s in self._slips])
        return markers.serialize(markers.wheel_markers(starts, ends, centres, slips,
                                                       p.stamp_ns))
