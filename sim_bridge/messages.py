"""SimState -> ROS messages: the driver topics and the sim-only truth (no rclpy).

Pure conversions from a :class:`sim_bridge.state.SimState` to standard message
types, plus :class:`OdomNoise`, the optional visual-odometry error model of
``/odom``.  The topics published every period (``/clock``, ``/joint_states``,
``/odom`` and the per-wheel truth arrays) are written straight to their CDR bytes
(:mod:`slipctl.ros.cdr`: a publisher sends bytes as they are, where a message object
costs a field-by-field conversion first); the others are message objects, each
builder taking an optional ``out`` message to fill in place (the node reuses one
message object per topic: ``publish`` serializes at call time, so refilling it
next period is safe).  Every stamped builder takes the period's stamp (shared by all
its messages).

Frames (REP 105): ``odom`` (the simulator's world frame, z up) and ``base_link``
(the URDF base frame, rocker-pivot midpoint).  Stamps are simulation time.
Covariances are the variances of the noise added (all zero: exact simulator
truth).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from numpy.typing import NDArray
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64

from sim_bridge.state import SimState
from slipctl.core import stamps
from slipctl.core.kinematics.rotations import rotation_from_quaternion
from slipctl.ros import cdr

FloatArray = NDArray[np.float64]

ODOM_FRAME = "odom"
BASE_FRAME = "base_link"
IMU_FRAME = "base_link"
_ZERO_COV = np.zeros(36)
_ZERO_COV.setflags(write=False)
_ZERO_COV_BYTES = cdr.f64_bytes(_ZERO_COV)


def sim_stamp_ns(t: float) -> int:
    """Simulation time ``t`` [s] in whole nanoseconds (rounded), as stamps carry it."""
    return stamps.ns_from_seconds(t)


def sim_stamp(t: float) -> Time:
    """builtin_interfaces/Time of simulation time ``t`` [s] (rounded to 1 ns)."""
    sec, nanosec = stamps.from_ns(sim_stamp_ns(t))
    return Time(sec=sec, nanosec=nanosec)


def _stamp_ns_of(state: SimState, stamp_ns: int | None) -> int:
    return sim_stamp_ns(state.time) if stamp_ns is None else stamp_ns


def clock(state: SimState, stamp_ns: int | None = None) -> bytes:
    """rosgraph_msgs/Clock (serialized) at the state's time (``stamp_ns``: its
    precomputed stamp [ns])."""
    return cdr.clock_bytes(_stamp_ns_of(state, stamp_ns))


def joint_states(state: SimState, stamp_ns: int | None = None) -> bytes:
    """sensor_msgs/JointState (serialized) of all joints (rockers, steering, wheels):
    position [rad], velocity [rad/s], effort [N*m], stamped with simulation time."""
    return cdr.joint_state_bytes(_stamp_ns_of(state, stamp_ns), "", state.joint_names,
                                 state.joint_position, state.joint_velocity,
                                 state.joint_effort)


def imu(state: SimState, out: Imu | None = None, frame_id: str = IMU_FRAME,
        stamp: Time | None = None) -> Imu:
    """sensor_msgs/Imu at base_link: orientation in odom [-], angular velocity [rad/s]
    and specific force [m/s^2] in base_link axes (exact: covariances zero)."""
    msg = out or Imu()
    msg.header.stamp = stamp or sim_stamp(state.time)
    msg.header.frame_id = frame_id
    q, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
    q.x, q.y, q.z, q.w = state.orientation.tolist()
    w.x, w.y, w.z = state.imu_angular_velocity.tolist()
    a.x, a.y, a.z = state.imu_linear_acceleration.tolist()
    return msg


@dataclass(frozen=True)
class OdomReading:
    """What ``/odom`` reports: the truth plus the odometry error of :class:`OdomNoise`.

    Attributes
    ----------
    position : base_link origin in odom [m].
    orientation : base_link orientation in odom, x, y, z, w [-] (exact).
    v_body : linear velocity in base_link [m/s].
    w_body : angular velocity in base_link [rad/s].
    pose_covariance, twist_covariance : row-major 6 x 6 (x, y, z, roll, pitch, yaw)
        variances of the added error [m^2, rad^2; (m/s)^2, (rad/s)^2].
    """

    position: FloatArray
    orientation: FloatArray
    v_body: FloatArray
    w_body: FloatArray
    pose_covariance: FloatArray
    twist_covariance: FloatArray


class OdomNoise:
    """Visual-odometry-like error on the simulator's odometry.

    Each sample adds independent Gaussian noise to the body twist (standard
    deviations ``sigma_v`` [m/s] per linear axis, ``sigma_w`` [rad/s] per angular
    axis), and the position drifts by the integral of the linear-velocity noise:
    ``drift_k = drift_{k-1} + R_k @ n_v,k * dt`` (``R_k`` base_link -> odom,
    ``dt`` the sample period [s]), a random walk whose per-axis variance after
    ``k`` samples is ``k * sigma_v**2 * dt**2``.  The orientation is reported
    exact.  The generator is ``numpy.random.default_rng(seed)``: the same seed
    and sample sequence give the same errors.  With both deviations zero no
    random numbers are drawn and the reading is the truth.
    """

    def __init__(self, sigma_v: float = 0.0, sigma_w: float = 0.0, seed: int = 0) -> None:
        self._rng = np.random.default_rng(int(seed))
        self._drift = np.zeros(3)
        self._drift_var = 0.0
        self.sigma_v = 0.0
        self.sigma_w = 0.0
        self.set_levels(sigma_v, sigma_w)

    def set_levels(self, sigma_v: float, sigma_w: float) -> None:
        """New standard deviations [m/s], [rad/s] (>= 0); the drift so far is kept."""
        for name, v in (("sigma_v", sigma_v), ("sigma_w", sigma_w)):
            if not (np.isfinite(v) and v >= 0.0):
                raise ValueError(f"odometry noise {name} = {v!r} must be finite and >= 0")
        self.sigma_v, self.sigma_w = float(sigma_v), float(sigma_w)

    @property
    def active(self) -> bool:
        """Whether readings differ from the truth (noise on, or drift accumulated)."""
        return self.sigma_v > 0.0 or self.sigma_w > 0.0 or self._drift_var > 0.0

    @property
    def drift(self) -> FloatArray:
        """Accumulated position error in odom [m]."""
        return self._drift.copy()

    def reading(self, state: SimState, dt: float) -> OdomReading:
        """The odometry reported for ``state``, ``dt`` [s] after the previous sample."""
        v = np.asarray(state.linear_velocity_body, dtype=float)
        w = np.asarray(state.angular_velocity_body, dtype=float)
        sv, sw = self.sigma_v, self.sigma_w
        if sv > 0.0 or sw > 0.0:
            n = self._rng.standard_normal(6)
            n_v, n_w = sv * n[:3], sw * n[3:]
            v = v + n_v
            w = w + n_w
            self._drift += rotation_from_quaternion(*state.orientation) @ n_v * dt
            self._drift_var += sv * sv * dt * dt
        if self._drift_var == 0.0 and sv == 0.0 and sw == 0.0:
            pose_cov = twist_cov = _ZERO_COV
        else:
            pose_cov = np.zeros(36)
            pose_cov[[0, 7, 14]] = self._drift_var
            twist_cov = np.zeros(36)
            twist_cov[[0, 7, 14]] = sv * sv
            twist_cov[[21, 28, 35]] = sw * sw
        return OdomReading(position=np.asarray(state.position, dtype=float) + self._drift,
                           orientation=np.asarray(state.orientation, dtype=float),
                           v_body=v, w_body=w, pose_covariance=pose_cov,
                           twist_covariance=twist_cov)

def exact_reading(state: SimState) -> OdomReading:
    """The odometry truth of ``state`` (zero covariances)."""
    return OdomReading(position=np.asarray(state.position, dtype=float),
                       orientation=np.asarray(state.orientation, dtype=float),
                       v_body=np.asarray(state.linear_velocity_body, dtype=float),
                       w_body=np.asarray(state.angular_velocity_body, dtype=float),
                       pose_covariance=_ZERO_COV, twist_covariance=_ZERO_COV)


def odometry(state: SimState, reading: OdomReading | None = None,
             stamp_ns: int | None = None) -> bytes:
    """nav_msgs/Odometry (serialized): pose in ``odom`` [m, -], twist in ``base_link``
    [m/s, rad/s] (REP 105), from ``reading`` (default: the exact truth of ``state``)."""
    if reading is None:
        pos, quat = state.position, state.orientation
        v, w = state.linear_velocity_body, state.angular_velocity_body
        pose_cov = twist_cov = _ZERO_COV_BYTES
    else:
        pos, quat, v, w = reading.position, reading.orientation, reading.v_body, reading.w_body
        pose_cov = (_ZERO_COV_BYTES if reading.pose_covariance is _ZERO_COV
                    else cdr.f64_bytes(reading.pose_covariance))
        twist_cov = (_ZERO_COV_BYTES if reading.twist_covariance is _ZERO_COV
                     else cdr.f64_bytes(reading.twist_covariance))
    return cdr.odometry_bytes(_stamp_ns_of(state, stamp_ns), ODOM_FRAME, BASE_FRAME,
                              (*pos.tolist(), *quat.tolist()), pose_cov,
                              (*v.tolist(), *w.tolist()), twist_cov)


def wheel_array(values: FloatArray | Sequence[float]) -> bytes:
    """Float64MultiArray (serialized) of one value per wheel (wheel order), 1-D layout
    labelled wheel."""
    n = len(values)
    return cdr.float64_multi_array_bytes((("wheel", n, n),), values)


def contact_normals(state: SimState) -> bytes:
    """The wheels' terrain normals [-] in odom as an n x 3 Float64MultiArray
    (serialized), row-major (rows the wheels labelled ``wheel``, columns ``x,y,z``)."""
    n = len(state.wheels.contact_normal)
    return cdr.float64_multi_array_bytes((("wheel", n, 3 * n), ("x,y,z", 3, 3)),
                                         state.wheels.contact_normal)


def wheel_wrench(state: SimState, wheel: int, frame_id: str,
                 out: WrenchStamped | None = None,
                 stamp: Time | None = None) -> WrenchStamped:
    """geometry_msgs/WrenchStamped of wheel ``wheel`` (0-based): the wheel-soil force [N]
    and torque [N*m] applied at the wheel centre, in the wheel-terrain frame
    (x forward, y lateral, z terrain normal), ``frame_id`` naming the wheel link."""
    msg = out or WrenchStamped()
    msg.header.stamp = stamp or sim_stamp(state.time)
    msg.header.frame_id = frame_id
    w = state.wheels.wrench[wheel]
    f, t = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = w.tolist()
    return msg


def effective_work(state: SimState, out: Float64 | None = None) -> Float64:
    """std_msgs/Float64: cumulative wheel-motor work sum T_i*omega_i dt [J]."""
    msg = out or Float64()
    msg.data = float(state.effective_work)
    return msg


__all__ = ["BASE_FRAME", "IMU_FRAME", "ODOM_FRAME", "OdomNoise", "OdomReading", "clock",
           "contact_normals", "effective_work", "exact_reading", "imu", "joint_states",
           "odometry", "sim_stamp", "sim_stamp_ns", "wheel_array", "wheel_wrench"]
