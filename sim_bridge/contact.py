"""Wheel-soil contact by terramechanics: geometry, wheel-frame kinematics, forces.

Pure computation (numpy + numba, the wheel-soil model of
:mod:`slipctl.core.terramechanics.wheel`); no pybullet, no rclpy.  The simulator
calls :meth:`WheelContact.compute` once per physics step with the four wheel
poses and velocities and applies the returned world-frame forces and torques
at the wheel centres.

Per wheel (all vectors in the world / odom frame):

1. **Contact patch.**  ``a`` = wheel axle: the wheel joint's ``<axis>`` (a unit vector in
   the wheel link frame, which is the URDF joint frame; El-Dorado II's and the shipped
   rovers' ``(0, 1, 0)``, a testbed's ``(0, 0, 1)`` under ``rpy="-1.5708 0 0"``) rotated
   into the world; the wheel centre ``c`` is the link frame's origin (on the axle), not
   the link's centre of mass.  The terrain
   normal ``n0`` below the wheel centre ``c`` gives a foot point estimate
   ``c - r*n0``; the terrain plane there (height ``z_t``, unit normal ``n``) is the
   local ground.  Distance of ``c`` from that plane ``dist = n . (c - p_t)``;
   rim sinkage ``z = r - dist`` [m]; entrance angle ``theta1 = acos(1 - z/r)``
   (0 when ``z <= 0``: no contact; capped at pi/2, the wheel sunk to its axle).
2. **Wheel frame.**  forward ``f = (a x n)/|a x n|`` (in the terrain plane),
   lateral ``l = n x f``, normal ``n`` (an axle along -y gives ``f`` backwards and a
   positive joint speed rolls the wheel backwards, as the joint axis says).  The
   wheel-centre velocity ``v`` is the link origin's (the centre-of-mass velocity plus
   ``w x (c - com)``); its components
   ``v_x = f.v``, ``v_y = l.v``, ``v_n = n.v`` [m/s]; wheel spin ``omega = a.w``
   [rad/s] (absolute, about the axle).
3. **Slip (Eq. 3) and slip angle.**  With ``u = r_s*omega`` and the travel
   direction sign ``sig = sign(u + v_x)`` (reverse travel is the mirror image),
   ``s = (sig*u - sig*v_x) / max(sig*u, sig*v_x, v_eps)`` clipped to
   ``[-1 + 1e-9, 1]``: exactly Eq. 3 once ``max(|u|, |v_x|) >= v_eps``, and
   regularised (finite, continuous) below it.  ``tan(beta) = v_y / max(|v_x|,
   v_eps_lat)``, clipped to ``tan(85 deg)``.
4. **Wheel-soil model**, one vectorised call for the four wheels:
   ``(F_N, F_DP, M_R, F_L) = forces_raw(theta1, s, tan(beta))``.
5. **Applied wrench** at the wheel centre:
   ``F = F_n*n + F_x*f + F_y*l``, ``T = -sig*k*M_R * a`` with
   ``F_n = max(F_N - c_n*v_n, 0)`` (normal damping, only in contact),
   ``F_x = sig*k*F_DP - (1 - k)*c_t*v_x``, ``F_y = k*F_L - (1 - k)*c_t*v_y``.

Soil regions (:class:`SoilPatch`): the ground may hold patches of other soils, ranges
of x along the track (a boundary: a patch to ``x = inf``).  A wheel whose contact
point ``c - r*n`` lies on a patch gets step 4 on that patch's soil (the same wheel);
:attr:`WheelContact.region` says which soil each wheel stood on.

Damping and the standstill blend (documented choices, not terramechanics):

* ``c_n`` (normal damping [N*s/m]): the soil model is a nonlinear spring of
  stiffness ~5e3 N/m at El-Dorado II's static sinkage; with ~10 kg per wheel,
  ``c_n = 200`` damps that mode at ~0.45 of critical so the rover settles
  without bouncing.  It is zero in steady state (``v_n = 0``).
* ``k = smoothstep(max(|u|, |v|)/v_eps)``: below the speed ``v_eps`` the
  steady-rolling model does not hold (at s = 0 the lugged wheel's model gives a
  small positive drawbar pull, which would push a parked rover forward), so
  the tangential terramechanics forces fade out and a tangential damper
  ``c_t`` [N*s/m] holds the wheel instead.  A parked rover on flat ground is
  then exactly still; on a slope it creeps (millimetres per second).  At
  ``max(|u|, |v|) >= v_eps`` (default 20 mm/s, below the paper's 50 mm/s) the
  forces are pure terramechanics.
* ``v_eps`` and ``v_eps_lat`` bound the slope of force vs velocity
  (``dF_DP/ds / v_eps``, ``dF_L/dtan(beta) / v_eps_lat``) so the explicit
  force application stays stable at 1 kHz.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from numpy.typing import NDArray

from slipctl.core.kinematics._rotation_kernels import quat_matrix_into
from slipctl.core.kinematics.rotations import rotation_from_quaternion
from slipctl.core.rover.params import SoilParams
from slipctl.core.terrain.heightfield import Heightfield, height_and_slope
from slipctl.core.terramechanics.wheel import BETA_MAX, SLIP_LIMIT, THETA1_MAX, WheelSoilModel
from slipctl.core.validation import ParameterError, check_range

FloatArray = NDArray[np.float64]

N_WHEELS = 4
# columns of WheelContact.kin
VX, VY, VN, OMEGA, SINK, BETA, SIGN, BLEND = range(8)
N_KIN = 8
# rows of WheelContact.frame
FWD, LAT, NRM, AXLE = range(4)


@dataclass(frozen=True)
class ContactParams:
    """Regularisation and damping of the terramechanics contact (see module doc).

    Attributes
    ----------
    v_eps : speed [m/s] below which slip is regularised and the tangential
        terramechanics forces fade out (standstill blend).
    v_eps_lat : floor [m/s] of ``|v_x|`` in ``tan(beta) = v_y/|v_x|``.
    c_n : normal damping [N*s/m] per wheel.
    c_t : tangential damping [N*s/m] per wheel, active only below ``v_eps``.
    """

    v_eps: float = 0.02
    v_eps_lat: float = 0.05
    c_n: float = 200.0
    c_t: float = 2000.0

    def __post_init__(self) -> None:
        check_range("contact.v_eps", self.v_eps, 0.0, 1.0, lo_open=True)
        check_range("contact.v_eps_lat", self.v_eps_lat, 0.0, 1.0, lo_open=True)
        check_range("contact.c_n", self.c_n, 0.0, 1e5)
        check_range("contact.c_t", self.c_t, 0.0, 1e5)


@dataclass(frozen=True)
class SoilPatch:
    """A region of the ground on another soil: the contact points with ``x_from <= x <
    x_to`` [m] (odom frame, x along the test track) are on ``soil``.

    Soil regions, not terrain shape: the heightfield is the same on both sides.  Where
    patches overlap, the later one in :attr:`WheelContact.patches` wins.  ``x_to``
    may be ``inf`` (a boundary: the soil changes at ``x_from`` for good).
    """

    x_from: float
    x_to: float
    soil: SoilParams

    def __post_init__(self) -> None:
        check_range("soil_patch.x_from", self.x_from)
        if not (isinstance(self.x_to, int | float) and self.x_to > self.x_from):
            raise ParameterError(f"soil_patch.x_to = {self.x_to!r} must be above x_from = "
                                 f"{self.x_from!r}")
        if not isinstance(self.soil, SoilParams):
            raise ParameterError(f"soil_patch.soil = {self.soil!r} must be a SoilParams")


def soil_regions(x: FloatArray, patches: tuple[SoilPatch, ...]) -> NDArray[np.int64]:
    """Each contact point's soil region: 0 for the rover's own soil, ``i + 1`` for the
    ``i``-th of ``patches`` (the last that holds it), from the points' x [m]."""
    region = np.zeros(np.shape(x), dtype=np.int64)
    for i, p in enumerate(patches):
        region[(x >= p.x_from) & (x < p.x_to)] = i + 1
    return region


