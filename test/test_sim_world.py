"""The pybullet world (sim_bridge.world): URDF, terrain consistency, settling, slip, slopes,
the rocker differential and determinism."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pybullet as pb
import pytest
from scipy.optimize import brentq

from sim_bridge.config import SimConfig
from sim_bridge.rover import sim_rover
from sim_bridge.state import SimState
from sim_bridge.world import SimWorld
from slipctl.core.terramechanics.wheel import WheelSoilModel
from slipctl.core.validation import ParameterError
from slipctl.paths import config_dir
from test.support import eldorado_closed_form as kin

ROVER = sim_rover("")                      # the simulator's default rover, El-Dorado II
RS = ROVER.wheel.r_s
OMEGA = 2.0  # rad/s, wheel speed of the driving tests (u = r_s*omega = 0.194 m/s)


def _drive(cfg: SimConfig, seconds: float, omega: float = OMEGA) -> tuple[SimWorld, SimState]:
    w = SimWorld(cfg)
    w.set_wheel_velocity_targets([omega] * 4)
    w.step(round(seconds / w.dt))
    return w, w.state()


@pytest.fixture(scope="module")
def flat_run() -> tuple[SimState, SimState]:
    """Drive on flat ground at OMEGA: the states at 5 s and 6 s."""
    w = SimWorld(SimConfig())
    w.set_wheel_velocity_targets([OMEGA] * 4)
    w.step(5000)
    a = w.state()
    w.step(1000)
    b = w.state()
    w.close()
    return a, b


def test_the_committed_urdf_is_el_dorado_ii() -> None:
    # config/rovers/eldorado2.urdf is the source of El-Dorado II (its generator went
    # with the rover preset, issue 27); test_rover_file checks its geometry
    root = ET.fromstring((config_dir() / "rovers" / "eldorado2.urdf").read_text())
    joints = {j.get("name"): j.get("type") for j in root.iter("joint")}
    assert joints == {**dict.fromkeys(kin.ROCKER_JOINTS, "revolute"),
                      **dict.fromkeys(kin.STEERING_JOINTS, "revolute"),
                      **dict.fromkeys(kin.WHEEL_JOINTS, "continuous")}
    mass = sum(float(m.get("value", "0")) for m in root.iter("mass"))
    assert mass == pytest.approx(kin.MASS)  # 24 + 2 x 2 + 4 x 1 + 4 x 2 = 40 kg
    assert ROVER.mass == pytest.approx(kin.MASS)
    # 30 lugs per wheel
    wheel = next(lk for lk in root.iter("link") if lk.get("name") == "wheel_1")
    assert sum(1 for v in wheel.iter("visual") if v.find("geometry/box") is not None) == 30


def test_joints_are_found_by_name_and_wheels_sit_where_the_urdf_says() -> None:
    with SimWorld(SimConfig()) as w:
        s = w.state()
        assert s.joint_names == (*kin.ROCKER_JOINTS, *kin.STEERING_JOINTS, *kin.WHEEL_JOINTS)
        # wheel centres at base_link + (+-l, +-d, -h), order 1 FL, 2 RL, 3 RR, 4 FR
        c = w.client_id
        centres = np.array([pb.getLinkState(w.body_id, w.joint_index(n),
                                            physicsClientId=c)[4] for n in ROVER.wheel_joints])
        np.testing.assert_allclose(centres - s.position, kin.OFFSETS,
                                   atol=1e-9)
        with pytest.raises(KeyError, match="no joint 'nope'"):
            s.joint("nope")
        with pytest.raises(ParameterError, match="no joint"):
            w.joint_index("nope")


@pytest.mark.parametrize("terrain", ["random_rough", "slope_12", "bumped_unsymmetrical"])
def test_pybullet_heightfield_equals_the_numpy_terrain(terrain: str) -> None:
    with SimWorld(SimConfig(terrain=terrain)) as w:
        rng = np.random.default_rng(1)
        pts = np.c_[rng.uniform(-1.4, 6.9, 400), rng.uniform(-1.4, 1.4, 400)]
        pts = pts[(np.abs(pts[:, 0]) > 0.5) | (np.abs(pts[:, 1]) > 0.4)]  # not the rover
        res = pb.rayTestBatch([[x, y, 3.0] for x, y in pts], [[x, y, -1.0] for x, y in pts],
                              physicsClientId=w.client_id)
        assert all(r[0] == w.ground_id for r in res)
        z, n = w.terrain.height_normal(pts[:, 0], pts[:, 1])
        # pybullet stores the heights as float32: ~1e-7 relative of the 1.3 m range
        np.testing.assert_allclose([r[3][2] for r in res], z, atol=1e-6)
        np.testing.assert_allclose([r[4] for r in res], n, atol=1e-5)


def test_rover_settles_on_flat_ground_and_stays_still() -> None:
    # dropped from 1 cm above its static pose
    with SimWorld(SimConfig(start_clearance=0.01)) as w:
        w.step(1500)
        a = w.state()
        w.step(1000)
        b = w.state()
    # static share of the weight: symmetric layout (body CoM over the pivot midpoint,
    # rockers coupled), so each wheel carries G/4 = 40 kg * 9.81 / 4 = 98.1 N
    share = ROVER.weight() / 4
    np.testing.assert_allclose(b.wheels.terramechanics[:, 0], share, rtol=0.02)
    np.testing.assert_allclose(b.wheels.wrench[:, 2], share, rtol=0.02)
    assert float(np.abs(b.position - a.position).max()) < 1e-5  # still over 1 s
    assert float(np.abs(b.linear_velocity).max()) < 1e-5
    assert float(np.abs(b.angular_velocity).max()) < 1e-5
    # no tangential forces at rest, no motor work
    np.testing.assert_allclose(b.wheels.wrench[:, [0, 1, 4]], 0.0, atol=1e-9)
    assert abs(b.effective_work) < 1e-3
    # the IMU reads +g up at rest
    np.testing.assert_allclose(b.imu_linear_acceleration, [0.0, 0.0, 9.81], atol=1e-3)


def test_flat_ground_speed_follows_eq3_and_the_quasistatic_slip(
        flat_run: tuple[SimState, SimState]) -> None:
    a, b = flat_run
    s_truth = b.wheels.slip
    v = float(b.linear_velocity_body[0])
    # body speed = r_s*omega*(1 - s) (driving) or r_s*omega/(1 + s) (skid, Eq. 3)
    u = RS * OMEGA
    s_body = (u - v) / max(u, v)
    np.testing.assert_allclose(s_truth, s_body, atol=1e-3)
    # steady state: s solves sum F_DP = 0 with G/4 per wheel (no drag on flat ground);
    # the lugged-wheel model gives a small positive F_DP at s = 0, hence s* < 0
    m = WheelSoilModel(ROVER.wheel, ROVER.soil)
    s_star = brentq(lambda x: float(m.solve_load(ROVER.weight() / 4, x).F_DP), -0.2, 0.2)
    np.testing.assert_allclose(s_truth, s_star, atol=1e-3)
    # steady: speed constant, the motor torque balances the resistance moment
    assert float(b.linear_velocity_body[0]) == pytest.approx(
        float(a.linear_velocity_body[0]), abs=1e-5)
    np.testing.assert_allclose(b.joint_effort[-4:], b.wheels.terramechanics[:, 2], rtol=1e-3)
    # effective work over the last second = sum T_i*omega_i * 1 s
    rate = float(np.sum(b.joint_effort[-4:] * b.joint_velocity[-4:]))
    assert b.effective_work - a.effective_work == pytest.approx(rate * 1.0, rel=1e-3)
    np.testing.assert_allclose(b.joint_velocity[-4:], OMEGA, atol=1e-4)  # motor tracking


def test_slope_slip_exceeds_flat_slip(flat_run: tuple[SimState, SimState]) -> None:
    # slope_12 starts at x = 0.6 m (blend 0.4 m); after 9 s the rover (x ~ 1.5 m) has
    # all wheels on the 12 degree grade. Quasi-statically each wheel must pull
    # (G/4)*sin(12 deg) = 20.4 N, which the preset soil (c3 = 0.61) gives at s ~ 0.4
    # (single wheel at G/4: 0.42; flat ground: s ~ 0.08).
    w, s = _drive(SimConfig(terrain="slope_12"), 9.0)
    w.close()
    assert float(s.position[0]) > 1.3
    flat_slip = float(np.mean(flat_run[1].wheels.slip))
    assert float(np.min(s.wheels.slip)) > flat_slip + 0.15
    assert 0.3 < float(np.mean(s.wheels.slip)) < 0.5
    # it climbs: torques within t_max
    assert float(np.max(np.abs(s.joint_effort[-4:]))) < ROVER.t_max
    assert float(s.linear_velocity_body[0]) > 0.1


def test_rocker_differential_keeps_body_pitch_at_the_rocker_mean() -> None:
    # bumps under the left wheels only: the left rocker swings, the right mirrors it
    w, _ = _drive(SimConfig(terrain="bumped_unsymmetrical", start_x=1.2), 0.0)
    swing = 0.0
    for _ in range(30):
        w.step(100)
        s = w.state()
        q_l, q_r = s.joint_position[0], s.joint_position[1]
        assert abs(q_l + q_r) < 1e-3
        swing = max(swing, abs(q_l))
    w.close()
    assert swing > 0.02


def test_runs_are_bit_for_bit_repeatable() -> None:
    def run(seed: int) -> list[SimState]:
        with SimWorld(SimConfig(terrain="random_rough", seed=seed, start_x=0.8)) as w:
            out = []
            for k in range(4):
                w.set_wheel_velocity_targets([2.0, 2.1 + 0.1 * k, 1.9, 2.0])
                w.set_steering_targets([0.05 * k, 0.0, 0.0, -0.05 * k])
                w.step(500)
                out.append(w.state())
            return out

    def flat_arrays(s: SimState) -> np.ndarray:
        parts = [np.atleast_1d(v).ravel() for k, v in vars(s).items()
                 if isinstance(v, np.ndarray | float)]
        parts += [np.ravel(v) for v in vars(s.wheels).values()]
        return np.concatenate(parts)

    a, b, c = run(3), run(3), run(4)
    # on the rough part: the wheels see different ground, nothing blew up
    assert float(np.ptp(a[-1].wheels.sinkage)) > 1e-3
    assert np.all(np.isfinite(flat_arrays(a[-1])))
    assert float(np.abs(a[-1].linear_velocity[2])) < 0.2
    for sa, sb in zip(a, b, strict=True):
        assert flat_arrays(sa).tobytes() == flat_arrays(sb).tobytes()
    assert flat_arrays(a[-1]).tobytes() != flat_arrays(c[-1]).tobytes()


def test_commands_are_validated_and_limited() -> None:
    with SimWorld(SimConfig()) as w:
        with pytest.raises(ValueError, match="finite"):
            w.set_wheel_velocity_targets([1.0, math.nan, 1.0, 1.0])
        with pytest.raises(ValueError, match="4 values"):
            w.set_steering_targets([0.1, 0.2])
        with pytest.raises(ValueError, match="n_steps"):
            w.step(-1)
        # clipped to omega_max = 3 rad/s and steering_limit = 1.2 rad
        w.set_wheel_velocity_targets([10.0, 10.0, 10.0, 10.0])
        w.set_steering_targets([2.0, -2.0, 0.3, 0.0])
        w.step(3000)
        s = w.state()
        np.testing.assert_allclose(s.joint_velocity[-4:], ROVER.omega_max, atol=1e-3)
        np.testing.assert_allclose(s.joint_position[2:6], [1.2, -1.2, 0.3, 0.0], atol=0.02)
        assert s.time == pytest.approx(3.0)
    with pytest.raises(ParameterError, match=r"sim\.contact"):
        SimConfig(contact="magic")


def test_rigid_mode_runs_the_same_multibody_on_bare_contact() -> None:
    # bare pybullet contact: the wheels rest on the heightfield (no sinkage), so
    # base_link stays about r + h = 0.292 m above the ground
    with SimWorld(SimConfig(contact="rigid")) as w:
        w.step(200)
        s = w.state()
    assert float(s.position[2]) == pytest.approx(ROVER.wheel.r + kin.H, abs=0.01)
    np.testing.assert_array_equal(s.wheels.terramechanics, 0.0)
