"""The wheel-soil model (Eq. 1, 2, 4): physics checks and the adaptive-quadrature reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slipctl.core.rover.params import SoilParams, WheelParams, soil_preset, wheel_preset
from slipctl.core.terramechanics.wheel import (
    LoadError,
    SlipRangeError,
    WheelSoilModel,
    simplified_resistance_torque,
)
from test.support.terramechanics_ref import ReferenceModel

WHEEL = WheelParams(r=0.092, b=0.11, h=0.010, n_lugs=30, lambda_s=0.5, name="test")
# A cohesive soil with slip-sinkage and rebound, so every term of the model is live.
SOIL = SoilParams(k_c=1370.0, k_phi=814000.0, n0=0.8, n1=0.3, c=800.0,
                  phi=math.radians(37.2), K=0.012, c1=0.40, c2=0.15, c3=0.1, K_y=0.013)


@pytest.fixture(scope="module")
def model() -> WheelSoilModel:
    return WheelSoilModel(WHEEL, SOIL)


def test_zero_sinkage_gives_zero_force(model: WheelSoilModel) -> None:
    # theta1 = 0: the contact arc [theta2, theta1] = [0, 0] is empty, every integral is 0
    f = model.forces(0.0, 0.3, 0.2)
    assert (float(f.F_N), float(f.F_DP), float(f.M_R), float(f.F_L)) == (0.0, 0.0, 0.0, 0.0)
    st = model.solve_load(0.0, 0.3)
    assert float(st.sinkage) == 0.0
    assert float(st.F_DP) == 0.0
    assert bool(st.converged)


@pytest.mark.parametrize("soil_name", ["hit_lss1_ding2015", "lunar_soil_ding2015",
                                       "dry_sand_ding2015", "lunar_regolith_sim_ishigami2007"])
def test_load_solve_meets_the_load(soil_name: str) -> None:
    m = WheelSoilModel(wheel_preset("ElDoradoII"), soil_preset(soil_name))
    W = np.linspace(5.0, 60.0, 12)[:, None] * np.ones((1, 9))
    s = np.linspace(-0.6, 0.9, 9)[None, :] * np.ones((12, 1))
    st = m.solve_load(W, s)
    assert st.F_N.shape == (12, 9)
    assert st.converged.all()
    np.testing.assert_allclose(st.F_N, W, rtol=1e-6)


def test_overload_is_flagged_not_faked(model: WheelSoilModel) -> None:
    # F_N at theta1 = pi/2 (sunk to the axle) bounds what the soil bears
    f_max = float(model.forces(math.pi / 2, 0.2).F_N)
    st = model.solve_load(2.0 * f_max, 0.2)
    assert not bool(st.converged)
    assert float(st.F_N) < 2.0 * f_max


def test_cohesionless_soil_at_zero_slip_resists(model: WheelSoilModel) -> None:
    # At s = 0, j = r_s[(theta1 - theta) - (sin theta1 - sin theta)] is second order in
    # the arc, so tau ~ 0, while r*sigma*sin(theta) > 0 in front: F_DP = -compaction < 0.
    soil = SoilParams(**{**SOIL.symbols(), "c": 0.0})
    st = WheelSoilModel(WHEEL, soil).solve_load(30.0, 0.0)
    assert float(st.F_DP) < 0.0


@pytest.mark.parametrize("soil_name", ["hit_lss1_ding2015", "lunar_soil_ding2015"])
def test_pull_and_torque_rise_with_slip(soil_name: str) -> None:
    m = WheelSoilModel(wheel_preset("Wh31"), soil_preset(soil_name))
    s = np.linspace(0.0, 0.6, 31)
    st = m.solve_load(np.full(s.shape, 100.0), s)
    assert np.all(np.diff(st.F_DP) > 0.0)
    assert np.all(np.diff(st.M_R) > 0.0)


def test_skid_branch_is_continuous_at_zero(model: WheelSoilModel) -> None:
    a = model.solve_load(30.0, 1e-7)
    b = model.solve_load(30.0, -1e-7)
    for name in ("F_DP", "M_R", "sinkage"):
        assert float(getattr(a, name)) == pytest.approx(float(getattr(b, name)),
                                                        rel=1e-4, abs=1e-6)


def test_skid_brakes(model: WheelSoilModel) -> None:
    # A skidding wheel (s < 0) is dragged: negative pull and a negative (braking) moment.
    st = model.solve_load(30.0, -0.4)
    assert float(st.F_DP) < 0.0
    assert float(st.M_R) < 0.0


def test_lateral_force_opposes_slip_angle(model: WheelSoilModel) -> None:
    f = model.forces(np.full(3, 0.4), 0.2, np.array([-0.2, 0.0, 0.2]))
    assert float(f.F_L[1]) == 0.0
    assert f.F_L[2] < 0.0 < f.F_L[0]
    assert float(f.F_L[0]) == pytest.approx(-float(f.F_L[2]))


def test_batch_equals_one_by_one(model: WheelSoilModel) -> None:
    rng = np.random.default_rng(3)
    W, s = rng.uniform(5.0, 50.0, 6), rng.uniform(-0.5, 0.9, 6)
    batch = model.solve_load(W, s)
    for i in range(6):
        one = model.solve_load(W[i], s[i])
        assert float(one.M_R) == pytest.approx(float(batch.M_R[i]), rel=1e-12)


def test_matches_adaptive_quadrature_reference(model: WheelSoilModel) -> None:
    # The reference integrates the same equations with scipy quad and solves with brentq;
    # the Gauss-Legendre model must stay within 0.5 % on F_DP and M_R (issue goal).
    ref = ReferenceModel(WHEEL, SOIL)
    for W, s in [(10.0, 0.05), (30.0, 0.2), (45.0, 0.5), (20.0, 0.85), (25.0, -0.3)]:
        st = model.solve_load(W, s)
        r = ref.solve_load(W, s)
        assert float(st.theta1) == pytest.approx(r.theta1, rel=1e-3)
        assert float(st.F_DP) == pytest.approx(r.F_DP, rel=5e-3, abs=1e-3 * W)
        assert float(st.M_R) == pytest.approx(r.M_R, rel=5e-3)


def test_eq2_closed_form_is_close_to_the_integral(model: WheelSoilModel) -> None:
    st = model.solve_load(np.full(5, 30.0), np.linspace(0.1, 0.7, 5))
    m2 = simplified_resistance_torque(st.F_DP, st.F_N, st.theta1, st.theta_m, st.theta2,
                                      WHEEL.r_s)
    # Eq. 2 replaces the stress distributions by their linear approximations: a few
    # percent is what such a closed form buys; far more would mean a wrong A, B or C.
    np.testing.assert_allclose(m2, st.M_R, rtol=0.05)


@pytest.mark.parametrize("bad", [float("nan"), 1.5, -1.2])
def test_bad_slip_is_refused(model: WheelSoilModel, bad: float) -> None:
    with pytest.raises(SlipRangeError, match=repr(bad)):
        model.solve_load(10.0, bad)


@pytest.mark.parametrize("bad", [float("inf"), -3.0])
def test_bad_load_is_refused(model: WheelSoilModel, bad: float) -> None:
    with pytest.raises(LoadError, match=repr(bad)):
        model.solve_load(bad, 0.2)


def test_stresses_vanish_at_the_arc_ends(model: WheelSoilModel) -> None:
    t1 = 0.4
    tm, t2, _ = (float(v) for v in model.angle_laws(t1, 0.3))
    sigma, tau = model.stresses(np.array([t2, tm, t1]), t1, 0.3)
    assert sigma[0] == pytest.approx(0.0, abs=1e-9)
    assert sigma[2] == pytest.approx(0.0, abs=1e-9)
    assert sigma[1] > 0.0
    assert tau[2] == pytest.approx(0.0, abs=1e-9)   # j(theta1) = 0
