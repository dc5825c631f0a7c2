"""The one stop rule (slipctl.core.control.stop): pure, so judged on given ages."""

from __future__ import annotations

import math

import pytest

from slipctl.core.control.stop import (
    COMMANDED,
    Arrival,
    ClockStepWatch,
    StopInputs,
    asks_standstill,
    staleness,
    stop_reasons,
)
from slipctl.core.validation import ParameterError


def test_only_an_exact_zero_command_asks_for_a_standstill() -> None:
    assert asks_standstill(0.0, 0.0) and asks_standstill(-0.0, 0.0)
    assert not asks_standstill(0.0, 0.3)          # a turn on the spot
    assert not asks_standstill(1e-9, 0.0)
    assert not asks_standstill(math.nan, 0.0)


def test_a_real_rover_judges_by_the_steady_clock() -> None:
    # the ROS (system) clock's age is ignored, however it was set
    assert staleness(Arrival(0.1, 50.0), 0.2, sim_time=False) == ""
    assert staleness(Arrival(0.3, 0.0), 0.2, sim_time=False) == "not received for 0.30 s"
    assert staleness(Arrival(None, None), 0.2, sim_time=False) == "never received"


def test_simulated_time_judges_by_the_simulated_clock_until_the_simulator_is_gone() -> None:
    asked: list[bool] = []

    def gone() -> bool:
        asked.append(True)
        return True

    # a paused simulator: 5 s of wall time, none simulated -> fresh, liveliness not asked
    assert staleness(Arrival(5.0, 0.0), 0.2, sim_time=True) == ""
    assert staleness(Arrival(0.1, 0.1), 0.2, sim_time=True, clock_gone=gone) == ""
    assert not asked
    assert staleness(Arrival(0.0, 0.25), 0.2, sim_time=True) == \
        "0.25 s old on the simulated clock"
    assert "is gone" in staleness(Arrival(5.0, 0.0), 0.2, sim_time=True, clock_gone=gone)
    assert asked


def test_an_age_of_unknown_sign_or_size_is_stale() -> None:
    # a clock stepped back past the arrival: its freshness is unknown
    assert "stepped back" in staleness(Arrival(0.0, -0.3), 0.2, sim_time=True)
    assert staleness(Arrival(0.0, -0.0005), 0.2, sim_time=True) == ""   # jitter
    assert "unknown age" in staleness(Arrival(math.nan, 0.0), 0.2, sim_time=False)
    with pytest.raises(ParameterError, match="input_timeout"):
        staleness(Arrival(0.0, 0.0), 0.0, sim_time=False)


def test_a_clock_step_back_is_latched_until_the_clock_moves_on() -> None:
    w = ClockStepWatch(10.0)
    assert w.update(10.0005) == ""
    assert w.update(10.0) == ""                 # 0.5 ms back: jitter
    assert w.update(3.0) == "ROS clock jumped back from 10.000 s to 3.000 s"
    assert w.update(3.0) != ""                  # standing still: still latched
    assert w.update(3.01) == ""


def test_every_reason_stops_and_none_lets_the_law_run() -> None:
    assert stop_reasons(StopInputs(timeout=0.2, stale={"targets": ""}, lead=0.1)) == ()
    reasons = stop_reasons(StopInputs(
        timeout=0.2, estop=True, standstill=True, clock_fault="ROS clock jumped back",
        stale={"targets": "never received", "slip": "0.30 s old on the simulated clock"},
        no_targets="the inverse kinematics has no targets", lead=0.5))
    assert reasons == ("e-stop", "/cmd_vel asks for a standstill", "ROS clock jumped back",
                       "no targets yet", "slip 0.30 s old on the simulated clock",
                       "the inverse kinematics has no targets",
                       "the simulated clock stopped: it is 0.50 s behind the driver's "
                       "stamps")
    assert set(reasons[:2]) == set(COMMANDED)
    assert stop_reasons(StopInputs(timeout=0.2, lead=math.inf))
