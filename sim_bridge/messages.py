"""SimState -> ROS messages: the driver topics and the sim-only truth (no rclpy).

Pure conversions from a :class:`sim_bridge.state.SimState` to standard message
types, plus :class:`OdomNoise`, the optional visual-odometry error model of
``/odom``.  Every builder takes an optional ``out`` message and fills it in
place (the node reuses one message object per topic: ``publish`` serializes
at call time, so refilling it next period is safe), or builds a new one, and an
optional ``stamp`` (the period's Time, shared by all its messages).

Frames (REP 105): ``odom`` (the simulator's world frame, z up) and ``base_link``
(the URDF base frame, rocker-pivot midpoint).  Stamps are simulation time.
Covariances are the variances of the noise added (all zero: exact simulator
truth).
"""

from __future__ import annotations

import array
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from numpy.typing import NDArray
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

from sim_bridge.state import SimState
from slipctl.core import stamps
from slipctl.core.kinematics.rotations import rotation_from_quaternion

FloatArray = NDArray[np.float64]

ODOM_FRAME = "odom"
BASE_FRAME = "base_link"
IMU_FRAME = "base_link"
_ZERO_COV = np.zeros(36)
_ZERO_COV.setflags(write=False)


def sim_stamp_ns(t: float) -> int:
    """Simulation time ``t`` [s] in whole nanoseconds (rounded), as stamps carry it."""
    return stamps.ns_from_seconds(t)


def sim_stamp(t: float) -> Time:
    """builtin_interfaces/Time of simulation time ``t`` [s] (rounded to 1 ns)."""
    sec, nanosec = stamps.from_ns(sim_stamp_ns(t))
    return Time(sec=sec, nanosec=nanosec)


def _doubles(values: FloatArray | Sequence[float]) -> array.array[float]:
    return array.array("d", np.asarray(values, dtype=float).ravel().tobytes())


def clock(state: SimState, out: Clock | None = None, stamp: Time | None = None) -> Clock:
    """rosgraph_msgs/Clock at the state's time (``stamp``: its precomputed Time)."""
    msg = out or Clock()
    msg.clock = stamp or sim_stamp(state.time)
    return msg


def joint_states(state: SimState, out: JointState | None = None,
                 stamp: Time | None = None) -> JointState:
    """sensor_msgs/JointState of all joints (rockers, steering, wheels): position [rad],
    velocity [rad/s], effort [N*m], stamped with simulation time."""
    msg = out or JointState()
    msg.header.stamp = stamp or sim_stamp(state.time)
    if list(msg.name) != list(state.joint_names):
        msg.name = list(state.joint_names)
    msg.position = _doubles(state.joint_position)
    msg.velocity = _doubles(state.joint_velocity)
    msg.effort = _doubles(state.joint_effort)
    return msg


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
             out: Odometry | None = None, stamp: Time | None = None) -> Odometry:
    """nav_msgs/Odometry: pose in ``odom`` [m, -], twist in ``base_link`` [m/s, rad/s]
    (REP 105), from ``reading`` (default: the exact truth of ``state``)."""
    if reading is None:
        pos, quat = state.position, state.orientation
        v, w = state.linear_velocity_body, state.angular_velocity_body
        pose_cov = twist_cov = _ZERO_COV
    else:
        pos, quat, v, w = reading.position, reading.orientation, reading.v_body, reading.w_body
        pose_cov, twist_cov = reading.pose_covariance, reading.twist_covariance
    msg = out or Odometry()
    msg.header.stamp = stamp or sim_stamp(state.time)
    msg.header.frame_id = ODOM_FRAME
    msg.child_frame_id = BASE_FRAME
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    p.x, p.y, p.z = pos.tolist()
    q.x, q.y, q.z, q.w = quat.tolist()
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    lin.x, lin.y, lin.z = v.tolist()
    ang.x, ang.y, ang.z = w.tolist()
    msg.pose.covariance = np.asarray(pose_cov, dtype=np.float64).reshape(36)
    msg.twist.covariance = np.asarray(twist_cov, dtype=np.float64).reshape(36)
    return msg


def wheel_array(values: FloatArray | Sequence[float],
                out: Float64MultiArray | None = None) -> Float64MultiArray:
    """Float64MultiArray of one value per wheel (wheel order), 1-D layout labelled wheel."""
    msg = out or Float64MultiArray()
    if not msg.layout.dim:
        n = len(values)
        msg.layout.dim = [MultiArrayDimension(label="wheel", size=n, stride=n)]
    msg.data = _doubles(values)
    return msg


def contact_normals(state: SimState, out: Float64MultiArray | None = None
                    ) -> Float64MultiArray:
    """The wheels' terrain normals [-] in odom as an n x 3 Float64MultiArray, row-major
    (rows the wheels labelled ``wheel``, columns ``x,y,z``)."""
    msg = out or Float64MultiArray()
    if not msg.layout.dim:
        n = len(state.wheels.contact_normal)
        msg.layout.dim = [MultiArrayDimension(label="wheel", size=n, stride=3 * n),
                          MultiArrayDimension(label="x,y,z", size=3, stride=3)]
    msg.data = _doubles(state.wheels.contact_normal)
    return msg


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
