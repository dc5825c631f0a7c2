"""Soil regions of the simulated ground (sim_bridge.contact.SoilPatch): each wheel's
forces come from the soil at its contact point.  Pure computation, no pybullet."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from sim_bridge.config import SimConfig, soil_patches
from sim_bridge.contact import SoilPatch, WheelContact, soil_regions
from slipctl.core.rover.rover_file import default_rover
from slipctl.core.terrain.heightfield import Grid, flat
from slipctl.core.terramechanics.wheel import WheelSoilModel
from slipctl.core.validation import ParameterError

ROVER = default_rover()
MODEL = WheelSoilModel(ROVER.wheel, ROVER.soil)
R, RS = ROVER.wheel.r, ROVER.wheel.r_s
GRID = Grid(x_min=-2.0, x_max=2.0, y_min=-2.0, y_max=2.0, resolution=0.02)
#: another soil: phi x 1.12, K x 0.7, c 0.5 kPa (the soil study's flat case)
OTHER = replace(ROVER.soil, name="other", phi=ROVER.soil.phi * 1.12, K=ROVER.soil.K * 0.7,
                c=500.0)


def _links(x: np.ndarray, sink: float, slip: float) -> np.ndarray:
    """Four wheels at x [m] (y apart), sunk ``sink`` [m] on flat ground, rolling along
    +x at 0.05 m/s with slip ``slip`` (Eq. 3: omega = v / (r_s (1 - s)))."""
    out = np.zeros((4, 13))
    out[:, 0], out[:, 1], out[:, 2] = x, np.arange(4) * 0.5 - 0.75, R - sink
    out[:, 6] = 1.0
    out[:, 7] = 0.05
    out[:, 11] = 0.05 / (RS * (1.0 - slip))
    return out


def test_each_wheel_takes_the_soil_at_its_contact_point() -> None:
    # a boundary at x = 0.3 m: the wheels at -0.5 and 0.29 on the rover's soil, those at
    # 0.31 and 1.5 on OTHER; the contact point on flat ground is straight under the
    # centre, so the region is the centre's x against 0.3
    patch = SoilPatch(0.3, math.inf, OTHER)
    c = WheelContact(MODEL, flat(GRID), patches=(patch,))
    x = np.array([-0.5, 0.29, 0.31, 1.5])
    c.compute(_links(x, 0.015, 0.2))
    np.testing.assert_array_equal(c.region, [0, 0, 1, 1])
    t1 = np.full(4, math.acos(1.0 - 0.015 / R))
    own = MODEL.forces(t1, 0.2, 0.0)
    other = WheelSoilModel(ROVER.wheel, OTHER).forces(t1, 0.2, 0.0)
    want = np.where(c.region == 1, other.M_R, own.M_R)
    # the applied torque about the axle is -M_R (module doc, step 5)
    np.testing.assert_allclose(c.torque[:, 1], -want, rtol=1e-12)
    np.testing.assert_allclose(c.force[:, 0], np.where(c.region == 1, other.F_DP, own.F_DP),
                               rtol=1e-12)
    # the two soils differ enough that this test tells them apart (phi + 12 %)
    assert abs(other.M_R[0] - own.M_R[0]) > 0.05 * abs(own.M_R[0])


def test_without_patches_nothing_changes() -> None:
    a = WheelContact(MODEL, flat(GRID))
    b = WheelContact(MODEL, flat(GRID), patches=(SoilPatch(5.0, 6.0, OTHER),))
    links = _links(np.array([-0.5, 0.0, 0.5, 1.0]), 0.015, 0.3)
    a.compute(links)
    b.compute(links)
    np.testing.assert_array_equal(a.raw, b.raw)
    np.testing.assert_array_equal(b.region, 0)


def test_regions_later_patch_wins_and_ends_are_half_open() -> None:
    p1, p2 = SoilPatch(0.0, 2.0, OTHER), SoilPatch(1.0, 1.5, ROVER.soil)
    got = soil_regions(np.array([-0.1, 0.0, 1.0, 1.49, 1.5, 2.0]), (p1, p2))
    np.testing.assert_array_equal(got, [0, 1, 2, 2, 1, 0])


def test_soil_patches_text() -> None:
    got = soil_patches("[{x_from: 5.0, soil: {phi: 0.7, K: 0.025, c: 500.0, k_c: 1370, "
                       "k_phi: 814000, n0: 1.0, n1: 0.0, c1: 0.4, c2: 0.15, c3: 0.61}}]")
    assert len(got) == 1 and got[0].x_from == 5.0 and got[0].x_to == math.inf
    assert got[0].soil.phi == pytest.approx(0.7)
    assert soil_patches("") == ()
    cfg = SimConfig(soil_patches=got)
    assert cfg.soil_patches == got
    for bad in ("{x_from: 1}", "[{x_from: 1.0}]", "[{x_from: 1.0, soil: nosuchsoil}]",
                "[{x_from: 2.0, x_to: 1.0, soil: {phi: 0.7}}]",
                "[{x_from: 1.0, soil: {}, extra: 2}]", "[: bad"):
        with pytest.raises(ParameterError):
            soil_patches(bad)


def test_the_simulated_world_reports_the_soil_under_each_wheel() -> None:
    from sim_bridge.world import SimWorld

    # a patch over the whole start area (x in [-10, 10) m): every wheel stands on it
    # from the first step, and the model's forces are those of OTHER
    patch = SoilPatch(-10.0, 10.0, OTHER)
    with SimWorld(SimConfig(soil_patches=(patch,))) as w:
        w.step(20)
        st = w.state()
    np.testing.assert_array_equal(st.wheels.soil_region, [1, 1, 1, 1])
    with SimWorld(SimConfig()) as w:
        w.step(20)
        np.testing.assert_array_equal(w.state().wheels.soil_region, [0, 0, 0, 0])
