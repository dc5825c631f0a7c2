"""Parameter dataclasses and presets: validation names the field and the value."""

from __future__ import annotations

import math

import pytest

from slipctl.core.rover.params import (
    SoilParams,
    WheelParams,
    load_soils,
    load_wheels,
    soil_preset,
    wheel_preset,
)
from slipctl.core.validation import ParameterError

GOOD_SOIL = dict(k_c=1400.0, k_phi=820000.0, n0=1.0, n1=0.0, c=170.0,
                 phi=math.radians(35.0), K=0.018, c1=0.43, c2=0.32, c3=0.0)


@pytest.mark.parametrize(("field", "value"), [
    ("r", -0.1), ("r", 0.0), ("r", float("nan")), ("b", -1.0), ("h", -0.01),
    ("lambda_s", 1.5), ("n_lugs", -3), ("n_lugs", 2.5),
])
def test_bad_wheel_is_refused_with_field_and_value(field: str, value: float) -> None:
    kw = dict(r=0.1, b=0.1, h=0.01, n_lugs=24, lambda_s=0.5)
    kw[field] = value
    with pytest.raises(ParameterError) as exc:
        WheelParams(**kw)  # type: ignore[arg-type]
    assert f"wheel.{field}" in str(exc.value)
    assert repr(value) in str(exc.value)


@pytest.mark.parametrize(("field", "value"), [
    ("phi", 0.0), ("phi", math.pi / 2), ("phi", -0.3), ("phi", float("nan")),
    ("K", 0.0), ("c", -1.0), ("k_phi", float("inf")), ("c1", 1.2), ("c3", -0.1),
])
def test_bad_soil_is_refused_with_field_and_value(field: str, value: float) -> None:
    kw = dict(GOOD_SOIL)
    kw[field] = value
    with pytest.raises(ParameterError) as exc:
        SoilParams(**kw)  # type: ignore[arg-type]
    assert f"soil.{field}" in str(exc.value)
    assert repr(value) in str(exc.value)


def test_parameter_error_is_a_value_error() -> None:
    assert issubclass(ParameterError, ValueError)


def test_params_are_frozen() -> None:
    w = WheelParams(r=0.1, b=0.1)
    with pytest.raises(AttributeError):
        w.r = 0.2  # type: ignore[misc]


def test_shearing_radius() -> None:
    # r_s = r + lambda_s*h = 0.092 + 0.5*0.010
    assert WheelParams(r=0.092, b=0.1, h=0.010, lambda_s=0.5).r_s == pytest.approx(0.097)


def test_presets_cover_the_paper_and_load() -> None:
    wheels = load_wheels()
    for name in ("Wh31", "Wh32", "Wh21", "Wh22", "Wh11", "Wh12", "ElDoradoII"):
        assert name in wheels
    # Table 1: Wh31 r = 157.4 mm, b = 165 mm, h = 15 mm, 30 lugs
    w = wheels["Wh31"]
    assert (w.r, w.b, w.h, w.n_lugs) == pytest.approx((0.1574, 0.165, 0.015, 30))
    # El-Dorado II: r = 92 mm, 30 lugs of 10 mm (Sec. IV)
    e = wheels["ElDoradoII"]
    assert (e.r, e.h, e.n_lugs) == pytest.approx((0.092, 0.010, 30))
    soils = load_soils()
    for name in ("dry_sand_ding2015", "lunar_soil_ding2015", "hit_lss1_ding2015",
                 "lunar_regolith_sim_ishigami2007"):
        assert name in soils
    # HIT-LSS1: phi = 31.9 deg stored in degrees, converted to rad
    assert soils["hit_lss1_ding2015"].phi == pytest.approx(math.radians(31.9))


def test_unknown_preset_lists_the_known_ones() -> None:
    with pytest.raises(ParameterError, match="Wh31"):
        wheel_preset("no-such-wheel")
    assert soil_preset("HIT_LSS1_DING2015").name == "hit_lss1_ding2015"