# the numba nopython kernels below take flat arrays and scalars (no dataclass in nopython
# mode): their argument lists are the packed wheels and terrain, by design; _geometry is
# one pass over the wheels, steps 1-3 in the order the module docstring gives them
@njit(cache=True, nogil=True)
def _geometry(links: np.ndarray, axles: np.ndarray, perps: np.ndarray,  # noqa: PLR0913, PLR0915
              offsets: np.ndarray, centre: np.ndarray, x0: float, y0: float, idx: float,
              idy: float, H: np.ndarray,
              r: float, r_s: float, v_eps: float, v_eps_lat: float, tb_max: float,
              t1_max: float, s_lim: float, theta1: np.ndarray, s: np.ndarray, tb: np.ndarray,
              frame: np.ndarray, kin: np.ndarray) -> None:
    """Steps 1-3 of the module doc for each row of ``links``.

    ``links[k]`` = centre-of-mass position (3) [m], orientation quaternion x, y, z, w of
    the inertial frame (4), centre-of-mass velocity (3) [m/s] and angular velocity (3)
    [rad/s] of wheel k, world frame; ``axles[k]`` its unit axle, ``perps[k]`` a unit
    vector normal to it and ``offsets[k]`` the link origin (the wheel centre) [m], all
    in that inertial frame.  Writes the wheel centres (world) into ``centre``.
    """
    R = np.empty((3, 3))
    for k in range(links.shape[0]):
        o0, o1, o2 = offsets[k, 0], offsets[k, 1], offsets[k, 2]
        quat_matrix_into(links[k, 3], links[k, 4], links[k, 5], links[k, 6], R)
        # wheel centre c = com + R d (d = 0: the com, exactly)
        rdx = R[0, 0] * o0 + R[0, 1] * o1 + R[0, 2] * o2
        rdy = R[1, 0] * o0 + R[1, 1] * o1 + R[1, 2] * o2
        rdz = R[2, 0] * o0 + R[2, 1] * o1 + R[2, 2] * o2
        cx, cy, cz = links[k, 0] + rdx, links[k, 1] + rdy, links[k, 2] + rdz
        centre[k, 0], centre[k, 1], centre[k, 2] = cx, cy, cz
        a0, a1, a2 = axles[k, 0], axles[k, 1], axles[k, 2]
        ax = R[0, 0] * a0 + R[0, 1] * a1 + R[0, 2] * a2
        ay = R[1, 0] * a0 + R[1, 1] * a1 + R[1, 2] * a2
        az = R[2, 0] * a0 + R[2, 1] * a1 + R[2, 2] * a2
        # 1. contact plane at the foot point estimate
        _, gx, gy = height_and_slope(cx, cy, x0, y0, idx, idy, H)
        inv = 1.0 / math.sqrt(1.0 + gx * gx + gy * gy)
        px = cx + r * gx * inv
        py = cy + r * gy * inv
        zt, gx, gy = height_and_slope(px, py, x0, y0, idx, idy, H)
        inv = 1.0 / math.sqrt(1.0 + gx * gx + gy * gy)
        nx, ny, nz = -gx * inv, -gy * inv, inv
        dist = nx * (cx - px) + ny * (cy - py) + nz * (cz - zt)
        sink = r - dist
        if sink > 0.0:
            c1 = 1.0 - min(sink, r) / r
            theta1[k] = min(math.acos(c1), t1_max)
        else:
            theta1[k] = 0.0
        # 2. wheel frame: f = a x n, l = n x f
        fx = ay * nz - az * ny
        fy = az * nx - ax * nz
        fz = ax * ny - ay * nx
        fn = math.sqrt(fx * fx + fy * fy + fz * fz)
        if fn < 1e-9:  # axle along the normal (wheel on its side): a link axis normal to it
            p0, p1, p2 = perps[k, 0], perps[k, 1], perps[k, 2]
            fx = R[0, 0] * p0 + R[0, 1] * p1 + R[0, 2] * p2
            fy = R[1, 0] * p0 + R[1, 1] * p1 + R[1, 2] * p2
            fz = R[2, 0] * p0 + R[2, 1] * p1 + R[2, 2] * p2
            fn = math.sqrt(fx * fx + fy * fy + fz * fz)
        fx, fy, fz = fx / fn, fy / fn, fz / fn
        lx = ny * fz - nz * fy
        ly = nz * fx - nx * fz
        lz = nx * fy - ny * fx
        frame[k, 0, 0], frame[k, 0, 1], frame[k, 0, 2] = fx, fy, fz
        frame[k, 1, 0], frame[k, 1, 1], frame[k, 1, 2] = lx, ly, lz
        frame[k, 2, 0], frame[k, 2, 1], frame[k, 2, 2] = nx, ny, nz
        frame[k, 3, 0], frame[k, 3, 1], frame[k, 3, 2] = ax, ay, az
        # velocity of the wheel centre: v_com + w x (c - com)
        wx_, wy_, wz_ = links[k, 10], links[k, 11], links[k, 12]
        vx_ = links[k, 7] + (wy_ * rdz - wz_ * rdy)
        vy_ = links[k, 8] + (wz_ * rdx - wx_ * rdz)
        vz_ = links[k, 9] + (wx_ * rdy - wy_ * rdx)
        v_x = fx * vx_ + fy * vy_ + fz * vz_
        v_y = lx * vx_ + ly * vy_ + lz * vz_
        v_n = nx * vx_ + ny * vy_ + nz * vz_
        omega = ax * links[k, 10] + ay * links[k, 11] + az * links[k, 12]
        # 3. slip ratio (Eq. 3, regularised below v_eps) and slip angle
        u = r_s * omega
        sig = 1.0 if u + v_x >= 0.0 else -1.0
        um = sig * u
        vm = sig * v_x
        den = max(um, vm, v_eps)
        s_k = (um - vm) / den
        s[k] = min(max(s_k, -s_lim), 1.0)
        t = v_y / max(abs(v_x), v_eps_lat)
        tb[k] = min(max(t, -tb_max), tb_max)
        speed = max(abs(u), math.sqrt(v_x * v_x + v_y * v_y))
        c = min(speed / v_eps, 1.0)
        kin[k, VX] = v_x
        kin[k, VY] = v_y
        kin[k, VN] = v_n
        kin[k, OMEGA] = omega
        kin[k, SINK] = sink
        kin[k, BETA] = math.atan(tb[k])
        kin[k, SIGN] = sig
        kin[k, BLEND] = c * c * (3.0 - 2.0 * c)


