"""Constructed GNSS tracks with corners and turns (issue 29 item 6).

A rover drives a path made of straight legs and circular turns at ~0.9 m/s for
5-10 minutes; an SBAS-grade receiver gives NavSatFix at 2.5 Hz with 0.8 m of white
noise per horizontal axis plus a slow wander (Gauss-Markov, 0.5 m, 30 s).  The
paths (:data:`TRACKS`):

* ``square``: a 40 m square, corners of 1 m radius, driven round twice;
* ``square_stops``: a 35 m square whose corners are turned on the spot: the rover
  slows to rest at each corner, turns in place, drives on;
* ``lawnmower``: 30 m lanes joined by U-turns of 2 m radius;
* ``arcs``: arcs of 6 m radius turning left and right (S-curves, 90-180 deg each)
  between short straights;
* ``zigzag``: 20 m legs at 120 deg turns of 1 m radius;
* ``straight``: one straight line and back after a U-turn (the easy case).

The speed is 0.9 (1 + 0.1 sin(2 pi t / 45 s)) m/s, slowed to 0.5 m/s through turns
of under 2 m radius.  :func:`fixes` gives the fixes and the true path length.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

RATE, SIGMA, WANDER, WANDER_TAU = 2.5, 0.8, 0.5, 30.0
LAT0, LON0 = 45.0, 7.0
V = 0.9

Segment = tuple[str, float, float]      # ("line", length, 0) | ("turn", radius, angle)


def _square(side: float, radius: float, laps: int) -> list[Segment]:
    leg = side - 2 * radius
    return [s for _ in range(4 * laps) for s in (("line", leg, 0.0),
                                                 ("turn", radius, math.pi / 2))]


def _lawnmower(lane: float, radius: float, lanes: int) -> list[Segment]:
    out: list[Segment] = []
    for k in range(lanes):
        out += [("line", lane, 0.0), ("turn", radius, math.pi * (1 if k % 2 == 0 else -1))]
    return out


def _arcs() -> list[Segment]:
    out: list[Segment] = []
    for k in range(12):
        ang = math.radians(90 + 30 * (k % 4))
        out += [("line", 8.0, 0.0), ("turn", 6.0, ang * (1 if k % 2 == 0 else -1))]
    return out


def _zigzag(leg: float, legs: int) -> list[Segment]:
    out: list[Segment] = []
    for k in range(legs):
        out += [("line", leg, 0.0), ("turn", 1.0, math.radians(120) * (1 if k % 2 else -1))]
    return out


TRACKS: dict[str, Callable[[], list[Segment]]] = {
    "square": lambda: _square(40.0, 1.0, 2),
    "square_stops": lambda: _square(35.0, 0.0, 2),
    "lawnmower": lambda: _lawnmower(30.0, 2.0, 10),
    "arcs": _arcs,
    "zigzag": lambda: _zigzag(20.0, 16),
    "straight": lambda: [("line", 150.0, 0.0), ("turn", 2.0, math.pi), ("line", 150.0, 0.0)],
}


def path(name: str, step: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    """(s, xy): arc length [m] and points (m, 2) [m] every ``step`` [m] along the path;
    a turn of radius 0 is a turn on the spot (a vertex)."""
    x, y, yaw = 0.0, 0.0, 0.0
    pts = [(x, y)]
    for kind, a, b in TRACKS[name]():
        if kind == "line":
            n = max(1, round(a / step))
            for _ in range(n):
                x += a / n * math.cos(yaw)
                y += a / n * math.sin(yaw)
                pts.append((x, y))
        elif a == 0.0:
            yaw += b
        else:
            n = max(1, round(a * abs(b) / step))
            for _ in range(n):
                yaw += b / n
                x += a * abs(b) / n * math.cos(yaw - b / n / 2)
                y += a * abs(b) / n * math.sin(yaw - b / n / 2)
                pts.append((x, y))
    xy = np.asarray(pts)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    return s, xy


def _speed_limit(name: str, s: np.ndarray) -> np.ndarray:
    """Speed cap along the path [m/s]: 0.5 m/s through turns under 2 m radius, 0 at a
    turn on the spot (the rover stops there), ramped over 1 m either side."""
    cap = np.full(s.size, np.inf)
    pos = 0.0
    for kind, a, b in TRACKS[name]():
        length = a if kind == "line" else a * abs(b)
        if kind == "turn" and a < 2.0:
            v_turn = 0.0 if a == 0.0 else 0.5
            d = np.maximum(np.maximum(pos - s, s - pos - length), 0.0)
            cap = np.minimum(cap, v_turn + np.sqrt(2 * 0.3 * d))   # 0.3 m/s^2
        pos += length
    return cap


@lru_cache(maxsize=8)
def drive(name: str, dt: float = 0.01) -> tuple[np.ndarray, np.ndarray, float]:
    """(t, xy (n, 2), length [m]): the path driven at the module's speed profile,
    sampled every ``dt`` [s]; at a turn on the spot the rover rests 3 s."""
    s, xy = path(name)
    cap = _speed_limit(name, s)
    t_out, p_out = [0.0], [xy[0]]
    pos, t = 0.0, 0.0
    stopped_at = -1.0
    while pos < s[-1]:
        v_free = V * (1.0 + 0.1 * math.sin(2 * math.pi * t / 45.0))
        c = float(np.interp(pos, s, cap))
        v = min(v_free, max(c, 0.02))
        if c < 0.05 and stopped_at < 0.0:
            stopped_at = t
        if stopped_at >= 0.0 and t - stopped_at < 3.0:
            v = 0.0
        elif stopped_at >= 0.0 and c > 0.3:
            stopped_at = -1.0
        pos = min(pos + v * dt, float(s[-1]))
        t += dt
        t_out.append(t)
        p_out.append(np.array([np.interp(pos, s, xy[:, 0]), np.interp(pos, s, xy[:, 1])]))
    return np.asarray(t_out), np.asarray(p_out), float(s[-1])


def _wander(rng: np.random.Generator, n: int) -> np.ndarray:
    a = math.exp(-1.0 / (RATE * WANDER_TAU))
    e = np.zeros((n, 2))
    e[0] = rng.normal(0.0, WANDER, 2)
    w = rng.normal(0.0, WANDER * math.sqrt(1 - a * a), (n, 2))
    for i in range(1, n):
        e[i] = a * e[i - 1] + w[i]
    return e


def to_latlon(east: np.ndarray, north: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Latitude, longitude [deg] of small east, north offsets [m] about (LAT0, LON0),
    by the local radii of curvature of WGS84."""
    e2 = (1 / 298.257223563) * (2 - 1 / 298.257223563)
    sl = math.sin(math.radians(LAT0))
    rn = 6378137.0 / math.sqrt(1 - e2 * sl * sl)
    rm = rn * (1 - e2) / (1 - e2 * sl * sl)
    return (LAT0 + np.degrees(north / rm),
            LON0 + np.degrees(east / (rn * math.cos(math.radians(LAT0)))))


