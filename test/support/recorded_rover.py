"""Our rover recorded as a real one is: the bag the live-against-offline test replays.

El-Dorado II (the live estimator's rover: its joint names and geometry) drives a
weaving path (curvature 0.6 sin(2 pi t / 9) 1/m, radius >= 1.67 m, far more than
its half track 0.22 m) at 0.15 (1 + 0.25 sin(2 pi t / 5)) m/s, after and before
1.5 s at rest, speed ramped in and out.  Each wheel slips by a constant
``SLIPS[i]``: ``r_s * omega_i = v_lon,i / (1 - s_i)`` (Eq. 3, driving),
``v_lon,i = v - omega_z * y_i`` (heading along the body x axis, steering at 0).
Recorded as a real rover's drivers record it (the shape of test/foreign.py):

* ``/wheel_states`` JointState: motor rpm through a 25:1 gear, ~50 Hz with
  jittered stamps, 0.3 rpm noise, no efforts; steering and rocker joints at 0;
* ``/robot/pose`` PoseStamped from motion capture, on the encoders' clock, with
  the timing of a real 169 Hz OptiTrack stream (:func:`test.support.jitter.recorded_times`:
  jitter, late and bunched stamps, bursts, gaps, repeated and swapped samples),
  0.5 mm / 2 mrad noise, two single-sample outliers, a burst of four and one
  persistent 0.3 m jump (the tracker re-initialised).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from slipctl.core.rover.rover_file import default_rover
from test.support.jitter import recorded_times

ROVER = default_rover()
SLIPS = np.array([0.05, 0.12, 0.08, 0.20])
GEAR = 25.0
T0 = 1_650_000_000.0            # epoch of the recording [s]
REST, RAMP, DURATION = 1.5, 1.5, 16.0
POSE_TOPIC, JOINT_TOPIC = "/robot/pose", "/wheel_states"


def _truth() -> dict[str, np.ndarray]:
    """Speed, yaw rate, yaw and position on a dense grid (2 kHz) [SI]."""
    t = np.linspace(0.0, DURATION, int(DURATION * 2000) + 1)
    move = DURATION - 2 * REST
    tm = np.clip(t - REST, 0.0, move)
    shape = np.clip(np.minimum(tm, move - tm) / RAMP, 0.0, 1.0)
    shape = 0.5 - 0.5 * np.cos(math.pi * shape)
    v = 0.15 * shape * (1.0 + 0.25 * np.sin(2 * math.pi * tm / 5.0))
    wz = v * 0.6 * np.sin(2 * math.pi * tm / 9.0)

    def cumint(y: np.ndarray) -> np.ndarray:
        return np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))])

    yaw = cumint(wz)
    return {"t": t, "v": v, "wz": wz, "yaw": yaw, "x": cumint(v * np.cos(yaw)),
            "y": cumint(v * np.sin(yaw))}


def _at(tr: dict[str, np.ndarray], t: np.ndarray) -> dict[str, np.ndarray]:
    return {k: np.interp(t, tr["t"], tr[k]) for k in tr if k != "t"}


def write_recorded_bag(folder: Path, seed: int = 5) -> dict[str, int]:
    """Write the run with rosbags (a rosbag2 MCAP bag directory); returns topic counts."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    rng = np.random.default_rng(seed)
    tr = _truth()

    def header(stamp: float, frame: str) -> object:
        sec = math.floor(stamp)
        return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
            sec=sec, nanosec=round((stamp - sec) * 1e9) % 1_000_000_000), frame_id=frame)

    msgs: list[tuple[float, object, bytes]] = []
    with Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c_js = w.add_connection(JOINT_TOPIC, "sensor_msgs/msg/JointState", typestore=ts)
        grid = np.arange(0.0, DURATION, 0.02)
        te = np.sort(np.clip(grid + rng.uniform(-0.002, 0.002, grid.size), 0.0, DURATION))
        st = _at(tr, te)
        y = ROVER.positions[:, 1]
        v_lon = st["v"][:, None] - st["wz"][:, None] * y[None, :]
        omega = v_lon / (ROVER.wheel.r_s * (1.0 - SLIPS[None, :]))
        rpm = omega * 60.0 / (2 * math.pi) * GEAR + rng.normal(0.0, 0.3, omega.shape)
        names = [*ROVER.wheel_joints, *ROVER.steering_joints, *ROVER.roles.passive_joints]
        for stamp, row in zip(te, rpm, strict=True):
            m = T["sensor_msgs/msg/JointState"](
                header=header(T0 + stamp, ""), name=names, position=np.zeros(10),
                velocity=np.concatenate([row, np.zeros(6)]), effort=np.zeros(0))
            msgs.append((T0 + stamp + 0.001, c_js,
                         ts.serialize_cdr(m, "sensor_msgs/msg/JointState")))
        c_mc = w.add_connection(POSE_TOPIC, "geometry_msgs/msg/PoseStamped", typestore=ts)
        true, stamp_m = recorded_times(DURATION, rng)
        true = np.clip(true, 0.0, DURATION)
        sm = _at(tr, true)
        n = true.size
        p = np.stack([sm["x"], sm["y"], np.full(n, 0.2)], axis=1) + rng.normal(0, 5e-4, (n, 3))
        yaw, roll = sm["yaw"] + rng.normal(0, 2e-3, n), rng.normal(0, 2e-3, n)
        q = np.stack([np.sin(roll / 2) * np.cos(yaw / 2), np.sin(roll / 2) * np.sin(yaw / 2),
                      np.cos(roll / 2) * np.sin(yaw / 2), np.cos(roll / 2) * np.cos(yaw / 2)],
                     axis=1)
        for k, d in ((n // 5, 0.25), (2 * n // 5, 0.2)):
            p[k] += [d, -d, 0.05]
        p[n // 2:n // 2 + 4] += [0.0, 0.15, 0.0]
        p[3 * n // 4:] += [0.3, 0.0, 0.0]          # persistent jump
        # received 5 ms after the stamp, in the recorded order
        recv = np.maximum.accumulate(stamp_m + 0.005) + np.arange(n) * 1e-9
        P, Q, Pose = (T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Quaternion"],
                      T["geometry_msgs/msg/Pose"])
        for s, r, pp, qq in zip(stamp_m, recv, p, q, strict=True):
            m = T["geometry_msgs/msg/PoseStamped"](
                header=header(T0 + s, "world"),
                pose=Pose(position=P(x=pp[0], y=pp[1], z=pp[2]),
                          orientation=Q(x=qq[0], y=qq[1], z=qq[2], w=qq[3])))
            msgs.append((T0 + r, c_mc, ts.serialize_cdr(m, "geometry_msgs/msg/PoseStamped")))
        msgs.sort(key=lambda x: x[0])
        for when, conn, data in msgs:
            w.write(conn, round(when * 1e9), data)
    return {JOINT_TOPIC: int(te.size), POSE_TOPIC: int(n)}