@njit(cache=True, nogil=True)
def _wrench(raw: np.ndarray, theta1: np.ndarray, frame: np.ndarray, kin: np.ndarray,  # noqa: PLR0913
            c_n: float, c_t: float, force: np.ndarray, torque: np.ndarray,
            wrench: np.ndarray, terra: np.ndarray) -> None:
    """Step 5: world force/torque at the wheel centres, the wheel-frame wrench and the
    signed terramechanics forces ``terra[k] = (F_N, F_DP, M_R, F_L)`` as applied."""
    for k in range(raw.shape[0]):
        sig = kin[k, SIGN]
        kb = kin[k, BLEND]
        f_n = raw[k, 0]
        if theta1[k] > 0.0:
            f_n = max(f_n - c_n * kin[k, VN], 0.0)
        f_dp = sig * kb * raw[k, 1]
        m_r = sig * kb * raw[k, 2]
        f_l = kb * raw[k, 3]
        terra[k, 0] = raw[k, 0]
        terra[k, 1] = f_dp
        terra[k, 2] = m_r
        terra[k, 3] = f_l
        f_x = f_dp - (1.0 - kb) * c_t * kin[k, VX]
        f_y = f_l - (1.0 - kb) * c_t * kin[k, VY]
        for i in range(3):
            force[k, i] = f_n * frame[k, NRM, i] + f_x * frame[k, FWD, i] + f_y * frame[k, LAT, i]
            torque[k, i] = -m_r * frame[k, AXLE, i]
        wrench[k, 0] = f_x
        wrench[k, 1] = f_y
        wrench[k, 2] = f_n
        for i in range(3):
            wrench[k, 3 + i] = -m_r * (frame[k, i, 0] * frame[k, AXLE, 0]
                                       + frame[k, i, 1] * frame[k, AXLE, 1]
                                       + frame[k, i, 2] * frame[k, AXLE, 2])