def fixes(name: str, seed: int = 1, wander: bool = True
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float]:
    """(t [s], lat, lon [deg], true length [m] from the first to the last fix,
    duration [s]) of the track's fixes: white noise SIGMA per axis, plus the wander
    when ``wander``."""
    rng = np.random.default_rng(seed)
    tg, xy, _ = drive(name)
    t = np.arange(0.0, float(tg[-1]), 1.0 / RATE)
    e = rng.normal(0.0, SIGMA, (t.size, 2))
    if wander:
        e += _wander(rng, t.size)
    east = np.interp(t, tg, xy[:, 0]) + e[:, 0]
    north = np.interp(t, tg, xy[:, 1]) + e[:, 1]
    lat, lon = to_latlon(east, north)
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    length = float(np.interp(t[-1], tg, along) - np.interp(t[0], tg, along))
    return t, lat, lon, length, float(tg[-1])


def header_msg(ts: Any, stamp: float, frame: str) -> object:
    """A std_msgs Header of ``ts`` (a rosbags typestore) at ``stamp`` [s] in ``frame``."""
    Ty = ts.types
    sec = math.floor(stamp)
    return Ty["std_msgs/msg/Header"](stamp=Ty["builtin_interfaces/msg/Time"](
        sec=sec, nanosec=min(round((stamp - sec) * 1e9), 999_999_999)), frame_id=frame)


