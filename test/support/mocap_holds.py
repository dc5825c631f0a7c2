"""Motion capture that holds its last pose, as the real trackers of issue 29 do.

The constructed mecanum run of :mod:`test.support.mecanum` (encoders at 49 Hz, poses
at ~169 Hz with the recorded jitter of :mod:`test.support.jitter`), driven
``SCALE`` = 1.6 times faster (up to 0.56 m/s, so that a 150 ms hold ends in an
8 cm catch-up), with the pattern of the real recordings on top:

* **holds**: from a random moment, for 30-150 ms, every sample repeats the pose
  of the last sample before it, bit for bit, with its own fresh stamp (the
  stream keeps its rate);
* **catch-up**: the first sample after the hold is the current pose: the track
  steps by the distance travelled during the hold (``v * H``, up to 8 cm);
* holds placed at random, not overlapping, until they cover ``fraction`` of the
  run's time (1-5 % on the real recordings).

:func:`write_bag` writes the run as an MCAP bag with the project's own writer
(:class:`slipctl.bag.container.writer.BagWriter`; the CDR bytes from rosbags'
serializer): what ``slipctl bag slip`` reads.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from test.support import mecanum

SCALE = 1.6
MIN_HOLD, MAX_HOLD = 0.03, 0.15      # [s]
POSE_TOPIC, JOINT_TOPIC = "/optitrack/pose", "/wheel_states"


def hold_intervals(t0: float, t1: float, fraction: float, rng: np.random.Generator
                   ) -> list[tuple[float, float]]:
    """Non-overlapping (start, end) [s] of holds of 30-150 ms within [t0, t1] covering
    ``fraction`` of it (within one hold)."""
    goal = fraction * (t1 - t0)
    out: list[tuple[float, float]] = []
    covered = 0.0
    tries = 0
    while covered < goal and tries < 100_000:
        tries += 1
        h = float(rng.uniform(MIN_HOLD, MAX_HOLD))
        a = float(rng.uniform(t0 + 0.1, t1 - 0.1 - h))
        if any(a < e + 0.05 and a + h > s - 0.05 for s, e in out):
            continue
        out.append((a, a + h))
        covered += h
    return sorted(out)


def apply_holds(stamps: np.ndarray, p: np.ndarray, q: np.ndarray,
                intervals: list[tuple[float, float]]) -> tuple[np.ndarray, np.ndarray, int]:
    """(positions, quaternions, held samples): every sample stamped inside a hold
    carries the pose of the last sample stamped before the hold (exact copies)."""
    p, q = p.copy(), q.copy()
    order = np.argsort(stamps, kind="stable")
    ts = stamps[order]
    n_held = 0
    for a, b in intervals:
        i0 = int(np.searchsorted(ts, a, side="right")) - 1     # the last pose solved
        i1 = int(np.searchsorted(ts, b, side="right"))
        if i0 < 0 or i1 <= i0 + 1:
            continue
        src = order[i0]
        idx = order[i0 + 1:i1]
        p[idx] = p[src]
        q[idx] = q[src]
        n_held += idx.size
    return p, q, n_held


def sparse_solutions(stamps: np.ndarray, p: np.ndarray, q: np.ndarray, every: int
                 ) -> tuple[np.ndarray, np.ndarray, int]:
    """(positions, quaternions, held samples) of a tracker that solves one pose in
    ``every`` (stamp order) and repeats it in between: held (every - 1) / every."""
    p, q = p.copy(), q.copy()
    order = np.argsort(stamps, kind="stable")
    src = order[(np.arange(order.size) // every) * every]
    p[order], q[order] = p[src], q[src]
    return p, q, int(np.sum(src != order))


def run(seed: int, fraction: float, duration: float = mecanum.DURATION,
        solved_every: int = 1) -> dict[str, object]:
    """The run's arrays: encoder stamps and values, pose stamps (recorded order),
    positions, quaternions, the hold intervals and the held sample count.
    ``solved_every`` > 1: bad input, the tracker solves one pose in that many
    (:func:`sparse_solutions`) instead of the random holds."""
    rng = np.random.default_rng(seed)
    te, val = mecanum.encoders(rng, duration, SCALE)
    tm, p, q = mecanum.poses(rng, duration=duration, scale=SCALE)
    intervals = hold_intervals(float(tm.min()), float(tm.max()), fraction, rng)
    if solved_every > 1:
        intervals = []
        p, q, held = sparse_solutions(tm, p, q, solved_every)
    else:
        p, q, held = apply_holds(tm, p, q, intervals)
    return {"t_enc": te, "enc": val, "t_pose": tm, "p": p, "q": q,
            "intervals": intervals, "held": held}


def write_bag(path: Path, seed: int, fraction: float,
              duration: float = mecanum.DURATION, solved_every: int = 1
              ) -> dict[str, object]:
    """The run as ``path`` (an .mcap file): ``/wheel_states`` (JointState, motor
    rad/min through 5:1) and ``/optitrack/pose`` (PoseStamped in recorded order,
    received 2 ms after the stamp); returns :func:`run`'s arrays."""
    from rosbags.typesys import Stores, get_typestore

    from slipctl.bag.container.writer import BagWriter

    ts = get_typestore(Stores.ROS2_JAZZY)
    Ty = ts.types
    r = run(seed, fraction, duration, solved_every)

    def header(stamp: float, frame: str) -> object:
        sec = math.floor(stamp)
        return Ty["std_msgs/msg/Header"](stamp=Ty["builtin_interfaces/msg/Time"](
            sec=sec, nanosec=min(round((stamp - sec) * 1e9), 999_999_999)), frame_id=frame)

    msgs: list[tuple[float, str, bytes]] = []
    for stamp, row in zip(r["t_enc"], r["enc"], strict=True):  # type: ignore[call-overload]
        m = Ty["sensor_msgs/msg/JointState"](header=header(stamp, ""),
                                             name=list(mecanum.WHEELS),
                                             position=np.zeros(4),
                                             velocity=np.asarray(row, float),
                                             effort=np.zeros(0))
        msgs.append((stamp, JOINT_TOPIC, bytes(ts.serialize_cdr(
            m, "sensor_msgs/msg/JointState"))))
    P, Q = Ty["geometry_msgs/msg/Point"], Ty["geometry_msgs/msg/Quaternion"]
    arrival = 0.0
    for stamp, pp, qq in zip(r["t_pose"], r["p"], r["q"], strict=True):  # type: ignore[call-overload]
        m = Ty["geometry_msgs/msg/PoseStamped"](
            header=header(stamp, "world"), pose=Ty["geometry_msgs/msg/Pose"](
                position=P(x=pp[0], y=pp[1], z=pp[2]),
                orientation=Q(x=qq[0], y=qq[1], z=qq[2], w=qq[3])))
        arrival = max(arrival + 1e-6, stamp - mecanum.OFFSET + 0.002)
        msgs.append((arrival, POSE_TOPIC, bytes(ts.serialize_cdr(
            m, "geometry_msgs/msg/PoseStamped"))))
    msgs.sort(key=lambda e: e[0])
    with BagWriter(path) as w:
        w.add_topic(JOINT_TOPIC, "sensor_msgs/msg/JointState")
        w.add_topic(POSE_TOPIC, "geometry_msgs/msg/PoseStamped")
        for when, topic, data in msgs:
            w.write(topic, data, round(when * 1e9))
    return r
