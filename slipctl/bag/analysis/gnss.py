"""GNSS fixes (sensor_msgs/NavSatFix) as a bag's motion, and the odometry against them.

:func:`gnss_motion` decodes the fixes into :func:`slipctl.core.offline.gnss.motion_from_fixes`
(local tangent plane, fixes rejected by status and covariance, noise-aware
smoothing).  :func:`odometry_against_gnss`: with a wheel-odometry topic in the same
bag, its path length against the GNSS one over the same window, and the aggregate
slip that follows, ``1 - d_gnss / d_odometry`` (Eq. 3 over the run: the odometry
counts the wheels' circumferential travel).  A fix track gives no attitude, so
per-wheel slip is not computed from it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from slipctl.bag.container.reader import BagReader
from slipctl.bag.decoding.decode import Decoded, stamp_seconds
from slipctl.core.offline.gnss import GnssTrack, motion_from_fixes
from slipctl.core.offline.trajectory import Motion, motion_from_twists, path_length

NAVSATFIX = "sensor_msgs/msg/NavSatFix"
ODOMETRY = "nav_msgs/msg/Odometry"


def gnss_motion(t: np.ndarray, msgs: list[Decoded], topic: str) -> tuple[Motion, GnssTrack]:
    """The motion of decoded NavSatFix messages at times ``t`` [s]; TrajectoryError if
    too few fixes are usable."""
    lat = np.array([float(m["latitude"]) for m in msgs])
    lon = np.array([float(m["longitude"]) for m in msgs])
    alt = np.array([float(m["altitude"]) for m in msgs])
    status = np.array([int(m["status"]["status"]) for m in msgs])
    cov = np.array([list(m["position_covariance"]) for m in msgs], dtype=float)
    ctype = np.array([int(m["position_covariance_type"]) for m in msgs])
    return motion_from_fixes(t, lat, lon, alt, status, cov, ctype, source=topic)


def odometry_against_gnss(reader: BagReader, gnss: Motion, t_from: float, t_to: float
                          ) -> dict[str, Any] | None:
    """The first Odometry topic's path length against the GNSS one over
    [t_from, t_to] [s] (header stamps), and the aggregate slip; None without one."""
    topics = sorted(t for t, c in reader.topics().items() if reader.type_of(c) == ODOMETRY)
    if not topics:
        return None
    topic = topics[0]
    ts, p, v = [], [], []
    for _, m in reader.decoded([topic]):
        st = stamp_seconds(m)
        if not st:
            continue
        pos = m["pose"]["pose"]["position"]
        lin = m["twist"]["twist"]["linear"]
        ts.append(st)
        p.append([float(pos["x"]), float(pos["y"]), float(pos["z"])])
        v.append([float(lin["x"]), float(lin["y"]), float(lin["z"])])
    if len(ts) < 2:
        return None
    t = np.asarray(ts)
    order = np.argsort(t, kind="stable")
    keep = np.concatenate([[True], np.diff(t[order]) > 0])
    idx = order[keep]
    odo = motion_from_twists(t[idx], np.asarray(v)[idx], np.zeros((idx.size, 3)),
                             np.asarray(p)[idx], None, topic)
    a, b = max(t_from, float(odo.t[0])), min(t_to, float(odo.t[-1]))
    d_odo = path_length(odo, a, b)
    d_gnss = path_length(gnss, a, b)
    return {"odometry_topic": topic, "t_from_s": a, "t_to_s": b, "odometry_m": d_odo,
            "gnss_m": d_gnss,
            "aggregate_slip": 1.0 - d_gnss / d_odo if d_odo > 0 else None,
            "meaning": "1 - GNSS distance / odometry distance (Eq. 3 over the window)"}
