"""General Eq. 14-18 (slipctl.core.kinematics.general) on any joint table: against finite
differences of its own forward kinematics, El-Dorado II's forward kinematics in closed
form, and the invariants of Eq. 18 on a rocker-bogie and a skid-steer rover.  (The
comparison with the deleted El-Dorado II kernels is test/test_golden_paths.py.)"""

from __future__ import annotations

import hypothesis.strategies as st
import numpy as np
import pytest
from hypothesis import assume, given, settings

from slipctl.core.kinematics.chain import FIXED, PRISMATIC, REVOLUTE, JointTable
from slipctl.core.kinematics.general import ChainKinematics
from slipctl.core.kinematics.rotations import KinematicsError, rotation_from_rpy
from test.support.joint_tables import (
    eldorado_table,
    rocker_bogie_urdf,
    skid_steer_urdf,
    table_from_urdf,
    tilted_steering_urdf,
)

L, D, H = 0.25, 0.22, 0.20                          # the numbers of eldorado2.urdf
ELDORADO = eldorado_table()
BOGIE = table_from_urdf(rocker_bogie_urdf())
SKID = table_from_urdf(skid_steer_urdf())
TILTED = table_from_urdf(tilted_steering_urdf())
ROVERS = {"eldorado": ELDORADO, "rocker_bogie": BOGIE, "skid_steer": SKID, "tilted": TILTED}


def _expm_so3(w: np.ndarray) -> np.ndarray:
    """Rotation exp([w]x) (Rodrigues)."""
    a = float(np.linalg.norm(w))
    if a < 1e-300:
        return np.eye(3)
    k = w / a
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K


def _fd_velocities(kin: ChainKinematics, p: np.ndarray, R: np.ndarray, q: np.ndarray,
                   v0: np.ndarray, w0: np.ndarray, qd: np.ndarray, eps: float = 1e-6
                   ) -> np.ndarray:
    """Central difference of the wheel centres along the motion p + v0 t, exp(w0 t) R,
    q + qd t: O(eps^2) ~ 1e-12 truncation, ~1e-10 rounding."""
    plus = kin.forward(p + eps * v0, _expm_so3(eps * w0) @ R, q + eps * qd).wheel_centres
    minus = kin.forward(p - eps * v0, _expm_so3(-eps * w0) @ R, q - eps * qd).wheel_centres
    return (plus - minus) / (2 * eps)


def _random_state(rng: np.random.Generator, table: JointTable
                  ) -> tuple[np.ndarray, ...]:
    R = rotation_from_rpy(*rng.uniform(-0.4, 0.4, 3))
    q = rng.uniform(-0.5, 0.5, table.n_joints)
    qd = rng.uniform(-1.0, 1.0, table.n_joints)
    return rng.uniform(-5, 5, 3), R, q, rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3), qd


# ------------------------------------------------------------------ Eq. 14 vs finite differences


@pytest.mark.parametrize("name", sorted(ROVERS))
def test_eq14_matches_finite_differences(name: str) -> None:
    table = ROVERS[name]
    kin = ChainKinematics(table)
    rng = np.random.default_rng(14)
    for _ in range(20):
        p, R, q, v0, w0, qd = _random_state(rng, table)
        fd = _fd_velocities(kin, p, R, q, v0, w0, qd)
        np.testing.assert_allclose(kin.centre_velocities(R, q, v0, w0, qd), fd, atol=1e-8)
        J = kin.wheel_jacobians(R, q)
        np.testing.assert_allclose(J @ np.concatenate([v0, w0, qd]), fd, atol=1e-8)


def test_forward_kinematics_of_eldorado_is_the_kernels() -> None:
    """Wheel centres in closed form, ``p + R (pivot_i + Ry(q_i) (+-l, 0, -h))``; the joint
    frames are rotations."""
    kin = ChainKinematics(ELDORADO)
    rng = np.random.default_rng(1)
    for _ in range(10):
        p, R, q, *_ = _random_state(rng, ELDORADO)
        pose = kin.forward(p, R, q)
        ref = []
        for sx, side in ((1, 0), (-1, 0), (-1, 1), (1, 1)):
            a = q[side]                                     # left rocker: wheels 1-2
            arm = np.array([sx * L * np.cos(a) - H * np.sin(a), 0.0,
                            -sx * L * np.sin(a) - H * np.cos(a)])
            ref.append(p + R @ (np.array([0.0, D if side == 0 else -D, 0.0]) + arm))
        np.testing.assert_allclose(pose.wheel_centres, np.array(ref), atol=1e-12)
        for rot in (pose.joint_rotations, pose.link_rotations):
            np.testing.assert_allclose(rot @ rot.transpose(0, 2, 1),
                                       np.broadcast_to(np.eye(3), rot.shape), atol=1e-12)
        # steering_1 sits l = 0.25 m ahead of the left pivot along the rocker's x axis
        np.testing.assert_allclose(pose.joint_positions[2] - pose.joint_positions[0],
                                   0.25 * pose.link_rotations[0][:, 0], atol=1e-12)


