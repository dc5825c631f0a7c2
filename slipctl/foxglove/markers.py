"""visualization_msgs / std_msgs messages of the scene: terrain mesh, wheel arrows, URDF.

Standard ROS types only, so the same channels work live (the bridge serializes them
with rclpy) and in bags (``slipctl bag enrich``), in Foxglove, Lichtblick and RViz:

* the terrain: one ``visualization_msgs/msg/Marker`` TRIANGLE_LIST in frame
  ``terrain`` (:func:`terrain_marker`);
* per wheel an ARROW (contact force, odom) and a TEXT_VIEW_FACING above it (slip ratio)
  in one ``visualization_msgs/msg/MarkerArray`` (:func:`wheel_markers`);
* the robot description: ``std_msgs/msg/String`` with the URDF text.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point
from rclpy.serialization import serialize_message
from std_msgs.msg import ColorRGBA, String
from visualization_msgs.msg import Marker, MarkerArray

from slipctl.core.terrain.heightfield import Heightfield
from slipctl.foxglove.frames import ODOM_FRAME, TERRAIN_FRAME
from slipctl.foxglove.scene import terrain_triangles
from slipctl.ros.convert import time_from_ns

TERRAIN_NS = "terrain"
FORCE_NS = "wheel_force"
SLIP_NS = "wheel_slip"
#: Arrow colour (r, g, b, a) and slip text colour [-].
FORCE_COLOUR = (0.9, 0.2, 0.1, 1.0)
TEXT_COLOUR = (1.0, 1.0, 1.0, 1.0)
#: Text height [m] and its height above the wheel centre [m].
TEXT_SIZE = 0.06
TEXT_LIFT = 0.18


def stamp(ns: int) -> Time:
    """builtin_interfaces/Time of ``ns`` nanoseconds (:func:`slipctl.ros.convert.time_from_ns`)."""
    return time_from_ns(int(ns))


def _point(p: Sequence[float]) -> Point:
    return Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))


def terrain_marker(hf: Heightfield, step: float = 0.1, stamp_ns: int = 0) -> Marker:
    """The terrain as a TRIANGLE_LIST Marker in the ``terrain`` frame (see
    :func:`slipctl.foxglove.scene.terrain_triangles`); lifetime 0 (forever)."""
    points, colours = terrain_triangles(hf, step)
    m = Marker()
    m.header.stamp = stamp(stamp_ns)
    m.header.frame_id = TERRAIN_FRAME
    m.ns, m.id = TERRAIN_NS, 0
    m.type, m.action = Marker.TRIANGLE_LIST, Marker.ADD
    m.pose.orientation.w = 1.0
    m.scale.x = m.scale.y = m.scale.z = 1.0
    m.color = ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0)
    m.lifetime = Duration()
    m.frame_locked = True
    m.points = [Point(x=x, y=y, z=z) for x, y, z in points.tolist()]
    m.colors = [ColorRGBA(r=r, g=g, b=b, a=a) for r, g, b, a in colours.tolist()]
    return m


def wheel_markers(starts: np.ndarray, ends: np.ndarray, centres: np.ndarray,
                  slips: Sequence[float] | None, stamp_ns: int,
                  lifetime: float = 0.5) -> MarkerArray:
    """Arrows (contact forces, tail ``starts`` -> head ``ends`` [m], odom) and slip texts
    ``"s<i> +0.123"`` above the wheel ``centres`` [m]; no text when ``slips`` is None.

    ``lifetime`` [s]: markers vanish when no update follows (a stopped source).
    """
    out = MarkerArray()
    life = Duration(sec=int(lifetime), nanosec=int((lifetime % 1.0) * 1e9))
    for i in range(len(starts)):
        a = Marker()
        a.header.stamp = stamp(stamp_ns)
        a.header.frame_id = ODOM_FRAME
        a.ns, a.id = FORCE_NS, i + 1
        a.type, a.action = Marker.ARROW, Marker.ADD
        a.pose.orientation.w = 1.0
        a.points = [_point(starts[i]), _point(ends[i])]
        a.scale.x, a.scale.y, a.scale.z = 0.015, 0.03, 0.04   # shaft, head diameter, head
        a.color = ColorRGBA(r=FORCE_COLOUR[0], g=FORCE_COLOUR[1], b=FORCE_COLOUR[2],
                            a=FORCE_COLOUR[3])
        a.lifetime = life
        out.markers.append(a)
        if slips is None:
            continue
        s = float(slips[i])
        t = Marker()
        t.header = a.header
        t.ns, t.id = SLIP_NS, i + 1
        t.type, t.action = Marker.TEXT_VIEW_FACING, Marker.ADD
        t.pose.position = _point(centres[i])
        t.pose.position.z += TEXT_LIFT
        t.pose.orientation.w = 1.0
        t.scale.z = TEXT_SIZE
        t.color = ColorRGBA(r=TEXT_COLOUR[0], g=TEXT_COLOUR[1], b=TEXT_COLOUR[2],
                            a=TEXT_COLOUR[3])
        t.text = f"s{i + 1} {s:+.3f}" if math.isfinite(s) else f"s{i + 1} n/a"
        t.lifetime = life
        out.markers.append(t)
    return out


def robot_description(urdf: str) -> String:
    """std_msgs/String holding the URDF text."""
    return String(data=urdf)


def serialize(msg: object) -> bytes:
    """CDR bytes of an rclpy message (``rclpy.serialization.serialize_message``)."""
    return bytes(serialize_message(msg))
