"""slipctl.core.health: the /diagnostics bookkeeping of a node (issue 28, item 2)."""

from __future__ import annotations

import math

import pytest

from slipctl.core.health import (
    HealthBoard,
    Level,
    Status,
    freshness,
    saturation,
    stop_reasons,
    value_text,
)
from slipctl.core.validation import ParameterError


def test_values_are_text_and_never_a_non_finite_number() -> None:
    assert value_text(0.123456789) == "0.123457"
    assert value_text(math.nan) == "not finite" and value_text(-math.inf) == "not finite"
    assert value_text(True) == "true" and value_text(3) == "3" and value_text("x") == "x"


def test_the_first_tick_publishes_then_once_a_period() -> None:
    board = HealthBoard("mux", period=1.0, min_gap=0.1)
    board.set("stop", Level.OK, "commanding", rate=50.0)
    first = board.tick(0.0)
    assert first is not None and first[0].name == "mux: stop" and first[0].values == (
        ("rate", "50"),)
    # 0.1 s ticks: the next full publication after 10 of them (1.0 s), not before
    published = [board.tick(0.1) is not None for _ in range(20)]
    assert published.count(True) == 2 and published[9] and published[19]


def test_a_change_is_published_at_once_but_not_faster_than_min_gap() -> None:
    board = HealthBoard("ik", period=1.0, min_gap=0.1)
    board.set("odometry", Level.OK, "fresh")
    assert board.tick(0.0) is not None
    board.set("odometry", Level.ERROR, "old")
    assert board.tick(0.05) is None                 # 0.05 s < min_gap
    got = board.tick(0.05)                           # 0.10 s: due on the change
    assert got is not None and got[0].level is Level.ERROR
    board.set("odometry", Level.ERROR, "old", age=2.0)   # same level and message
    assert board.tick(0.2) is None                   # values alone are not a change


def test_a_concern_not_set_goes_stale_and_that_is_published() -> None:
    board = HealthBoard("est", period=10.0, min_gap=0.1, stale_after=2.0)
    board.set("slip", Level.OK, "trusted")
    assert board.tick(0.0) is not None
    assert board.tick(1.5) is None
    got = board.tick(1.0)                            # 2.5 s > stale_after: a change
    assert got is not None and got[0].level is Level.STALE
    assert "no update for 2.5 s" in got[0].message and "trusted" in got[0].message
    assert board.level is Level.STALE


def test_the_worst_level_and_bad_steps() -> None:
    board = HealthBoard("n")
    assert board.level is Level.OK                  # no concerns: nothing wrong
    board.set("a", Level.OK, "fine")
    board.set("b", Level.WARN, "careful")
    assert board.level is Level.WARN
    assert board.tick(math.nan) is None and board.tick(-1.0) is None


@pytest.mark.parametrize("kw", [{"period": 0.0}, {"min_gap": -1.0}, {"stale_after": math.nan}])
def test_bad_board_settings_are_refused_by_name(kw: dict[str, float]) -> None:
    with pytest.raises(ParameterError, match=next(iter(kw))):
        HealthBoard("n", **kw)


def test_a_status_needs_a_name_and_a_message() -> None:
    with pytest.raises(ParameterError, match="message"):
        Status("n: a", Level.OK, "")
    with pytest.raises(ParameterError, match="name"):
        Status("", Level.OK, "fine")


def test_the_concern_rules_say_what_to_do() -> None:
    assert freshness("odometry", None, 0.5)[0] is Level.WARN
    level, msg = freshness("odometry", 0.8, 0.5)
    assert level is Level.ERROR and "0.8 s old" in msg and "stopped" in msg
    assert freshness("odometry", math.inf, 0.5)[1].startswith("odometry is not finite")
    assert freshness("odometry", 0.02, 0.5)[0] is Level.OK
    assert stop_reasons([]) == (Level.OK, "commanding")
    assert stop_reasons(["estop"])[0] is Level.WARN
    assert stop_reasons(["targets missing", "estop"])[0] is Level.ERROR
    level, msg = saturation("wheel speed", 0.35, "omega_max")
    assert level is Level.WARN and "35 %" in msg and "omega_max" in msg
    assert saturation("wheel speed", 0.0, "omega_max")[0] is Level.OK
    assert saturation("wheel speed", math.nan, "omega_max")[0] is Level.WARN