# ------------------------------------------------------------------ random trees (hypothesis)


@st.composite
def trees(draw: st.DrawFn) -> JointTable:
    n = draw(st.integers(1, 9))
    fl = st.floats(-0.6, 0.6)
    parent, origin, axis, kind = [], [], [], []
    for j in range(n):
        parent.append(draw(st.integers(-1, j - 1)))
        T = np.eye(4)
        T[:3, :3] = rotation_from_rpy(*(draw(st.floats(-3.1, 3.1)) for _ in range(3)))
        T[:3, 3] = [draw(fl) for _ in range(3)]
        origin.append(T)
        k = draw(st.sampled_from([FIXED, REVOLUTE, REVOLUTE, PRISMATIC]))
        a = np.array([draw(st.floats(-1, 1)) for _ in range(3)])
        assume(np.linalg.norm(a) > 0.1)
        axis.append(np.zeros(3) if k == FIXED else a / np.linalg.norm(a))
        kind.append(k)
    revolute = [j for j in range(n) if kind[j] == REVOLUTE]
    assume(revolute)
    wheels = draw(st.lists(st.sampled_from(revolute), min_size=1, max_size=6, unique=True))
    steering = []
    for wj in wheels:
        up = [j for j in range(n) if kind[j] == REVOLUTE and j != wj]
        chain = []
        j = parent[wj]
        while j >= 0:
            chain.append(j)
            j = parent[j]
        cands = [j for j in chain if j in up]
        steering.append(draw(st.sampled_from(cands)) if cands and draw(st.booleans()) else -1)
    return JointTable(tuple(f"j{j}" for j in range(n)), np.array(parent), np.array(origin),
                      np.array(axis), np.array(kind), np.array(wheels),
                      np.array(steering), np.full(len(wheels), 0.1))


@settings(max_examples=60, deadline=None)
@given(table=trees(), seed=st.integers(0, 2**31))
def test_random_trees_eq14_and_contact_frames(table: JointTable, seed: int) -> None:
    try:
        kin = ChainKinematics(table)
    except KinematicsError:
        assume(False)          # a wheel spin axis along the base z: refused by design
        raise
    rng = np.random.default_rng(seed)
    p, R, q, v0, w0, qd = _random_state(rng, table)
    fd = _fd_velocities(kin, p, R, q, v0, w0, qd)
    vw = kin.centre_velocities(R, q, v0, w0, qd)
    np.testing.assert_allclose(vw, fd, atol=1e-7)
    np.testing.assert_allclose(kin.wheel_jacobians(R, q) @ np.concatenate([v0, w0, qd]),
                               fd, atol=1e-7)
    # the contact frame is a rotation: speeds are kept; column 2 is along the normal
    vb, wb = R.T @ v0, R.T @ w0
    cv = kin.contact_velocities(R, q, vb, wb, qd, normals="body")
    np.testing.assert_allclose(np.linalg.norm(cv, axis=1), np.linalg.norm(vw, axis=1),
                               atol=1e-9)
    np.testing.assert_allclose(cv[:, 2], vw @ R[:, 2], atol=1e-9)
    out = kin.command(R, q, 0.3, 0.2, q_dot=qd)
    assert np.isfinite(out.v).all() and np.isfinite(out.delta).all()
    assert out.delta.shape == (int((table.steering >= 0).sum()),)


# ------------------------------------------------------------------ Eq. 18 invariants


