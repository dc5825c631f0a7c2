"""Eq. 3 (slip ratio), Eq. 5 (power) and Eq. 6 (tractive efficiency)."""

from __future__ import annotations

import numpy as np
import pytest

from slipctl.core.terramechanics.slip import slip_ratio
from slipctl.core.terramechanics.travel import (
    driving_power,
    tractive_efficiency,
    travel_ratio,
    wheel_speed_for,
)


def test_driving_branch() -> None:
    # r_s*omega = 0.1*2 = 0.2 m/s, v = 0.15 m/s: s = (0.2 - 0.15)/0.2 = 0.25
    assert slip_ratio(0.15, 2.0, 0.1) == pytest.approx(0.25)


def test_skid_branch() -> None:
    # r_s*omega = 0.1 m/s, v = 0.125 m/s: s = (0.1 - 0.125)/0.125 = -0.2
    assert slip_ratio(0.125, 1.0, 0.1) == pytest.approx(-0.2)


def test_limits_and_standstill() -> None:
    assert slip_ratio(0.0, 3.0, 0.1) == pytest.approx(1.0)     # spinning in place
    assert slip_ratio(0.2, 0.0, 0.1) == pytest.approx(-1.0)    # locked wheel sliding
    assert slip_ratio(0.0, 0.0, 0.1) == 0.0                    # standstill: defined
    assert np.isfinite(slip_ratio(1e-9, 1e-9, 0.1))


@pytest.mark.parametrize(("v", "omega"), [(0.2, 0.0), (0.125, 1.0), (0.15, 2.0), (0.0, 3.0),
                                          (0.2, 1e-4)])
def test_reverse_is_symmetric(v: float, omega: float) -> None:
    # driving backwards mirrors driving forwards, in both branches and at the limits
    assert slip_ratio(-v, -omega, 0.1) == pytest.approx(slip_ratio(v, omega, 0.1))


def test_locked_wheel_sliding_back_is_a_skid() -> None:
    # body sliding back down a slope at 0.2 m/s with the wheel (nearly) locked: s = -1
    assert slip_ratio(-0.2, 0.0, 0.1) == pytest.approx(-1.0)
    assert slip_ratio(-0.2, 1e-4, 0.1) == pytest.approx(-1.0)


def test_vectorised() -> None:
    s = slip_ratio(np.array([0.15, 0.125]), np.array([2.0, 1.0]), 0.1)
    np.testing.assert_allclose(s, [0.25, -0.2])


@pytest.mark.parametrize("s", [-0.6, -0.2, 0.0, 0.3, 0.8])
def test_travel_ratio_inverts_eq3(s: float) -> None:
    # omega from (v, s), then Eq. 3 must give s back
    omega = wheel_speed_for(0.05, s, 0.097)
    assert slip_ratio(0.05, omega, 0.097) == pytest.approx(s, abs=1e-12)


def test_travel_ratio_is_continuous_at_zero() -> None:
    assert travel_ratio(1e-12) == pytest.approx(travel_ratio(-1e-12), abs=1e-11)


def test_power_and_efficiency() -> None:
    # P = T*v/[r_s(1-s)] = 2*0.01/(0.1*0.8) = 0.25 W
    assert driving_power(2.0, 0.01, 0.2, 0.1) == pytest.approx(0.25)
    # TE = F_DP*r_s*(1-s)/T = 10*0.1*0.8/2 = 0.4
    assert tractive_efficiency(10.0, 2.0, 0.2, 0.1) == pytest.approx(0.4)
    assert np.isnan(tractive_efficiency(10.0, 0.0, 0.2, 0.1))
