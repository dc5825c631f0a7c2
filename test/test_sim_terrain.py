"""Terrain heightfields (slipctl.core.terrain.heightfield): generators, presets, look-up."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slipctl.core.terrain.heightfield import (
    Bump,
    Grid,
    Heightfield,
    bumps,
    flat,
    load_terrain,
    random_rough,
    slope,
    terrain_names,
)
from slipctl.core.validation import ParameterError

SMALL = Grid(x_min=-1.0, x_max=3.0, y_min=-1.0, y_max=1.0, resolution=0.02)


def test_flat_is_zero_with_upward_normal() -> None:
    t = flat(SMALL)
    z, n = t.height_normal([0.0, 1.234, -0.5], [0.0, 0.3, -0.77])
    np.testing.assert_array_equal(z, 0.0)
    np.testing.assert_array_equal(n, [[0.0, 0.0, 1.0]] * 3)


@pytest.mark.parametrize("deg", [9.0, 12.0])
def test_slope_height_and_normal(deg: float) -> None:
    a = math.radians(deg)
    t = slope(a, x_start=0.5, blend=0.4, grid=SMALL)
    # flat before x_start
    assert float(np.abs(t.height(np.linspace(-1.0, 0.5, 20), 0.1)).max()) == 0.0
    # beyond the blend: z = tan(a)*(x - x_start - blend/2) (the smoothstep gradient ramp
    # loses half the blend length), normal (-sin a, 0, cos a)
    x = np.array([1.2, 2.0, 2.7])
    z, n = t.height_normal(x, np.array([-0.3, 0.0, 0.4]))
    np.testing.assert_allclose(z, math.tan(a) * (x - 0.5 - 0.2), atol=1e-12)
    np.testing.assert_allclose(n, [[-math.sin(a), 0.0, math.cos(a)]] * 3, atol=1e-9)
    # the blend is smooth: gradient grows monotonically from 0 to tan(a)
    g = np.gradient(t.heights[0], t.dx)
    blend = g[(np.arange(g.size) * t.dx + t.x0 > 0.5) & (np.arange(g.size) * t.dx + t.x0 < 0.9)]
    assert np.all(np.diff(blend) >= -1e-9)
    # max curvature tan(a)*1.5/blend, so one 2 cm sample changes the gradient by at most
    # 0.075*tan(a): no kink
    assert float(np.abs(np.diff(g)).max()) < 0.08 * math.tan(a)


def test_lookup_is_exact_at_nodes_and_planar_in_triangles() -> None:
    rng = np.random.default_rng(3)
    H = rng.normal(0.0, 0.02, (6, 7))
    t = Heightfield(H, x0=-0.3, y0=0.2, dx=0.1, dy=0.05)
    jj, ii = np.meshgrid(np.arange(6), np.arange(7), indexing="ij")
    np.testing.assert_allclose(t.height(-0.3 + 0.1 * ii, 0.2 + 0.05 * jj), H, atol=1e-15)
    # lower-left triangle of cell (0, 0): z = z00 + u*(z10 - z00) + v*(z01 - z00)
    u, v = 0.3, 0.4
    z, n = t.height_normal(-0.3 + 0.1 * u, 0.2 + 0.05 * v)
    want = H[0, 0] + u * (H[0, 1] - H[0, 0]) + v * (H[1, 0] - H[0, 0])
    assert float(z) == pytest.approx(want, abs=1e-15)
    gx, gy = (H[0, 1] - H[0, 0]) / 0.1, (H[1, 0] - H[0, 0]) / 0.05
    np.testing.assert_allclose(n, np.array([-gx, -gy, 1.0]) / math.sqrt(1 + gx**2 + gy**2))
    # upper-right triangle: z = z11 - (1-u)*(z11 - z01) - (1-v)*(z11 - z10)
    u, v = 0.8, 0.7
    want = H[1, 1] - (1 - u) * (H[1, 1] - H[1, 0]) - (1 - v) * (H[1, 1] - H[0, 1])
    assert float(t.height(-0.3 + 0.1 * u, 0.2 + 0.05 * v)) == pytest.approx(want, abs=1e-15)
    # the normal is perpendicular to the surface: finite differences inside a triangle
    x, y, e = -0.3 + 0.1 * 2.2, 0.2 + 0.05 * 3.1, 1e-6
    z0, n0 = t.height_normal(x, y)
    dzdx = (float(t.height(x + e, y)) - float(z0)) / e
    dzdy = (float(t.height(x, y + e)) - float(z0)) / e
    assert -n0[0] / n0[2] == pytest.approx(dzdx, rel=1e-6)
    assert -n0[1] / n0[2] == pytest.approx(dzdy, rel=1e-6)
    # outside the grid the edge extends flat
    assert float(t.height(-5.0, 0.2)) == pytest.approx(H[0, 0])
    np.testing.assert_array_equal(t.height_normal(-5.0, -5.0)[1], [0.0, 0.0, 1.0])


def test_bumps_under_one_side_only() -> None:
    t = load_terrain("bumped_unsymmetrical")
    x = np.linspace(-1.0, 6.0, 3501)
    left, right = t.height(x, 0.22), t.height(x, -0.22)
    assert float(np.abs(right).max()) == 0.0
    inside = (x > 1.5) & (x < 4.0)
    assert 0.03 <= float(left[inside].max()) <= 0.05
    assert float(np.abs(left[~inside]).max()) == 0.0
    b = bumps((Bump(x=1.0, y=0.0, h=0.04, rx=0.2, ry=0.1),), SMALL)
    assert float(b.height(1.0, 0.0)) == pytest.approx(0.04)
    # raised cosine: half height at half radius
    assert float(b.height(1.1, 0.0)) == pytest.approx(0.02, abs=1e-12)


def test_random_terrain_statistics_and_seed() -> None:
    grid = Grid(x_min=-1.0, x_max=9.0, y_min=-2.0, y_max=2.0, resolution=0.02)
    a = random_rough(0.02, 0.2, seed=5, x_flat=0.0, ramp=1.0, grid=grid)
    b = random_rough(0.02, 0.2, seed=5, x_flat=0.0, ramp=1.0, grid=grid)
    c = random_rough(0.02, 0.2, seed=6, x_flat=0.0, ramp=1.0, grid=grid)
    np.testing.assert_array_equal(a.heights, b.heights)
    assert not np.array_equal(a.heights, c.heights)
    xs = grid.x_min + grid.resolution * np.arange(a.shape[1])
    rough = a.heights[:, xs >= 1.0]
    # RMS is set exactly over the whole (wrapped) field; the windowed part keeps it to
    # sampling error (~15 % for ~ (8 m * 4 m) / (0.2 m)^2 = 800 independent patches)
    assert float(np.sqrt(np.mean(rough**2))) == pytest.approx(0.02, rel=0.15)
    assert float(np.abs(a.heights[:, xs <= 0.0]).max()) == 0.0
    # autocorrelation exp(-r^2/L^2): at lag L it is e^-1 = 0.37, at lag 2L e^-4 = 0.02
    lag = round(0.2 / grid.resolution)
    r1 = float(np.mean(rough[:, :-lag] * rough[:, lag:]) / np.mean(rough**2))
    r2 = float(np.mean(rough[:, :-2 * lag] * rough[:, 2 * lag:]) / np.mean(rough**2))
    assert r1 == pytest.approx(math.exp(-1.0), abs=0.08)
    assert r2 == pytest.approx(math.exp(-4.0), abs=0.08)


def test_presets_extend_far_enough_and_start_flat() -> None:
    names = terrain_names()
    assert {"flat", "slope_9", "slope_12", "bumped_unsymmetrical", "random_rough"} <= set(names)
    for name in names:
        t = load_terrain(name)
        assert t.x_max >= 6.0 and t.x0 <= -1.0, name
        assert t.y0 <= -1.0 and t.y_max >= 1.0, name
        # the rover (wheels at x = +-0.25 m, y = +-0.22 m) starts on flat ground
        X, Y = np.meshgrid(np.linspace(-0.6, 0.6, 25), np.linspace(-0.5, 0.5, 11))
        assert float(np.abs(t.height(X, Y)).max()) == 0.0, name
    assert float(load_terrain("random_rough", seed=1).heights.std()) > 0.0
    assert not np.array_equal(load_terrain("random_rough", seed=1).heights,
                              load_terrain("random_rough", seed=2).heights)


def test_bad_terrains_are_refused() -> None:
    with pytest.raises(ParameterError, match="'terrain' = 'nope' is not allowed"):
        load_terrain("nope")
    with pytest.raises(ParameterError, match=r"slope\.angle"):
        slope(math.radians(60.0))
    with pytest.raises(ParameterError, match="2-D grid"):
        Heightfield(np.zeros(5), 0.0, 0.0, 0.1, 0.1)
    with pytest.raises(ParameterError, match=r"terrain\.dx"):
        Heightfield(np.zeros((3, 3)), 0.0, 0.0, 0.0, 0.1)
    with pytest.raises(ParameterError, match="finite"):
        Heightfield(np.full((3, 3), np.nan), 0.0, 0.0, 0.1, 0.1)
