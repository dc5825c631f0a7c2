"""One rule for the rocker state of an odometry sample (core.inputs.rockers)."""

from __future__ import annotations

import math

import pytest

from slipctl.core.inputs.joints import JointHistory
from slipctl.core.inputs.plausibility import ImplausibleInputError, InputLimits
from slipctl.core.inputs.rockers import RockerStateError, rockers_at

NAMES = ("rocker_left", "rocker_right")


def _history() -> JointHistory:
    h = JointHistory(horizon=2.0)
    h.update(NAMES, [0.10, -0.10], [0.5, -0.5], [], 10.00)
    h.update(NAMES, [0.12, -0.12], [], [], 10.05)          # no rates in this message
    return h


def test_nearest_sample_within_the_tolerance_and_rates_optional() -> None:
    h, lim = _history(), InputLimits()
    a = rockers_at(h, NAMES, 10.01, 0.02, lim)            # nearest: 10.00, with rates
    assert a.angles == (0.10, -0.10) and a.rates == (0.5, -0.5) and a.missing_rates == ()
    b = rockers_at(h, NAMES, 10.04, 0.02, lim)            # nearest: 10.05, rates NaN
    assert b.angles == (0.12, -0.12) and b.rates is None and b.missing_rates == NAMES
    with pytest.raises(RockerStateError, match=r"rocker_left, rocker_right .* within 0.02 s"):
        rockers_at(h, NAMES, 10.2, 0.02, lim)             # 0.15 s from the nearest
    assert rockers_at(h, NAMES, 10.2, 0.25, lim).angles == (0.12, -0.12)


def test_implausible_angles_and_rates_are_refused() -> None:
    h = JointHistory()
    h.update(NAMES, [0.1, 2.0], [0.0, 0.0], [], 1.0)
    with pytest.raises(ImplausibleInputError, match="rocker angles"):
        rockers_at(h, NAMES, 1.0, 0.01, InputLimits(max_joint_angle=1.5))
    h.update(NAMES, [0.1, 0.1], [0.0, math.inf], [], 2.0)
    # a non-finite rate is "not measured" (rates None), not a refusal
    assert rockers_at(h, NAMES, 2.0, 0.01, InputLimits()).rates is None
