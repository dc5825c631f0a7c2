"""Terrain families: presets with parameters in one string, validated, presets unchanged."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.parameter import Parameter

from slipctl.core.terrain.family import parse_terrain, terrain_text
from slipctl.core.terrain.heightfield import load_terrain
from slipctl.core.validation import ParameterError
from test.rosutil import ros_context

BUMPY = "bumped_unsymmetrical"
LEFT = 0.22            # the preset's bumps lie under the left track, y = +0.22 m


def _h(name: str, x: float, y: float = LEFT, seed: int | None = None) -> float:
    return float(load_terrain(name, seed=seed).height(x, y))


def test_preset_is_unchanged_and_neutral_parameters_change_nothing() -> None:
    # raised-cosine bumps: the peak of the 5 cm bump at x = 2.7 m is exactly its height
    assert _h(BUMPY, 2.7) == pytest.approx(0.050, abs=1e-12)
    base = load_terrain(BUMPY).heights
    same = load_terrain(f"{BUMPY}?h_scale=1&spacing=0.8&grade_deg=0").heights
    np.testing.assert_allclose(same, base, atol=1e-12)    # the preset spacing is 0.8 m


def test_bump_height_and_spacing() -> None:
    # the preset's bumps do not overlap (1.9 + 0.25 < 2.7 - 0.30), so heights double exactly
    np.testing.assert_allclose(load_terrain(f"{BUMPY}?h_scale=2").heights,
                               2.0 * load_terrain(BUMPY).heights, atol=1e-12)
    # spacing 0.4 m lays bumps at 1.9, 2.3, 2.7, 3.1, 3.5 with the sizes cycled: the second
    # (5 cm, rx 0.30 m) now sits at x = 2.3 m, where the preset is flat
    assert _h(BUMPY, 2.3) == 0.0
    assert _h(f"{BUMPY}?spacing=0.4", 2.3) == pytest.approx(0.050, abs=1e-12)
    # spacing 2 m leaves only the first bump of the 1.9-3.5 m span
    assert _h(f"{BUMPY}?spacing=2", 2.7) == 0.0
    assert _h(f"{BUMPY}?spacing=2", 1.9) == pytest.approx(0.040, abs=1e-12)


def test_grade_on_any_kind() -> None:
    g = math.tan(math.radians(5.0))
    # slope profile: flat to x = 0.6 m, gradient blended in over 0.4 m, so at x = 3 m
    # z = tan(5 deg) * (0.4/2 + (3 - 1.0)) = 2.2 tan(5 deg)
    assert _h("flat?grade_deg=5", 3.0, 0.0) == pytest.approx(2.2 * g, rel=1e-9)
    assert _h("flat?grade_deg=5", 0.5, 0.0) == 0.0
    # added to the bumps: the difference to the preset is the same ramp
    assert _h(f"{BUMPY}?grade_deg=5", 2.7) - _h(BUMPY, 2.7) == pytest.approx(
        g * (0.2 + 1.7), rel=1e-9)


def test_random_rms_and_correlation_length() -> None:
    a = load_terrain("random_rough", seed=3).heights
    b = load_terrain("random_rough?rms=0.03", seed=3).heights
    # the same filtered noise scaled to twice the preset's 15 mm RMS
    np.testing.assert_allclose(b, 2.0 * a, atol=1e-12)
    c = load_terrain("random_rough?corr_length=0.1", seed=3).heights
    assert not np.allclose(c, a)
    # the rough part keeps its RMS: x >= 1.2 m is past the 0.6 m flat and 0.5 m ramp
    rough = c[:, round((1.2 + 1.5) / 0.02):]
    assert float(rough.std()) == pytest.approx(0.015, rel=0.15)


def test_canonical_text() -> None:
    req = parse_terrain(f"{BUMPY}?h_scale=2.0&grade_deg=5")
    assert req.text == f"{BUMPY}?grade_deg=5&h_scale=2"
    assert terrain_text(BUMPY, {}) == BUMPY
    assert parse_terrain(BUMPY).params == ()


@pytest.mark.parametrize(("text", "message"), [
    ("nope", "'terrain' = 'nope' is not allowed: must be one of bumped_unsymmetrical, flat"),
    (f"{BUMPY}?h_scale", "'h_scale' is not key=value"),
    (f"{BUMPY}?h_scale=abc", "h_scale = 'abc' is not a number"),
    (f"{BUMPY}?h_scale=20", "h_scale = '20' is outside [0, 10]"),
    (f"{BUMPY}?h_scale=1&h_scale=2", "'h_scale' given twice"),
    (f"{BUMPY}?bump=1", "unknown parameter 'bump'"),
    ("flat?h_scale=2", "'h_scale' does not apply to a 'flat' terrain; it takes grade_deg"),
    ("random_rough?corr_length=0", "corr_length = '0' is outside (0, 5]"),
    ("?grade_deg=1", "no preset name"),
    (f"{BUMPY}?", "nothing after '?'"),
])
def test_bad_terrain_strings_are_refused(text: str, message: str) -> None:
    with pytest.raises(ParameterError) as info:
        load_terrain(text)
    assert message in str(info.value)


def test_sim_bridge_takes_the_same_string() -> None:
    from sim_bridge.node import SimBridgeNode
    from slipctl.ros.paramspec import NodeParameterError

    with ros_context() as ctx:
        bridge = SimBridgeNode(context=ctx, parameter_overrides=[
            Parameter("terrain", value="flat?grade_deg=5")])
        try:
            z = float(bridge.world.terrain.height(3.0, 0.0))
            assert z == pytest.approx(2.2 * math.tan(math.radians(5.0)), rel=1e-9)
        finally:
            bridge.destroy_node()
        with pytest.raises(NodeParameterError, match="h_scale = '99' is outside"):
            SimBridgeNode(context=ctx, parameter_overrides=[
                Parameter("terrain", value=f"{BUMPY}?h_scale=99")])
