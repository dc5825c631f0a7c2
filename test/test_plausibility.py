"""Plausibility bounds (slipctl.core.inputs.plausibility)."""

from __future__ import annotations

import math

import pytest

from slipctl.core.inputs.plausibility import (
    ImplausibleInputError,
    InputLimits,
    PositionGate,
    check_components,
    check_stamp,
)
from slipctl.core.validation import ParameterError


def test_limits_are_validated_with_their_bounds() -> None:
    with pytest.raises(ParameterError, match=r"limits.max_body_speed = -1.0 is outside \(0, 100\]"):
        InputLimits(max_body_speed=-1.0)


def test_components_and_stamp() -> None:
    check_components("v", (0.1, -2.0), 2.0, "m/s")
    with pytest.raises(ImplausibleInputError, match=r"v \(3\) m/s is outside \+-2 m/s"):
        check_components("v", (3.0,), 2.0, "m/s")
    with pytest.raises(ImplausibleInputError):
        check_components("v", (math.inf,), 2.0, "m/s")
    lim = InputLimits(max_stamp_lead=1.0)
    check_stamp("odom", 10.5, 10.0, lim)
    check_stamp("odom", 3.0, 10.0, lim)           # behind: judged by the timeouts instead
    check_stamp("odom", 1e9, 0.0, lim)            # a clock not started judges nothing
    with pytest.raises(ImplausibleInputError, match="ahead of the clock"):
        check_stamp("odom", 1e9, 10.0, lim)


def test_position_gate_drops_a_glitch_and_follows_a_relocalisation() -> None:
    lim = InputLimits(max_body_speed=1.0, max_position_jump=0.1)
    gate = PositionGate(lim, persist=3)
    assert gate.accept(0.00, (0.0, 0.0, 0.0))
    assert gate.accept(0.01, (0.005, 0.0, 0.0))       # 0.5 m/s: believable
    assert not gate.accept(0.02, (50.0, 0.0, 0.0))    # a glitch
    assert gate.accept(0.03, (0.015, 0.0, 0.0))       # back to normal, glitch forgotten
    # a relocalisation by 2 m: refused twice, accepted when it persists 3 samples
    assert not gate.accept(0.04, (2.02, 0.0, 0.0))
    assert not gate.accept(0.05, (2.025, 0.0, 0.0))
    assert gate.accept(0.06, (2.03, 0.0, 0.0))
    assert gate.accept(0.07, (2.035, 0.0, 0.0))
    with pytest.raises(ImplausibleInputError):
        gate.accept(0.08, (1e300, 0.0, 0.0))
