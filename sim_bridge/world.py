"""A simulated rover: a pybullet multibody on a heightfield, terramechanics contact.

:class:`SimWorld` is a plain Python class (no rclpy) that the sim_bridge node
wraps.  It owns one pybullet physics client in DIRECT mode (no GUI):

* the rover of a :class:`sim_bridge.rover.SimRover` (default: El-Dorado II, the
  rover file ``config/rovers/eldorado2.yaml``), any number of wheels, joints found by name;
* the **differential** (El-Dorado II's rockers): a pybullet gear constraint
  (``JOINT_GEAR``) between the two joined links.  Bullet's gear row is
  ``qdot_A + ratio*qdot_B = 0``; the rover's joint-coordinate ratio ``q_B = k q_A``
  (:attr:`SimRover.differential_ratio`) gives ``ratio = -1/k``
  (:attr:`SimRover.gear_ratio`): ``+1`` for El-Dorado II's ``q_left = -q_right``, ``-1``
  for a right rocker whose frame is turned by pi (``q_right = +q_left``); either way the
  rockers turn opposite in the body frame and the body pitch is the mean of theirs.
  A small position-error correction (``erp``) keeps ``q_A + ratio q_B`` from drifting;
* wheel motors: ``VELOCITY_CONTROL`` with the torque limit ``t_max``; the applied
  torque is read back each step (``numSubSteps = 0``: with sub-steps pybullet's motor
  limit and its reported torque disagree);
* steering: ``POSITION_CONTROL`` with a torque limit; passive joints free (default
  motor disabled); held joints ``POSITION_CONTROL`` at zero;
* the terrain as a ``GEOM_HEIGHTFIELD`` placed so that pybullet's surface is exactly
  :meth:`Heightfield.height` (pybullet centres a heightfield at the midpoint of its
  height range and of its x, y extent; the base is offset by those midpoints);
* contact ``"terramechanics"`` (default): rigid wheel-terrain collision is filtered
  out and each step :class:`sim_bridge.contact.WheelContact` computes the wheel-soil
  forces, applied at the wheel centres (``applyExternalForce/Torque`` in WORLD_FRAME,
  every step: pybullet clears them after each ``stepSimulation``).  The body keeps its
  rigid collision with the terrain as a safety net.  ``"rigid"``: the same multibody
  on bare pybullet contact (wheels collide with the heightfield), for comparisons.

Frames: the world frame is the ``odom`` frame (REP 105), x forward along the test
track, z up; ``base_link`` is the URDF base frame (rocker-pivot midpoint), not
pybullet's base centre of mass.  Time advances only in :meth:`SimWorld.step`
(``dt`` seconds a step); identical configuration and commands give bit-identical
states.
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
import pybullet as pb
from numpy.typing import ArrayLike, NDArray

from sim_bridge.config import SimConfig
from sim_bridge.contact import BETA, OMEGA, SINK, WheelContact
from sim_bridge.rover import sim_rover
from sim_bridge.state import SimState, WheelTruth
from slipctl.core.control.modes import command_vector
from slipctl.core.kinematics.rotations import (
    quaternion_from_rotation,
    rotation_from_quaternion,
)
from slipctl.core.terrain.heightfield import load_terrain
from slipctl.core.terramechanics.wheel import WheelSoilModel
from slipctl.core.validation import ParameterError

FloatArray = NDArray[np.float64]

def _frozen(a: ArrayLike) -> FloatArray:
    out = np.array(a, dtype=float)
    out.setflags(write=False)
    return out


def _cross(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """``a x b`` for two 3-vectors (np.cross costs ~10 us on 3 elements)."""
    a0, a1, a2 = (float(v) for v in np.asarray(a).ravel())
    b0, b1, b2 = (float(v) for v in np.asarray(b).ravel())
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


class SimWorld:
    """A rover in pybullet (DIRECT) with terramechanics wheel-soil contact at every wheel.

    Parameters
    ----------
    config : the world's configuration (default: flat terrain, default rover).

    Use :meth:`set_wheel_velocity_targets` and :meth:`set_steering_targets` to
    command, :meth:`step` to advance, :meth:`state` to read.  Call
    :meth:`close` (or use ``with``) to free the physics client.
    """

    def __init__(self, config: SimConfig | None = None) -> None:
        self.config = cfg = config or SimConfig()
        self.rover = rv = cfg.rover or sim_rover("")
        self.n_wheels = rv.n_wheels
        self.n_steering = len(rv.steering_joints)
        self.terrain = cfg.heightfield or load_terrain(cfg.terrain, cfg.seed)
        self.model = WheelSoilModel(rv.wheel, rv.soil)
        self.contact = WheelContact(self.model, self.terrain, cfg.contact_params,
                                    n_wheels=rv.n_wheels, axles=rv.wheel_axes,
                                    patches=cfg.soil_patches)
        self._terra = cfg.contact == "terramechanics"
        self.dt = cfg.dt
        self._steps = 0
        self._work = 0.0
        self._t_physics = 0.0
        self._t_total = 0.0
        self._cid = pb.connect(pb.DIRECT)
        try:
            self._build()
        except Exception:
            pb.disconnect(self._cid)
            raise

    # ------------------------------------------------------------------ build
    def _build(self) -> None:
        cfg, rv, c = self.config, self.rover, self._cid
        pb.resetSimulation(physicsClientId=c)
        pb.setPhysicsEngineParameter(fixedTimeStep=cfg.dt, numSubSteps=0,
                                     numSolverIterations=cfg.solver_iterations,
                                     deterministicOverlappingPairs=1, physicsClientId=c)
        pb.setGravity(0.0, 0.0, -cfg.gravity, physicsClientId=c)
        self._ground = self._make_ground()
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "rover.urdf"
            path.write_text(rv.urdf)
            pos, quat = self._start_pose()
            self._body = pb.loadURDF(str(path), pos, quat,
                                     flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c)
        b = self._body
        self._joint_index = {pb.getJointInfo(b, j, physicsClientId=c)[1].decode(): j
                             for j in range(pb.getNumJoints(b, physicsClientId=c))}
        self._wheels = [self._index(n) for n in rv.wheel_joints]
        self._steer = [self._index(n) for n in rv.steering_joints]
        self._passive = [self._index(n) for n in rv.passive_joints]
        self._held = [self._index(n) for n in rv.held_joints]
        self.joint_names = rv.joint_names
        self._all = self._passive + self._held + self._steer + self._wheels
        for link in range(-1, pb.getNumJoints(b, physicsClientId=c)):
            pb.changeDynamics(b, link, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                              lateralFriction=cfg.rigid_friction, physicsClientId=c)
        pb.changeDynamics(self._ground, -1, lateralFriction=cfg.rigid_friction,
                          physicsClientId=c)
        base = pb.getDynamicsInfo(b, -1, physicsClientId=c)
        self._com_local = np.array(base[3])
        # pybullet's base pose is its inertial frame's, turned onto the principal axes of
        # the <inertial> (a CAD base_link's): base_link = that frame times its inverse
        self._inertial_rot = (None if tuple(base[4]) == (0.0, 0.0, 0.0, 1.0)
                              else rotation_from_quaternion(*base[4]).T)
        inertial = [pb.getDynamicsInfo(b, w, physicsClientId=c) for w in self._wheels]
        self.contact.set_inertial_frames(np.array([d[3] for d in inertial]),
                                         np.array([d[4] for d in inertial]))
        if rv.differential is not None:
            gear = pb.createConstraint(b, self._index(rv.differential[0]), b,
                                       self._index(rv.differential[1]),
                                       jointType=pb.JOINT_GEAR, jointAxis=[0, 1, 0],
                                       parentFramePosition=[0, 0, 0],
                                       childFramePosition=[0, 0, 0], physicsClientId=c)
            pb.changeConstraint(gear, gearRatio=rv.gear_ratio, maxForce=1e4,
                                erp=cfg.differential_erp,
                                physicsClientId=c)
        n_p = len(self._passive)
        if n_p:
            pb.setJointMotorControlArray(b, self._passive, pb.VELOCITY_CONTROL,
                                         targetVelocities=[0.0] * n_p, forces=[0.0] * n_p,
                                         physicsClientId=c)
        n_h = len(self._held)
        if n_h:
            pb.setJointMotorControlArray(b, self._held, pb.POSITION_CONTROL,
                                         targetPositions=[0.0] * n_h,
                                         forces=[cfg.held_torque] * n_h,
                                         physicsClientId=c)
        self.set_steering_targets(np.zeros(self.n_steering))
        self.set_wheel_velocity_targets(np.zeros(self.n_wheels))
        if self._terra:
            for w in self._wheels:
                pb.setCollisionFilterPair(b, self._ground, w, -1, 0, physicsClientId=c)
        self._links = np.zeros((self.n_wheels, 13))
        self._v_prev = np.zeros(3)
        self._v_now = np.zeros(3)

    def _index(self, name: str) -> int:
        try:
            return self._joint_index[name]
        except KeyError:
            raise ParameterError(
                f"URDF has no joint {name!r}; joints: {', '.join(self._joint_index)}") from None

    def _make_ground(self) -> int:
        t, c = self.terrain, self._cid
        H = t.heights
        ny, nx = H.shape
        shape = pb.createCollisionShape(pb.GEOM_HEIGHTFIELD, meshScale=[t.dx, t.dy, 1.0],
                                        heightfieldData=H.ravel().tolist(),
                                        numHeightfieldRows=nx, numHeightfieldColumns=ny,
                                        physicsClientId=c)
        # pybullet centres the field on its x, y extent and its height range
        centre = [0.5 * (t.x0 + t.x_max), 0.5 * (t.y0 + t.y_max),
                  0.5 * (float(H.min()) + float(H.max()))]
        return int(pb.createMultiBody(0, shape, basePosition=centre, physicsClientId=c))

    def _start_pose(self) -> tuple[list[float], list[float]]:
        """base_link pose with the wheels at their static sinkage (rigid: touching)."""
        cfg, rv = self.config, self.rover
        cy, sy = math.cos(cfg.start_yaw), math.sin(cfg.start_yaw)
        off = rv.wheel_offsets
        wx = cfg.start_x + cy * off[:, 0] - sy * off[:, 1]
        wy = cfg.start_y + sy * off[:, 0] + cy * off[:, 1]
        ground = float(np.max(self.terrain.height(wx, wy)))
        sink = (float(self.model.solve_load(rv.weight(cfg.gravity) / rv.n_wheels,
                                            0.0).sinkage)
                if self._terra else 0.0)
        # base_link above the lowest wheel centre (El-Dorado II: the rocker pivots, h)
        h = -float(np.min(off[:, 2]))
        z = ground + rv.wheel.r - sink + h + cfg.start_clearance
        half = 0.5 * cfg.start_yaw
        return [cfg.start_x, cfg.start_y, z], [0.0, 0.0, math.sin(half), math.cos(half)]

    # ------------------------------------------------------------------ commands
    @property
    def time(self) -> float:
        """Simulation time [s]."""
        return self._steps * self.dt

    def set_wheel_velocity_targets(self, omega: ArrayLike) -> None:
        """Wheel angular velocity targets [rad/s], one per wheel (``wheel_joints`` order).

        Clipped to +-omega_max; the motors hold them within the torque limit t_max.
        Raises :class:`~slipctl.core.control.modes.CommandError` for a wrong length or a non-finite
        value (nothing changes).
        """
        n = self.n_wheels
        v = command_vector(omega, n, "wheel velocity targets", self.rover.omega_max).tolist()
        pb.setJointMotorControlArray(self._body, self._wheels, pb.VELOCITY_CONTROL,
                                     targetVelocities=v, forces=[self.rover.t_max] * n,
                                     physicsClientId=self._cid)
        self._omega_cmd = v

    def set_steering_targets(self, delta: ArrayLike) -> None:
        """Steering angle targets [rad], one per steered wheel (``steering_joints`` order);
        clipped to +-steering_limit.  A rover without steering takes an empty vector.

        Raises :class:`~slipctl.core.control.modes.CommandError` for a wrong length or a non-finite
        value (nothing changes).
        """
        n = self.n_steering
        v = command_vector(delta, n, "steering targets", self.rover.steering_limit).tolist()
        cfg = self.config
        if n:
            pb.setJointMotorControlArray(self._body, self._steer, pb.POSITION_CONTROL,
                                         targetPositions=v, forces=[cfg.steering_torque] * n,
                                         positionGains=[cfg.steering_gain] * n,
                                         physicsClientId=self._cid)
        self._delta_cmd = v

    # ------------------------------------------------------------------ stepping
    def step(self, n_steps: int = 1) -> None:
        """Advance ``n_steps`` physics steps of ``dt`` seconds."""
        if isinstance(n_steps, bool) or int(n_steps) != n_steps or n_steps < 0:
            raise ValueError(f"n_steps must be a whole number >= 0, got {n_steps!r}")
        b, c, dt = self._body, self._cid, self.dt
        wheels, links = self._wheels, self._links
        n_w = self.n_wheels
        contact = self.contact
        get_links, get_joints = pb.getLinkStates, pb.getJointStates
        force, torque = pb.applyExternalForce, pb.applyExternalTorque
        world = pb.WORLD_FRAME
        work = self._work
        clock = time.perf_counter
        t_phys = 0.0
        t_start = clock()
        for i in range(int(n_steps)):
            if self._terra:
                states = get_links(b, wheels, computeLinkVelocity=1,
                                   computeForwardKinematics=1, physicsClientId=c)
                # the centre-of-mass frame (0, 1) and its velocities (6, 7): the contact
                # moves them to the URDF link frame (the wheel centre, on the axle)
                links[:] = [st[0] + st[1] + st[6] + st[7] for st in states]
                contact.compute(links)
                f = contact.force.tolist()
                t = contact.torque.tolist()
                pos = contact.centre.tolist()
                for k in range(n_w):
                    force(b, wheels[k], f[k], pos[k], world, physicsClientId=c)
                    torque(b, wheels[k], t[k], world, physicsClientId=c)
            if i == n_steps - 1:
                self._v_prev = self._origin_velocity()
            t0 = clock()
            pb.stepSimulation(physicsClientId=c)
            js = get_joints(b, wheels, physicsClientId=c)
            t_phys += clock() - t0
            power = 0.0
            for s in js:
                power += s[1] * s[3]
            work += dt * power
            self._steps += 1
        self._work = work
        self._t_physics += t_phys
        self._t_total += clock() - t_start

    def timing(self) -> dict[str, float]:
        """Wall-clock seconds spent in :meth:`step` so far.

        ``physics``: pybullet's ``stepSimulation`` plus the motor read-back (what
        the bare multibody costs); ``total``: everything, terramechanics included;
        ``sim_time``: simulated seconds.  ``sim_time / physics`` is the bare
        real-time factor of the same run, ``sim_time / total`` the actual one.
        """
        return {"physics": self._t_physics, "total": self._t_total, "sim_time": self.time}

    def _origin_velocity(self) -> FloatArray:
        c = self._cid
        _, q = pb.getBasePositionAndOrientation(self._body, physicsClientId=c)
        v, w = pb.getBaseVelocity(self._body, physicsClientId=c)
        R, _ = self._base_attitude(q)
        return np.asarray(v) - _cross(w, R @ self._com_local)

    def _base_attitude(self, q: tuple[float, ...]) -> tuple[FloatArray, tuple[float, ...]]:
        """base_link's attitude (base -> world) and quaternion from pybullet's base
        (inertial-frame) quaternion ``q``."""
        R = rotation_from_quaternion(*q)
        if self._inertial_rot is None:
            return R, q
        R = R @ self._inertial_rot
        return R, quaternion_from_rotation(R)

    # ------------------------------------------------------------------ read-out
    def state(self) -> SimState:
        """The current :class:`SimState`."""
        c, b = self._cid, self._body
        com, q = pb.getBasePositionAndOrientation(b, physicsClientId=c)
        v_com, w = pb.getBaseVelocity(b, physicsClientId=c)
        R, q = self._base_attitude(q)
        arm = R @ self._com_local
        w_a = np.asarray(w)
        pos = np.asarray(com) - arm
        vel = np.asarray(v_com) - _cross(w_a, arm)
        acc = (vel - self._v_prev) / self.dt if self._steps else np.zeros(3)
        specific = R.T @ (acc + np.array([0.0, 0.0, self.config.gravity]))
        js = pb.getJointStates(b, self._all, physicsClientId=c)
        k = self.contact
        wheels = WheelTruth(
            slip=_frozen(k.slip), slip_angle=_frozen(k.kin[:, BETA]),
            sinkage=_frozen(k.kin[:, SINK]), theta1=_frozen(k.theta1),
            omega=_frozen(k.kin[:, OMEGA]), contact_normal=_frozen(k.frame[:, 2, :]),
            wheel_frame=_frozen(k.frame[:, :3, :]), terramechanics=_frozen(k.terra),
            wrench=_frozen(k.wrench), soil_region=_frozen(k.region))
        return SimState(
            time=self.time, step=self._steps, position=_frozen(pos), orientation=_frozen(q),
            linear_velocity=_frozen(vel), angular_velocity=_frozen(w_a),
            linear_velocity_body=_frozen(R.T @ vel), angular_velocity_body=_frozen(R.T @ w_a),
            imu_linear_acceleration=_frozen(specific), imu_angular_velocity=_frozen(R.T @ w_a),
            joint_names=self.joint_names,
            joint_position=_frozen([s[0] for s in js]),
            joint_velocity=_frozen([s[1] for s in js]),
            joint_effort=_frozen([s[3] for s in js]),
            wheels=wheels, effective_work=self._work)

    # ------------------------------------------------------------------ pybullet access
    @property
    def client_id(self) -> int:
        """The pybullet physics client (for tests and tools; do not step it directly)."""
        return self._cid

    @property
    def body_id(self) -> int:
        """pybullet id of the rover multibody."""
        return self._body

    @property
    def ground_id(self) -> int:
        """pybullet id of the terrain body."""
        return self._ground

    def joint_index(self, name: str) -> int:
        """pybullet joint (= child link) index of joint ``name``."""
        return self._index(name)

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        """Disconnect the physics client (idempotent)."""
        if self._cid >= 0:
            pb.disconnect(self._cid)
            self._cid = -1

    def __enter__(self) -> SimWorld:
        return self

    def __exit__(self, et: type[BaseException] | None, ev: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            if getattr(self, "_cid", -1) >= 0 and pb.isConnected(self._cid):
                pb.disconnect(self._cid)
        except Exception:  # interpreter shutdown
            pass


__all__: list[Any] = ["SimWorld"]