def odometry_cdr(ts: Any, stamp: float, x: float, y: float, speed: float) -> bytes:
    """A planar nav_msgs/Odometry at ``stamp`` [s], heading +x: position (``x``, ``y``)
    [m], forward speed ``speed`` [m/s], as CDR bytes of ``ts``."""
    Ty = ts.types
    V3 = Ty["geometry_msgs/msg/Vector3"]
    m = Ty["nav_msgs/msg/Odometry"](
        header=header_msg(ts, stamp, "odom"), child_frame_id="base_link",
        pose=Ty["geometry_msgs/msg/PoseWithCovariance"](
            pose=Ty["geometry_msgs/msg/Pose"](
                position=Ty["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
                orientation=Ty["geometry_msgs/msg/Quaternion"](x=0, y=0, z=0, w=1)),
            covariance=np.zeros(36)),
        twist=Ty["geometry_msgs/msg/TwistWithCovariance"](
            twist=Ty["geometry_msgs/msg/Twist"](linear=V3(x=speed, y=0, z=0),
                                                angular=V3(x=0, y=0, z=0)),
            covariance=np.zeros(36)))
    return bytes(ts.serialize_cdr(m, "nav_msgs/msg/Odometry"))


def write_bag(path: Path, name: str, seed: int = 1) -> float:
    """The track as ``path`` (an .mcap file, the project's writer): ``/fix``
    (NavSatFix, covariance unknown: the noise is measured) and the wheel odometry
    ``/odom`` at 20 Hz on the true path (its speed); returns the true length [m]."""
    from rosbags.typesys import Stores, get_typestore

    from slipctl.bag.container.writer import BagWriter

    ts = get_typestore(Stores.ROS2_JAZZY)
    Ty = ts.types
    t, lat, lon, length, _ = fixes(name, seed)
    tg, xy, _ = drive(name)
    t0 = 1_700_000_000.0

    msgs: list[tuple[float, str, bytes]] = []
    for k in range(t.size):
        m = Ty["sensor_msgs/msg/NavSatFix"](
            header=header_msg(ts, t0 + t[k], "gps"),
            status=Ty["sensor_msgs/msg/NavSatStatus"](status=1, service=1),
            latitude=lat[k], longitude=lon[k], altitude=200.0,
            position_covariance=np.zeros(9), position_covariance_type=0)
        msgs.append((t0 + t[k], "/fix", bytes(ts.serialize_cdr(m, "sensor_msgs/msg/NavSatFix"))))
    to = np.arange(0.0, float(tg[-1]), 0.05)
    ox, oy = np.interp(to, tg, xy[:, 0]), np.interp(to, tg, xy[:, 1])
    speed = np.hypot(np.gradient(ox, to), np.gradient(oy, to))
    for k in range(to.size):
        msgs.append((t0 + to[k], "/odom", odometry_cdr(ts, t0 + to[k], ox[k], oy[k], speed[k])))
    msgs.sort(key=lambda e: e[0])
    with BagWriter(path) as w:
        w.add_topic("/fix", "sensor_msgs/msg/NavSatFix")
        w.add_topic("/odom", "nav_msgs/msg/Odometry")
        for when, topic, data in msgs:
            w.write(topic, data, round(when * 1e9))
    return length
