"""A 4-wheel mecanum robot's run indoors, constructed with a real recording's timing.

Shaped after the recording of issue 21: encoders as a JointState at ~49 Hz in
motor rad/min through a 5:1 gear (``--wheel-speed-unit rad/s --gear-ratio 300``),
OptiTrack poses as PoseStamped at ~169 Hz with the timing of
:mod:`test.support.jitter`, the motion-capture clock ``OFFSET`` ahead of the
encoders', 59 s.  The robot drives forward, strafes, turns while driving and
drives diagonally-free curves (no wheel's driven speed stays near 0), at rest 2 s
at both ends.  Each wheel slips by ``SLIPS[i]`` along its driven direction:
``r_s omega_i = v_drive,i / (1 - s_i)``, ``v_drive,i = v_x,i + v_y,i / tan(gamma_i)``
(rollers at ``gamma_i`` to the axle, X layout).
"""

from __future__ import annotations

import math

import numpy as np

from slipctl.core.offline.description import RoverDescription, WheelDescription
from test.support.jitter import recorded_times

WHEELS = ("wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr")
POSITIONS = np.array([[0.20, 0.17, 0.0], [0.20, -0.17, 0.0], [-0.20, 0.17, 0.0],
                      [-0.20, -0.17, 0.0]])
GAMMA = np.array([-math.pi / 4, math.pi / 4, math.pi / 4, -math.pi / 4])
RADIUS = 0.0485
SLIPS = np.array([0.035, 0.042, 0.039, 0.046])
GEAR = 5.0 * 60.0            # motor rad/min through 5:1: wheel rad/s per recorded unit
OFFSET = -0.083              # motion-capture clock minus encoder clock [s]
DURATION = 59.0
T0 = 1_700_000_000.0


def description() -> RoverDescription:
    """The robot's description, mecanum wheels with their roller angles."""
    return RoverDescription("mecanum4", tuple(
        WheelDescription(n, tuple(float(v) for v in p), None, "mecanum", float(g))
        for n, p, g in zip(WHEELS, POSITIONS, GAMMA, strict=True)), RADIUS, RADIUS)


def _envelope(t: np.ndarray, duration: float, rest: float = 2.0, ramp: float = 1.5
              ) -> np.ndarray:
    x = np.clip(np.minimum(t - rest, duration - rest - t) / ramp, 0.0, 1.0)
    return 0.5 - 0.5 * np.cos(math.pi * x)