def axle_frames(axles: FloatArray | None, n: int) -> tuple[FloatArray, FloatArray]:
    """Unit axles (n, 3) and a unit vector normal to each (n, 3), link frames [-].

    ``axles`` None: ``(0, 1, 0)`` for every wheel.  The normal is the link axis least
    aligned with the axle, made orthogonal to it (``(1, 0, 0)`` for ``(0, 1, 0)``).
    Raises ParameterError for a wrong shape, a non-finite or a zero-length axle.
    """
    a = np.tile([0.0, 1.0, 0.0], (n, 1)) if axles is None else np.array(axles, dtype=float)
    if a.shape != (n, 3) or not np.all(np.isfinite(a)):
        raise ParameterError(f"contact axles must be ({n}, 3) finite numbers, got "
                             f"{np.asarray(axles).tolist()}")
    norm = np.linalg.norm(a, axis=1)
    if not np.all(norm > 1e-9):
        raise ParameterError(f"contact axles: wheel {int(np.argmin(norm)) + 1} has a "
                             f"zero-length axle {a[int(np.argmin(norm))].tolist()}")
    a = a / norm[:, None]
    perps = np.empty_like(a)
    for k in range(n):
        e = np.zeros(3)
        e[int(np.argmin(np.abs(a[k])))] = 1.0
        p = e - float(e @ a[k]) * a[k]
        perps[k] = p / float(np.linalg.norm(p))
    return np.ascontiguousarray(a), np.ascontiguousarray(perps)