@pytest.mark.parametrize("name", ["eldorado", "rocker_bogie", "tilted"])
def test_steered_wheels_roll_without_side_slip(name: str) -> None:
    """Setting the steering joints to the computed angles: every steered wheel's centre
    then moves along its heading (lateral 0) at the computed speed.  The steering axes
    of these rovers pass through the wheel centres, so steering does not move them; on
    "tilted" they lean 15 deg, so the angle is not the in-plane angle."""
    table = ROVERS[name]
    kin = ChainKinematics(table)
    rng = np.random.default_rng(7)
    for _ in range(30):
        _, R, q, _, _, qd = _random_state(rng, table)
        wb = rng.uniform(-0.3, 0.3, 3)
        yaw = rng.uniform(-0.8, 0.8)
        out = kin.command(R, q, 0.25, yaw, w_body=wb, q_dot=qd)
        q2 = q.copy()
        q2[table.steering[kin.steered]] = out.delta
        # the commanded body twist in base_link: (v, 0, 0) and (roll, pitch rates of wb, yaw)
        cv = kin.contact_velocities(R, q2, [0.25, 0, 0], [wb[0], wb[1], yaw], qd,
                                    normals=out.normals)
        s = kin.steered
        np.testing.assert_allclose(cv[s, 1], 0.0, atol=1e-9)
        np.testing.assert_allclose(cv[s, 0], out.v[s], atol=1e-9)
        if name == "tilted":          # a leaning axis needs more than the in-plane angle
            assert np.abs(out.delta - out.delta_plane[s]).max() > 1e-3


def test_skid_steer_turns_by_wheel_speeds() -> None:
    """No steering joints: no angles; on flat ground Eq. 14 gives v_i = v - yaw * y_i
    (the yaw rate enters through w0 x P_0w), and x_i * yaw is lateral skid."""
    kin = ChainKinematics(SKID)
    R = np.eye(3)
    out = kin.command(R, np.zeros(4), 0.3, 0.5)
    assert out.delta.shape == (0,) and kin.steering_joints == ()
    y = kin.forward(np.zeros(3), R, np.zeros(4)).wheel_centres[:, 1]   # +-0.275 m
    np.testing.assert_allclose(out.v, 0.3 - 0.5 * y, atol=1e-12)       # 0.1625, 0.4375
    np.testing.assert_allclose(out.v_contact[:, 1], 0.5 * np.array([0.25, -0.25, -0.25, 0.25]),
                               atol=1e-12)
    # on a 10 deg slope (body pitched) the speeds stay along the wheels' headings
    Rp = rotation_from_rpy(0.0, -0.17, 0.3)
    np.testing.assert_allclose(kin.command(Rp, np.zeros(4), 0.3, 0.5).v, 0.3 - 0.5 * y,
                               atol=1e-12)


def test_rocker_bogie_straight_and_turning() -> None:
    kin = ChainKinematics(BOGIE)
    assert len(kin.steered) == 4
    straight = kin.command(np.eye(3), np.zeros(BOGIE.n_joints), 0.2, 0.0)
    np.testing.assert_allclose(straight.v, 0.2, atol=1e-12)
    np.testing.assert_allclose(straight.delta, 0.0, atol=1e-12)
    turn = kin.command(np.eye(3), np.zeros(BOGIE.n_joints), 0.2, 0.5)
    c = kin.forward(np.zeros(3), np.eye(3), np.zeros(BOGIE.n_joints)).wheel_centres
    # on flat ground a steered wheel at (x, y) points along (v - w y, w x): its angle is
    # atan(w x / (v - w y)) and its speed the norm
    s = kin.steered
    vx, vy = 0.2 - 0.5 * c[:, 1], 0.5 * c[:, 0]
    np.testing.assert_allclose(turn.delta, np.arctan(vy[s] / vx[s]), atol=1e-12)
    np.testing.assert_allclose(turn.v[s], np.hypot(vx, vy)[s], atol=1e-12)
    fixed = np.setdiff1d(np.arange(6), s)
    np.testing.assert_allclose(turn.v[fixed], vx[fixed], atol=1e-12)


# ------------------------------------------------------------------ contact normals