def twist(t: np.ndarray, duration: float = DURATION, scale: float = 1.0
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Body-frame (v_x, v_y [m/s], omega_z [rad/s]) at times ``t`` [s] since the start,
    every speed times ``scale``."""
    e = scale * _envelope(t, duration)
    vx = e * (0.25 + 0.08 * np.sin(2 * math.pi * t / 9.0))
    vy = e * 0.12 * np.sin(2 * math.pi * t / 23.0)
    wz = e * 0.35 * np.sin(2 * math.pi * t / 15.0)
    return vx, vy, wz


def _integrate(t: np.ndarray, duration: float, scale: float = 1.0
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World pose (x, y, yaw) on the dense grid ``t`` from the body twist."""
    vx, vy, wz = twist(t, duration, scale)
    dt = np.diff(t, prepend=t[0])
    yaw = np.cumsum(wz * dt)
    x = np.cumsum((vx * np.cos(yaw) - vy * np.sin(yaw)) * dt)
    y = np.cumsum((vx * np.sin(yaw) + vy * np.cos(yaw)) * dt)
    return x, y, yaw


def encoders(rng: np.random.Generator, duration: float = DURATION, scale: float = 1.0
             ) -> tuple[np.ndarray, np.ndarray]:
    """(stamps [s] on the encoder clock, recorded values (n, 4) in motor rad/min);
    ``scale``: of the speeds (:func:`twist`)."""
    t = np.arange(0.0, duration, 1 / 49.0)
    t = np.sort(np.clip(t + rng.uniform(-0.002, 0.002, t.size), 0.0, duration))
    vx, vy, wz = twist(t, duration, scale)
    vix = vx[:, None] - wz[:, None] * POSITIONS[None, :, 1]
    viy = vy[:, None] + wz[:, None] * POSITIONS[None, :, 0]
    v_drive = vix + viy / np.tan(GAMMA)[None, :]
    omega = v_drive / (RADIUS * (1.0 - SLIPS[None, :]))
    return T0 + t, omega * GEAR + rng.normal(0.0, 0.05 * GEAR, omega.shape)


def poses(rng: np.random.Generator, noise: float = 3e-4, duration: float = DURATION,
          scale: float = 1.0, **timing: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(stamps on the mocap clock in recorded order, positions (n, 3), quaternions (n, 4));
    ``scale``: of the speeds (:func:`twist`); ``timing``: the arguments of
    :func:`test.support.jitter.recorded_times`."""
    true, stamp = recorded_times(duration, rng, **timing)
    grid = np.linspace(0.0, duration, int(duration * 2000) + 1)
    x, y, yaw = _integrate(grid, duration, scale)
    px, py, pyaw = (np.interp(true, grid, a) for a in (x, y, yaw))
    p = np.stack([px, py, np.full(true.size, 0.05)], axis=1) + rng.normal(0.0, noise,
                                                                          (true.size, 3))
    yaw_n = pyaw + rng.normal(0.0, 1e-3, true.size)
    q = np.stack([0 * yaw_n, 0 * yaw_n, np.sin(yaw_n / 2), np.cos(yaw_n / 2)], axis=1)
    return T0 + OFFSET + stamp, p, q


def description_yaml() -> dict[str, object]:
    """The description as the documented YAML mapping (``rover_description:``)."""
    return {"rover_description": {
        "name": "mecanum4", "wheel_radius": RADIUS,
        "wheels": [{"joint": n, "position": [float(v) for v in p], "kind": "mecanum",
                    "roller_angle": float(g)}
                   for n, p, g in zip(WHEELS, POSITIONS, GAMMA, strict=True)]}}


def write_bag(folder: object, seed: int = 7) -> dict[str, int]:
    """The run as a rosbag2 MCAP bag (rosbags): ``/wheel_states`` (JointState, motor
    rad/min, empty efforts) and ``/optitrack/pose`` (PoseStamped, recorded in the
    jittered order, received 2 ms after the stamp); returns the message counts."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    Ty = ts.types
    rng = np.random.default_rng(seed)
    te, val = encoders(rng)
    tm, p, q = poses(rng)

    def header(stamp: float, frame: str) -> object:
        sec = math.floor(stamp)
        return Ty["std_msgs/msg/Header"](stamp=Ty["builtin_interfaces/msg/Time"](
            sec=sec, nanosec=min(round((stamp - sec) * 1e9), 999_999_999)), frame_id=frame)

    msgs: list[tuple[float, object, bytes]] = []
    with Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP) as w:  # type: ignore[arg-type]
        cj = w.add_connection("/wheel_states", "sensor_msgs/msg/JointState", typestore=ts)
        for stamp, row in zip(te, val, strict=True):
            m = Ty["sensor_msgs/msg/JointState"](header=header(stamp, ""), name=list(WHEELS),
                                                 position=np.zeros(4),
                                                 velocity=np.asarray(row, float),
                                                 effort=np.zeros(0))
            msgs.append((stamp, cj, ts.serialize_cdr(m, "sensor_msgs/msg/JointState")))
        cp = w.add_connection("/optitrack/pose", "geometry_msgs/msg/PoseStamped", typestore=ts)
        P, Q = Ty["geometry_msgs/msg/Point"], Ty["geometry_msgs/msg/Quaternion"]
        arrival = 0.0
        for stamp, pp, qq in zip(tm, p, q, strict=True):
            m = Ty["geometry_msgs/msg/PoseStamped"](
                header=header(stamp, "world"), pose=Ty["geometry_msgs/msg/Pose"](
                    position=P(x=pp[0], y=pp[1], z=pp[2]),
                    orientation=Q(x=qq[0], y=qq[1], z=qq[2], w=qq[3])))
            arrival = max(arrival + 1e-6, stamp - OFFSET + 0.002)   # in recorded order
            msgs.append((arrival, cp, ts.serialize_cdr(m, "geometry_msgs/msg/PoseStamped")))
        msgs.sort(key=lambda e: e[0])
        for stamp, c, data in msgs:
            w.write(c, round(stamp * 1e9), data)  # type: ignore[arg-type]
    return {"/wheel_states": len(te), "/optitrack/pose": len(tm)}