@dataclass
class WheelContact:
    """Terramechanics contact of ``n_wheels`` wheels (n below) on a heightfield.

    Holds preallocated buffers: :meth:`compute` overwrites them and returns
    nothing; read the attributes afterwards (copy what you keep).

    Attributes (after :meth:`compute`)
    ----------------------------------
    theta1 : (n,) entrance angle [rad]
    slip : (n,) slip ratio used by the model [-] (Eq. 3; regularised below v_eps)
    tan_beta : (n,) tan of the slip angle [-]
    frame : (n, 4, 3) unit vectors forward, lateral, normal, axle [-] (world)
    kin : (n, 8) v_x, v_y, v_n [m/s], omega [rad/s], sinkage [m], beta [rad],
        travel sign [-], standstill blend k [-]
    raw : (n, 4) model output F_N, F_DP, M_R, F_L [N, N, N*m, N] (mirrored state)
    terra : (n, 4) the same, signed as applied (travel direction, blend)
    force, torque : (n, 3) world-frame force [N] and torque [N*m] at the wheel centres
    centre : (n, 3) the wheel centres [m] (the wheel link origins, world)
    wrench : (n, 6) applied force [N] and torque [N*m] in the wheel frame (f, l, n)
    region : (n,) the soil region at each wheel's contact point (:func:`soil_regions`:
        0 the model's soil, ``i + 1`` the soil of ``patches[i]``)

    ``patches``: regions on other soils (:class:`SoilPatch`); a wheel whose contact
    point (the wheel centre less ``r`` along the ground's normal) lies in one gets the
    forces of the model's wheel on that patch's soil.

    ``axles`` (n, 3): each wheel's axle in its link frame (the wheel joint's
    ``<axis>``), normalised here; None: ``(0, 1, 0)`` for every wheel.
    """

    model: WheelSoilModel
    terrain: Heightfield
    params: ContactParams = field(default_factory=ContactParams)
    n_wheels: int = N_WHEELS
    axles: FloatArray | None = None
    patches: tuple[SoilPatch, ...] = ()

    def __post_init__(self) -> None:
        n = self.n_wheels
        self.patches = tuple(self.patches)
        self._patch_models = [WheelSoilModel(self.model.wheel, p.soil, self.model.n_quad)
                              for p in self.patches]
        self.region = np.zeros(n, dtype=np.int64)
        self._link_axles, self._link_perps = axle_frames(self.axles, n)
        self._axles, self._perps = self._link_axles, self._link_perps
        self._offsets = np.zeros((n, 3))
        self.centre = np.zeros((n, 3))
        self.theta1 = np.zeros(n)
        self.slip = np.zeros(n)
        self.tan_beta = np.zeros(n)
        self.frame = np.zeros((n, 4, 3))
        self.kin = np.zeros((n, N_KIN))
        self.raw = np.zeros((n, 4))
        self.terra = np.zeros((n, 4))
        self.force = np.zeros((n, 3))
        self.torque = np.zeros((n, 3))
        self.wrench = np.zeros((n, 6))
        self._heightfield_args = self.terrain.kernel_args()
        self._consts = (self.model.wheel.r, self.model.wheel.r_s, self.params.v_eps,
                        self.params.v_eps_lat, math.tan(BETA_MAX), THETA1_MAX, SLIP_LIMIT)

    def set_inertial_frames(self, positions: FloatArray, quaternions: FloatArray) -> None:
        """Where each wheel's centre-of-mass (inertial) frame sits in its link frame: the
        ``<inertial>`` origin [m] (n, 3) and orientation quaternions x, y, z, w (n, 4)
        (pybullet's ``getDynamicsInfo`` items 3 and 4; it turns the frame onto the
        principal axes).  :meth:`compute` takes the inertial frames' states and moves
        them to the wheel centres and axles; identity frames (the default) change nothing.
        """
        n = self.n_wheels
        p = np.asarray(positions, dtype=float).reshape(n, 3)
        q = np.asarray(quaternions, dtype=float).reshape(n, 4)
        axles, perps = self._link_axles.copy(), self._link_perps.copy()
        offsets = np.zeros((n, 3))
        for k in range(n):
            if np.all(p[k] == 0.0) and np.all(q[k] == (0.0, 0.0, 0.0, 1.0)):
                continue
            R = rotation_from_quaternion(*q[k])      # inertial frame -> link frame
            axles[k], perps[k] = R.T @ axles[k], R.T @ perps[k]
            offsets[k] = -(R.T @ p[k])
        self._axles, self._perps, self._offsets = axles, perps, offsets

    def compute(self, links: FloatArray) -> None:
        """Contact of the wheels whose centre states are the rows of ``links``.

        Parameters
        ----------
        links : (n, 13) array, world frame, per wheel link: its centre of mass [m] (3),
            the orientation quaternion x, y, z, w of its inertial frame (4), its
            centre-of-mass velocity [m/s] (3) and angular velocity [rad/s] (3)
            (pybullet's ``getLinkState`` items 0, 1, 6 and 7).  The wheel centre (the
            link origin, on the axle: :attr:`centre`) and its velocity follow from
            :meth:`set_inertial_frames`.
        """
        x0, y0, idx, idy, H = self._heightfield_args
        r, r_s, v_eps, v_eps_lat, tb_max, t1_max, s_lim = self._consts
        _geometry(links, self._axles, self._perps, self._offsets, self.centre, x0, y0, idx,
                  idy, H, r, r_s, v_eps, v_eps_lat, tb_max, t1_max, s_lim, self.theta1,
                  self.slip, self.tan_beta, self.frame, self.kin)
        self.raw = self.model.forces_raw(self.theta1, self.slip, self.tan_beta)
        if self.patches:
            self._patch_forces(r)
        _wrench(self.raw, self.theta1, self.frame, self.kin, self.params.c_n,
                self.params.c_t, self.force, self.torque, self.wrench, self.terra)

    def _patch_forces(self, r: float) -> None:
        """The wheels on a patch: their soil's forces in place of the model's."""
        foot_x = self.centre[:, 0] - r * self.frame[:, NRM, 0]
        self.region = soil_regions(foot_x, self.patches)
        for i in np.unique(self.region):
            if i == 0:
                continue
            on = self.region == i
            self.raw[on] = self._patch_models[int(i) - 1].forces_raw(
                self.theta1[on], self.slip[on], self.tan_beta[on])