def test_normals_on_a_tilted_plane_and_with_few_wheels() -> None:
    """All wheels on one plane (joints at zero, body tilted): every estimate is the
    plane's normal R z.  One or two wheels: the body z."""
    R = rotation_from_rpy(0.2, -0.15, 1.0)
    for table in ROVERS.values():
        kin = ChainKinematics(table)
        for method in ("triangle", "plane", "body"):
            n = kin.contact_normals(R, np.zeros(table.n_joints), method)
            np.testing.assert_allclose(n, np.tile(R[:, 2], (table.n_wheels, 1)), atol=1e-12)
    two = JointTable(("a", "b"), np.array([-1, -1]),
                     np.array([_T(0.2, 0.3, 0), _T(-0.2, -0.3, 0)]),
                     np.array([[0, 1.0, 0], [0, 1.0, 0]]), np.array([REVOLUTE] * 2),
                     np.array([0, 1]), np.array([-1, -1]), np.array([0.1, 0.1]))
    kin = ChainKinematics(two)
    Rt = rotation_from_rpy(0.1, 0.1, 0)
    np.testing.assert_allclose(kin.contact_normals(Rt, np.zeros(2)), [Rt[:, 2]] * 2, atol=1e-15)
    np.testing.assert_allclose(kin.contact_normals(Rt, np.zeros(2), "plane"), [Rt[:, 2]] * 2,
                               atol=1e-15)


def test_rocker_bogie_normals_follow_the_bogie() -> None:
    """Left bogie pitched: only the triangles holding a left-bogie wheel tilt.  The right
    front wheel's (itself, the right middle, the left front) stays flat; the left middle
    wheel's (itself, the left rear 0.30 m away rather than the left front 0.33 m, the
    right middle) tilts."""
    kin = ChainKinematics(BOGIE)
    q = np.zeros(BOGIE.n_joints)
    q[BOGIE.names.index("bogie_left_joint")] = 0.2
    n = kin.contact_normals(np.eye(3), q)
    wheel = [BOGIE.names[j] for j in BOGIE.wheels]
    fr, ml = wheel.index("wheel_front_right_joint"), wheel.index("wheel_middle_left_joint")
    np.testing.assert_allclose(n[fr], [0, 0, 1], atol=1e-15)
    assert abs(n[ml, 0]) > 0.05
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-15)


def _T(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = [x, y, z]
    return T


# ------------------------------------------------------------------ bad input


def test_bad_input_is_refused_with_a_message() -> None:
    kin = ChainKinematics(ELDORADO)
    R, q = np.eye(3), np.zeros(10)
    with pytest.raises(KinematicsError, match="joint values"):
        kin.command(R, np.zeros(3), 0.1, 0.0)
    with pytest.raises(KinematicsError, match="joint values"):
        kin.command(R, 0.0, 0.1, 0.0)                  # not broadcast to every joint
    with pytest.raises(KinematicsError, match="attitude"):
        kin.contact_velocities(np.ones(3), q, np.zeros(3), np.zeros(3))
    with pytest.raises(KinematicsError, match="joint values"):
        kin.centre_velocities(R, q, np.zeros(3), np.zeros(3), q_dot=np.zeros(9))
    with pytest.raises(KinematicsError, match="non-finite"):
        kin.command(R, np.full(10, np.nan), 0.1, 0.0)
    with pytest.raises(KinematicsError, match="non-finite"):
        kin.contact_velocities(R, q, [np.nan, 0, 0], np.zeros(3))
    with pytest.raises(KinematicsError, match="non-finite"):
        kin.forward(np.zeros(3), R, np.full(10, np.inf))
    with pytest.raises(KinematicsError, match="non-finite body command"):
        kin.command(R, q, float("inf"), 0.0)
    with pytest.raises(KinematicsError, match="beta: 3 values"):
        kin.command(R, q, 0.1, 0.0, beta=np.zeros(3))
    with pytest.raises(KinematicsError, match="unknown normal method"):
        kin.command(R, q, 0.1, 0.0, normals="flat")
    with pytest.raises(KinematicsError, match="contact normals"):
        kin.contact_velocities(R, q, np.zeros(3), np.zeros(3), normals=np.zeros((3, 3)))
    bad = JointTable(ELDORADO.names, ELDORADO.parent, ELDORADO.origin, ELDORADO.axis,
                     ELDORADO.kind, ELDORADO.wheels, np.array([3, 2, 4, 5]), ELDORADO.radius)
    with pytest.raises(KinematicsError, match="steering_2_joint is not between"):
        ChainKinematics(bad)
    up = ELDORADO.axis.copy()
    up[6] = [0, 0, 1.0]
    with pytest.raises(KinematicsError, match="wheel_1_joint: spin axis"):
        ChainKinematics(JointTable(ELDORADO.names, ELDORADO.parent, ELDORADO.origin, up,
                                   ELDORADO.kind, ELDORADO.wheels, ELDORADO.steering,
                                   ELDORADO.radius))
