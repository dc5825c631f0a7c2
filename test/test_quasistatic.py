"""Quasi-static planar model (Eq. 7-13): equilibrium, kinematics, optimum, limits."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from slipctl.core.quasistatic.from_rover import default_planar
from slipctl.core.quasistatic.model import QuasiStaticModel
from slipctl.core.quasistatic.optimal import (
    LOAD_MARGIN,
    equal_slip,
    front_rear_ratio,
    optimal_slips,
    paper_ratio_set,
    ratio_sweep,
)
from slipctl.core.quasistatic.planar import (
    PlanarJoint,
    PlanarPose,
    PlanarRover,
    multiwheel_rover,
    slip_dof,
)
from slipctl.core.rover.params import soil_preset
from slipctl.core.validation import ParameterError

SLOPE = math.radians(9.0)


@pytest.fixture(scope="module")
def rover() -> PlanarRover:
    # The tests' regimes (where the optimum is interior, which T_max binds, which
    # wheel lifts first) were derived on the uncalibrated Ishigami soil; pin it so a
    # recalibration of the preset (slipctl/experiments/studies/calibrate.py) cannot move them.
    return dataclasses.replace(default_planar().planar,
                               soil=soil_preset("lunar_regolith_sim_ishigami2007"))


@pytest.fixture(scope="module")
def model(rover: PlanarRover) -> QuasiStaticModel:
    return QuasiStaticModel(rover)


def slope_frame_residuals(rv: PlanarRover, slope: float, F_N: np.ndarray, F_DP: np.ndarray,
                          M_R: np.ndarray) -> np.ndarray:
    """Equilibrium written independently in the slope frame (x up the slope, z normal).

    Wheel centres at (x_i, 0), gravity G(-sin a, -cos a) at the COM (x_g, z_g):
    sum F_DP = G sin a;  sum F_N = G cos a;
    about the origin: sum x_i F_N + sum M_R - G (x_g cos a - z_g sin a) = 0;
    per massless bogie about its pivot (x_p, z_p):
    sum_i [(x_i - x_p) F_N + z_p F_DP + M_R] = 0.
    """
    G = rv.weight
    x = np.asarray(rv.wheel_x)
    xg, zg = rv.com
    rows = [F_DP.sum() - G * math.sin(slope), F_N.sum() - G * math.cos(slope),
            (x * F_N).sum() + M_R.sum() - G * (xg * math.cos(slope) - zg * math.sin(slope))]
    for j in rv.joints:
        idx = list(j.wheels)
        xp, zp = j.pivot
        rows.append(((x[idx] - xp) * F_N[idx] + zp * F_DP[idx] + M_R[idx]).sum())
    return np.array(rows)


# ------------------------------------------------------------------- Eq. 7
@pytest.mark.parametrize(("n_s", "forces", "dof"), [(2, 3, 1), (3, 5, 2), (4, 7, 3)])
def test_dof_count(n_s: int, forces: int, dof: int) -> None:
    # Eq. 7: delta_f = 3 n_s + 2 (n_s - 2) - 3 (n_s - 1) = 2 n_s - 1; delta_s = n_s - 1
    d = slip_dof(n_s)
    assert (d.unknown_forces, d.slip_dof) == (forces, dof)
    assert (d.n_links, d.n_joints, d.wheel_unknowns) == (n_s - 1, n_s - 2, 3 * n_s)
    # the planar model's own count: n_s + 1 equations in n_s loads + n_s slips
    rv = multiwheel_rover(default_planar().planar, n_s)
    assert 2 * rv.n_s - (rv.n_s + 1) == d.slip_dof
    assert len(rv.joints) == d.n_joints


def test_dof_rejects_bad_count() -> None:
    with pytest.raises(ParameterError, match="1"):
        slip_dof(1)


def test_eldorado2_geometry(rover: PlanarRover) -> None:
    # COM height above the wheel line, from the URDF's inertials (body 24 kg at h + 0.05,
    # rockers 4 kg at h, steering brackets 4 kg at h - 0.1, wheels 8 kg at 0; h = 0.20):
    # (24 * 0.25 + 4 * 0.2 + 4 * 0.1 + 8 * 0) / 40 = 0.18 m
    assert rover.com == pytest.approx((0.0, (24 * 0.25 + 4 * 0.2 + 4 * 0.1) / 40.0))
    assert rover.weight == pytest.approx(40.0 * 9.81)
    assert rover.wheel_x == (0.25, -0.25)
    assert rover.n_wheels == 4


# ------------------------------------------------------------------- Eq. 9-10
def test_sweep_equilibria_meet_residual_and_kinematics(model: QuasiStaticModel,
                                                       rover: PlanarRover) -> None:
    pose = PlanarPose.uniform_slope(SLOPE, 2)
    pts = ratio_sweep(model, pose, paper_ratio_set())
    assert len(pts) == 13
    wm = model.wheel_model
    for p in pts:
        assert p.result.ok, p.result.message
        st = p.result.state
        assert st is not None
        res = slope_frame_residuals(rover, SLOPE, st.F_N, st.F_DP, st.M_R)
        assert np.max(np.abs(res)) < 1e-6 * rover.weight
        assert st.residual < 1e-6
        # pair convention: each planar wheel = 2 physical wheels at half the load
        single = wm.solve_load(st.F_N / 2.0, st.slips)
        np.testing.assert_allclose(st.F_DP, 2.0 * single.F_DP, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(st.torque, single.M_R, rtol=1e-9, atol=1e-12)
        # Eq. 10, first line, uniform slope: 1 - s2 = (omega1/omega2)(1 - s1) while driving
        if st.slips.min() >= 0.0:
            assert 1.0 - st.slips[1] == pytest.approx(p.ratio * (1.0 - st.slips[0]),
                                                      rel=1e-10)
        assert front_rear_ratio(st) == pytest.approx(p.ratio, rel=1e-10)


def test_skid_branch_of_the_slip_relation(model: QuasiStaticModel) -> None:
    # omega1/omega2 = 0.5 on 9 deg: the front skids (s1 < 0).  Eq. 3's skid branch
    # gives v = r_s omega / (1 + s), so (1 - s2) = (omega1/omega2) / (1 + s1)
    r = model.solve_ratios(PlanarPose.uniform_slope(SLOPE, 2), [2.0])
    assert r.ok and r.state is not None
    s1, s2 = r.state.slips
    assert s1 < 0.0 < s2
    assert 1.0 - s2 == pytest.approx(0.5 / (1.0 + s1), rel=1e-10)


def test_energy_factor(model: QuasiStaticModel, rover: PlanarRover) -> None:
    # Eq. 11 on a uniform slope, summed over the 4 physical wheels (2 per planar wheel):
    # E/D = sum_wheels T/(r_s (1 - s)) = 2 sum_i T_i/(r_s (1 - s_i))
    r = model.solve_ratios(PlanarPose.uniform_slope(SLOPE, 2), [1.0 / 1.2])
    assert r.state is not None
    st = r.state
    expect = 2.0 * np.sum(st.torque / (rover.wheel.r_s * (1.0 - st.slips)))
    assert st.energy_per_metre == pytest.approx(expect, rel=1e-12)
    assert st.energy(0.5) == pytest.approx(0.5 * expect, rel=1e-12)
    # it must exceed the potential energy G sin(a) per metre (the soil only dissipates)
    assert st.energy_per_metre > rover.weight * math.sin(SLOPE)


def test_velocity_compensation(model: QuasiStaticModel, rover: PlanarRover) -> None:
    # Eq. 12: omega_i = v / (r_s (1 - s_i)) on a uniform slope
    pose = PlanarPose.uniform_slope(SLOPE, 2)
    w = model.wheel_speeds(pose, [0.2, 0.3], 0.05)
    np.testing.assert_allclose(w, 0.05 / (rover.wheel.r_s * np.array([0.8, 0.7])), rtol=1e-12)


def test_rough_terrain_kinematics_is_eq9(model: QuasiStaticModel) -> None:
    # Eq. 9: v1 cos(theta_r) = v2 cos(beta_r) with theta_r, beta_r the angles between
    # each wheel's travel direction and the body (the line through the wheel centres)
    pose = PlanarPose(pitch=math.radians(5.0), gammas=(math.radians(20.0), math.radians(-4.0)))
    c = model.speed_ratios(pose)
    th, be = pose.gammas[0] - pose.pitch, pose.gammas[1] - pose.pitch
    assert c[0] * math.cos(th) == pytest.approx(c[1] * math.cos(be), rel=1e-12)
    r = model.solve_ratios(pose, [1.0])
    assert r.ok and r.state is not None
    assert r.state.residual < 1e-6
    # world-frame force balance written out: sum F_N n_i + F_DP t_i = (0, G)
    g = np.asarray(pose.gammas)
    st = r.state
    fx = np.sum(-st.F_N * np.sin(g) + st.F_DP * np.cos(g))
    fz = np.sum(st.F_N * np.cos(g) + st.F_DP * np.sin(g))
    assert abs(fx) < 1e-6 * model.rover.weight
    assert fz == pytest.approx(model.rover.weight, rel=1e-9)


def test_uniform_slope_speeds_are_equal(model: QuasiStaticModel) -> None:
    np.testing.assert_allclose(model.speed_ratios(PlanarPose.uniform_slope(SLOPE, 2)),
                               [1.0, 1.0], rtol=1e-12)


# ------------------------------------------------------------------- Eq. 11, 13
def test_optimum_beats_sweep_and_equal_slip(model: QuasiStaticModel) -> None:
    pose = PlanarPose.uniform_slope(SLOPE, 2)
    opt, info = optimal_slips(model, pose)
    eq = equal_slip(model, pose)
    assert opt.ok and eq.ok and info.success
    assert opt.state is not None and eq.state is not None
    assert opt.state.residual < 1e-6
    assert eq.state.slips[0] == pytest.approx(eq.state.slips[1], abs=1e-12)
    e_opt = opt.state.energy_per_metre
    assert e_opt <= eq.state.energy_per_metre
    # no sweep point and no point of a fine ratio scan near the optimum is lower
    r_opt = front_rear_ratio(opt.state)
    scan = [*paper_ratio_set(), *np.linspace(0.97 * r_opt, 1.03 * r_opt, 13)]
    for p in ratio_sweep(model, pose, scan):
        assert p.result.state is not None
        assert e_opt <= p.result.state.energy_per_metre * (1.0 + 1e-9)
    # energy rises on both sides of the optimum over the paper's set
    pts = ratio_sweep(model, pose, paper_ratio_set())
    e = np.array([p.result.state.energy_per_metre for p in pts if p.result.state])
    r = np.array([p.ratio for p in pts])
    assert np.all(np.diff(e[r < r_opt]) < 0.0) and np.all(np.diff(e[r > r_opt]) > 0.0)


def test_flat_ground_optimum_is_equal_slip_by_symmetry(rover: PlanarRover) -> None:
    # On 0 deg with the COM mid-wheelbase the two axles are mirror images except for the
    # load transfer sum(M_R)/(2 l) of the resistance couples.  Make it vanish with a long
    # wheelbase (l = 25 m: the transfer is ~0.02 % of the load): the optimum must then be
    # equal slip, and with the real wheelbase it may deviate only by that small asymmetry.
    long = dataclasses.replace(rover, wheel_x=(25.0, -25.0))
    for rv, tol in ((long, 2e-4), (rover, 1e-2)):
        m = QuasiStaticModel(rv)
        pose = PlanarPose.uniform_slope(0.0, 2)
        opt, _ = optimal_slips(m, pose)
        eq = equal_slip(m, pose)
        assert opt.ok and eq.ok and opt.state is not None and eq.state is not None
        assert abs(opt.state.slips[0] - opt.state.slips[1]) < tol
        assert opt.state.energy_per_metre <= eq.state.energy_per_metre
        assert opt.state.energy_per_metre == pytest.approx(eq.state.energy_per_metre,
                                                           rel=tol * 1e-2)
    # and the asymmetry of the real wheelbase is not zero (the test above can fail)
    m = QuasiStaticModel(rover)
    opt, _ = optimal_slips(m, PlanarPose.uniform_slope(0.0, 2))
    assert opt.state is not None
    assert abs(opt.state.slips[0] - opt.state.slips[1]) > 10 * 2e-4


@pytest.mark.parametrize("t_max", [3.0, 2.6])
def test_optimiser_respects_torque_limit(rover: PlanarRover, t_max: float) -> None:
    # at equal slip the rear wheels need 3.33 N*m (9 deg): with T_max below that the
    # unconstrained optimum is infeasible; the optimiser must shift pull to the front.
    # (The largest torque is smallest, 2.53 N*m, near omega1/omega2 = 1.26: 2.6 is feasible.)
    rv = dataclasses.replace(rover, t_max=t_max)
    m = QuasiStaticModel(rv)
    pose = PlanarPose.uniform_slope(SLOPE, 2)
    eq = equal_slip(m, pose)
    assert eq.status == "torque_limit"
    opt, _ = optimal_slips(m, pose)
    assert opt.ok, opt.message
    assert opt.state is not None
    assert np.all(np.abs(opt.state.torque) <= t_max + 1e-12)
    assert np.all(opt.state.F_N >= 0.0)
    assert opt.state.residual < 1e-6
    assert abs(opt.state.torque).max() == pytest.approx(t_max, rel=1e-4)  # active


@pytest.mark.slow
def test_optimiser_never_returns_violating_point(rover: PlanarRover) -> None:
    # A COM 1.03 m high on 12 deg: the front's share G cos(a)/2 is less than the slope
    # moment G sin(a) z_G/(2 l) plus the couples' sum(M_R)/(2 l), so F_N1 < 0 at every
    # ratio (F_N1 changes by < 0.1 N over omega1/omega2 in [0.3, 3]): the optimiser must
    # not report a feasible point.  1.00 m: everything stays on the ground.  1.08 m: not
    # even the force balance closes.  T_max of 1 and 2.5 N*m on 9 deg: below the
    # 2.53 N*m the best distribution needs.  Whatever comes back "ok" meets every limit.
    cases = [(dataclasses.replace(rover, com=(0.0, 1.03)), 12.0, ("lift_off", "lift_off")),
             (dataclasses.replace(rover, com=(0.0, 1.00)), 12.0, ("ok", "ok")),
             (dataclasses.replace(rover, com=(0.0, 1.08)), 12.0,
              ("no_equilibrium", "no_equilibrium")),
             (dataclasses.replace(rover, t_max=1.0), 9.0, ("torque_limit", "torque_limit")),
             (dataclasses.replace(rover, t_max=2.5), 9.0, ("torque_limit", "torque_limit"))]
    for rv, deg, expect in cases:
        m = QuasiStaticModel(rv)
        pose = PlanarPose.uniform_slope(math.radians(deg), 2)
        opt, _ = optimal_slips(m, pose)
        assert (equal_slip(m, pose).status, opt.status) == expect
        if opt.ok:
            assert opt.state is not None
            assert np.all(opt.state.F_N / rv.weight >= LOAD_MARGIN * (1 - 1e-6))
            assert np.all(np.abs(opt.state.torque) <= rv.t_max)
            assert opt.state.residual < 1e-6
        else:
            assert opt.message.startswith("no equilibrium")
            assert opt.state is None or np.all(np.isfinite(opt.state.F_N))
        if expect[0] == "no_equilibrium":
            assert "wheel 1 would leave the ground" in opt.message


def test_too_steep_is_a_clear_no_equilibrium(model: QuasiStaticModel) -> None:
    pose = PlanarPose.uniform_slope(math.radians(35.0), 2)
    for r in (model.solve_ratios(pose, [1.0]), equal_slip(model, pose),
              optimal_slips(model, pose)[0]):
        assert r.status == "no_equilibrium"
        assert not r.ok
        assert r.state is None
        assert "cannot climb" in r.message
    pts = ratio_sweep(model, pose, [0.5, 1.0, 2.0])
    assert all(p.result.status == "no_equilibrium" for p in pts)


def test_downhill_brakes(model: QuasiStaticModel) -> None:
    # -5 deg: gravity pulls the rover on, so the net drawbar pull is negative (braking)
    r = equal_slip(model, PlanarPose.uniform_slope(math.radians(-5.0), 2))
    assert r.ok and r.state is not None
    assert r.state.F_DP.sum() == pytest.approx(-model.rover.weight * math.sin(math.radians(5.0)),
                                               rel=1e-9)
    assert r.state.slips[0] < 0.0


# ------------------------------------------------------------------- 6 and 8 wheels
@pytest.mark.parametrize("n_s", [3, 4])
def test_multiwheel_equilibrium_and_optimum(rover: PlanarRover, n_s: int) -> None:
    rv = multiwheel_rover(rover, n_s)
    m = QuasiStaticModel(rv)
    pose = PlanarPose.uniform_slope(SLOPE, n_s)
    eq = equal_slip(m, pose)
    opt, _ = optimal_slips(m, pose)
    assert eq.ok and opt.ok
    for st in (eq.state, opt.state):
        assert st is not None
        res = slope_frame_residuals(rv, SLOPE, st.F_N, st.F_DP, st.M_R)
        assert res.size == n_s + 1
        assert np.max(np.abs(res)) < 1e-6 * rv.weight
    assert opt.state is not None and eq.state is not None
    assert opt.state.energy_per_metre <= eq.state.energy_per_metre
    # the extra wheels share the load: more wheels, lower load each, every one on the ground
    assert np.all(opt.state.F_N > 0.0)
    # a sweep with the other slips tied to wheel 2 has the right omega_1/omega_2
    p = ratio_sweep(m, pose, [1.1])[0]
    assert p.result.state is not None
    assert front_rear_ratio(p.result.state) == pytest.approx(1.1, rel=1e-10)
    np.testing.assert_allclose(p.result.state.slips[1:], p.result.state.slips[1], atol=1e-12)


def test_joint_pose_moves_bogie_wheels(rover: PlanarRover) -> None:
    rv = multiwheel_rover(rover, 3)
    m = QuasiStaticModel(rv)
    # bogie rotated nose-up by 0.1 rad about its pivot: wheel 2 rises, wheel 3 drops
    p, _, _, _ = m.world_points(PlanarPose(0.0, (0.0, 0.0, 0.0), (0.1,)))
    q = rv.joints[0].pivot
    for i in (1, 2):
        r0 = np.array([rv.wheel_x[i] - q[0], -q[1]])
        assert np.linalg.norm(p[i] - q) == pytest.approx(np.linalg.norm(r0), rel=1e-12)
    assert p[1, 1] > 0.0 > p[2, 1]
    assert p[0].tolist() == [rv.wheel_x[0], 0.0]


# ------------------------------------------------------------------- validation
def test_validation(rover: PlanarRover, model: QuasiStaticModel) -> None:
    with pytest.raises(ParameterError, match="passive joints"):
        dataclasses.replace(rover, wheel_x=(0.3, 0.0, -0.3))
    with pytest.raises(ParameterError, match="decreasing"):
        dataclasses.replace(rover, wheel_x=(-0.25, 0.25))
    with pytest.raises(ParameterError, match="overlap"):
        dataclasses.replace(rover, wheel_x=(0.4, 0.2, 0.0, -0.2),
                            joints=(PlanarJoint((0.3, 0.0), (0, 1)),
                                    PlanarJoint((0.1, 0.0), (1, 2))))
    with pytest.raises(ParameterError, match="ratios"):
        model.solve_ratios(PlanarPose.uniform_slope(SLOPE, 2), [-1.0])
    with pytest.raises(ParameterError, match="gammas"):
        PlanarPose(0.0, (0.0, math.radians(75.0)))
